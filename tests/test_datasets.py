"""Demonstrations, readers, features and the synthetic default data."""

from __future__ import annotations

import re
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from humanlike.datasets import (
    MIN_AXIS_ANGLE,
    MIN_ELBOW_OFFSET,
    TASKS,
    Demonstration,
    DroppedRowsWarning,
    InconsistentRecordingsError,
    MissingGroupKeyError,
    check_consistent,
    default_demonstrations,
    generate_demonstration,
    group_folds,
    load_demonstrations,
    parse_name,
    read_arm_csv,
    read_human_assembly,
    read_kinect_csv,
    split_segments,
    well_conditioned_frames,
    write_arm_csv,
)
from humanlike.datasets.features import (
    quat_to_rotation,
    rotation_to_quat,
    rotation_to_rotvec,
    rotvec_to_rotation,
)
from humanlike.exceptions import DataFormatError, InvalidInputError

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
ASSEMBLY = DATA / "human_assembly"
needs_assembly = pytest.mark.skipif(
    not ASSEMBLY.is_dir(), reason=f"real human_assembly recordings not found at {ASSEMBLY}"
)


@pytest.fixture(scope="module")
def demos():
    return default_demonstrations(0)


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


# ---------------------------------------------------------------- default data
def test_default_data_five_tasks_over_2000_samples(demos):
    assert [d.task for d in demos] == list(TASKS)
    assert len({d.subject for d in demos}) == 5
    for d in demos:
        assert len(d) > 2000
        assert d.has_orientation and d.source == "synthetic" and d.meta["synthetic"]
        psi = d.psi()
        assert psi.shape == (len(d),) and np.all(np.abs(psi) <= np.pi)
        # the noisy recording's psi stays close to the law's noise-free psi
        err = np.angle(np.exp(1j * (psi - d.meta["psi_true"])))
        assert np.sqrt(np.mean(err**2)) < 0.15


def test_default_data_is_deterministic(demos):
    again = generate_demonstration("wipe", 0)
    np.testing.assert_array_equal(again.elbow, demos[1].elbow)
    other = generate_demonstration("wipe", 1)
    assert not np.allclose(other.elbow[:100], demos[1].elbow[:100])


def test_hand_pose_in_shoulder_frame_contract(demos):
    d = demos[0]
    pos, rot = d.hand_pose_in_shoulder_frame()
    assert pos.shape == (len(d), 3) and rot.shape == (len(d), 3, 3)
    np.testing.assert_allclose(
        np.einsum("nji,njk->nik", rot, rot), np.tile(np.eye(3), (len(d), 1, 1)), atol=1e-9
    )
    # wrist in front of the shoulder on average, within arm's reach
    assert pos[:, 0].mean() > 0.1
    assert np.all(np.linalg.norm(pos, axis=1) < sum(d.arm_lengths()) + 0.05)


# ---------------------------------------------------------------- features
def test_rotation_helpers_round_trip():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 3))
    v *= (rng.uniform(0, np.pi - 1e-3, 50) / np.linalg.norm(v, axis=1))[:, None]
    R = rotvec_to_rotation(v)
    np.testing.assert_allclose(rotation_to_rotvec(R), v, atol=1e-9)
    np.testing.assert_allclose(quat_to_rotation(rotation_to_quat(R)), R, atol=1e-12)


def test_features_invariant_to_recording_frame_and_scale(demos):
    """A camera frame rotated and offset, with its own down, gives the same inputs and psi."""
    d = demos[2]
    Rw = _rot_x(0.7) @ _rot_z(1.1)
    off = np.array([0.3, -2.0, 0.5])
    moved = Demonstration(
        t=d.t,
        shoulder=d.shoulder @ Rw.T + off,
        elbow=d.elbow @ Rw.T + off,
        wrist=d.wrist @ Rw.T + off,
        hand_quat=rotation_to_quat(Rw @ quat_to_rotation(d.hand_quat)),
        down=Rw @ d.down,
        left=Rw @ d.left,
    )
    np.testing.assert_allclose(moved.psi(), d.psi(), atol=1e-9)
    np.testing.assert_allclose(moved.features(), d.features(), atol=1e-8)
    # a subject 20 % larger maps to the same normalised positions
    big = Demonstration(
        t=d.t,
        shoulder=1.2 * d.shoulder,
        elbow=1.2 * d.elbow,
        wrist=1.2 * d.wrist,
        hand_quat=d.hand_quat,
        down=d.down,
        left=d.left,
    )
    np.testing.assert_allclose(big.features(), d.features(), atol=1e-9)


def test_left_arm_is_mirrored_onto_a_right_arm(demos):
    d = demos[3]
    M = np.diag([1.0, -1.0, 1.0])
    R = quat_to_rotation(d.hand_quat)
    # mirror image of the subject: left arm, same shoulder frame, hand frame built like a right one
    R_left = M @ R @ np.diag([1.0, 1.0, -1.0])
    left = Demonstration(
        t=d.t,
        shoulder=d.shoulder @ M,
        elbow=d.elbow @ M,
        wrist=d.wrist @ M,
        hand_quat=rotation_to_quat(R_left),
        down=d.down,
        left=d.left,
        side="left",
    )
    np.testing.assert_allclose(left.psi(), -d.psi(), atol=1e-9)
    np.testing.assert_allclose(left.target_psi(), d.psi(), atol=1e-9)
    np.testing.assert_allclose(left.features(), d.features(), atol=1e-8)


def test_position_only_features(demos):
    d = demos[0]
    assert d.features(False).shape == (len(d), 3)
    po = Demonstration(t=d.t, shoulder=d.shoulder, elbow=d.elbow, wrist=d.wrist)
    with pytest.raises(InvalidInputError, match="position-only"):
        po.features(True)


def test_split_segments(demos):
    parts = split_segments(demos[0], 4)
    assert len(parts) == 4 and sum(len(p) for p in parts) == len(demos[0])
    assert parts[1].t[0] > parts[0].t[-1]
    with pytest.raises(InvalidInputError, match="segments"):
        split_segments(demos[0], 10_000)


# ---------------------------------------------------------------- arm CSV
def test_arm_csv_round_trip(tmp_path, demos):
    d = demos[1].select(slice(0, 300))
    p = write_arm_csv(d, tmp_path / "arm.csv")
    back = read_arm_csv(p, down="0,0,-1")
    np.testing.assert_allclose(back.elbow, d.elbow, atol=1e-8)
    np.testing.assert_allclose(back.psi(), d.psi(), atol=1e-6)
    assert back.has_orientation and back.dropped_lines == []
    # position-only file
    po = Demonstration(t=d.t, shoulder=d.shoulder, elbow=d.elbow, wrist=d.wrist)
    back = read_arm_csv(write_arm_csv(po, tmp_path / "po.csv"))
    assert not back.has_orientation


HEADER = "t,shoulder_x,shoulder_y,shoulder_z,elbow_x,elbow_y,elbow_z,wrist_x,wrist_y,wrist_z\n"


def _row(t, dz=0.0):
    return f"{t},0,0,0,0.05,-0.05,-0.27,0.3,-0.05,{-0.2 + dz}\n"


def test_arm_csv_wrong_column_count_names_the_line(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text(HEADER + _row(0) + _row(0.1) + "0.2,0,0,0,0.05\n" + _row(0.3))
    with pytest.raises(DataFormatError, match=r"line 4: 5 columns, expected 10"):
        read_arm_csv(p)


def test_arm_csv_non_numeric_names_the_line(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("# a comment\n" + HEADER + _row(0) + _row(0.1).replace("0.3", "abc"))
    with pytest.raises(DataFormatError, match=r"line 4: not a number: 'abc'"):
        read_arm_csv(p)


def test_arm_csv_nan_rows_dropped_and_counted_or_rejected(tmp_path):
    p = tmp_path / "nan.csv"
    rows = [_row(i, 0.001 * i) for i in range(10)]
    rows[3] = "3,0,0,0,0.05,-0.05,-0.27,nan,-0.05,-0.2\n"
    rows[6] = "6,0,0,0,,-0.05,-0.27,0.3,-0.05,-0.2\n"
    p.write_text(HEADER + "".join(rows))
    with pytest.warns(DroppedRowsWarning, match=r"dropped 2 row\(s\).*line\(s\) 5, 8"):
        d = read_arm_csv(p)
    assert len(d) == 8 and d.dropped_lines == [5, 8]
    with pytest.raises(DataFormatError, match=r"line\(s\) 5, 8 \(bad_rows='raise'\)"):
        read_arm_csv(p, bad_rows="raise")


def test_arm_csv_missing_columns_and_bad_time(tmp_path):
    p = tmp_path / "cols.csv"
    p.write_text("t,shoulder_x\n0,0\n")
    with pytest.raises(DataFormatError, match=r"line 1: expected the columns .* missing"):
        read_arm_csv(p)
    p.write_text(HEADER + _row(0) + _row(0.2) + _row(0.1))
    with pytest.raises(DataFormatError, match=r"line 4: expected strictly increasing t"):
        read_arm_csv(p)
    with pytest.raises(InvalidInputError, match="three numbers"):
        read_arm_csv(p, down="0,0")


# ---------------------------------------------------------------- Kinect
def _kinect_csv(path: Path, demo: Demonstration, drop_line: int | None = None) -> None:
    """Kinect-style columns built from a demonstration (camera frame: y up)."""
    C = np.array([[0.0, -1, 0], [0, 0, 1], [-1, 0, 0]])  # world (x fwd, z up) -> camera-like
    R = quat_to_rotation(demo.hand_quat)
    hand = demo.wrist - 0.05 * R[:, :, 1]
    tip = demo.wrist - 0.15 * R[:, :, 1]
    thumb = hand + 0.04 * R[:, :, 0]
    sl = demo.shoulder + np.array([0, 0.36, 0])
    joints = {
        "ShoulderRight": demo.shoulder,
        "ElbowRight": demo.elbow,
        "WristRight": demo.wrist,
        "HandRight": hand,
        "HandTipRight": tip,
        "ThumbRight": thumb,
        "ShoulderLeft": sl,
        "SpineBase": demo.shoulder - np.array([0, -0.18, 0.5]),
    }
    cols = ["Time"] + [f"{j}.{a}" for j in joints for a in "xyz"]
    table = np.column_stack([demo.t] + [joints[j] @ C.T for j in joints])
    lines = [",".join(cols)] + [",".join(f"{v:.9g}" for v in row) for row in table]
    if drop_line is not None:
        lines[drop_line - 1] = lines[drop_line - 1].replace(
            lines[drop_line - 1].split(",")[3], "nan", 1
        )
    path.write_text("\n".join(lines) + "\n")


def test_kinect_reader_recovers_pose_features(tmp_path, demos):
    d = demos[0].select(slice(0, 200))
    p = tmp_path / "kinect.csv"
    _kinect_csv(p, d, drop_line=10)
    with pytest.warns(DroppedRowsWarning, match="line"):
        k = read_kinect_csv(p)
    assert k.dropped_lines == [10] and len(k) == len(d) - 1
    keep = np.delete(np.arange(len(d)), 8)
    np.testing.assert_allclose(k.psi(), d.psi()[keep], atol=1e-6)
    np.testing.assert_allclose(k.features(), d.select(keep).features(), atol=1e-6)
    assert load_demonstrations(p)[0].has_orientation


def test_kinect_reader_missing_joint(tmp_path):
    p = tmp_path / "k.csv"
    p.write_text("ShoulderRight.x,ShoulderRight.y,ShoulderRight.z\n0,0,0\n")
    with pytest.raises(DataFormatError, match=r"missing \['ElbowRight'"):
        read_kinect_csv(p)


# ---------------------------------------------------------------- human_assembly
@needs_assembly
def test_human_assembly_reader():
    d = read_human_assembly(ASSEMBLY / "Task1_Human1_trial1.txt")
    assert not d.has_orientation and len(d) == 925 and d.side == "right"
    assert d.features().shape == (925, 3)
    psi = d.psi()
    assert np.all(np.isfinite(psi))
    # both arms of one subject, mirrored, give similar swivel angles (elbows out, psi < 0)
    left = read_human_assembly(ASSEMBLY / "Task1_Human1_trial1.txt", side="left")
    assert abs(np.mean(left.target_psi()) - np.mean(psi)) < 0.5
    assert np.mean(psi) < 0 and np.mean(left.target_psi()) < 0


@needs_assembly
def test_human_assembly_nan_file_policy():
    f = ASSEMBLY / "Task3_Human2_trial2.txt"
    left = read_human_assembly(f, side="left")  # the NaNs are in the right-arm columns
    assert len(left) == 1207 and left.dropped_lines == []
    # the right shoulder is lost (0, 0, 0) in every row: the reader refuses, naming lines
    with pytest.raises(DataFormatError, match=r"1207 of 1207 rows .*\(line\(s\) 1, 2, 3"):
        read_human_assembly(f)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DroppedRowsWarning)
        demos = load_demonstrations(ASSEMBLY)
    assert len(demos) == 19  # the folder minus the unusable right arm


def test_forward_hint_sets_the_heading_of_single_arm_files(tmp_path, demos):
    """A recording in a camera frame (y up, subject facing the camera) with forward given."""
    d = demos[0].select(slice(0, 200))
    C = np.array([[0.0, -1, 0], [0, 0, 1], [-1, 0, 0]])  # x fwd, y left, z up -> camera
    cam = Demonstration(
        t=d.t, shoulder=d.shoulder @ C.T, elbow=d.elbow @ C.T, wrist=d.wrist @ C.T, down=[0, -1, 0]
    )
    p = write_arm_csv(cam, tmp_path / "cam.csv")
    back = read_arm_csv(p, down="0,-1,0", forward="0,0,-1")
    np.testing.assert_allclose(back.features(), d.features(False), atol=1e-6)
    np.testing.assert_allclose(back.psi(), d.psi(), atol=1e-6)


def test_straight_arm_rows_are_dropouts_with_line_numbers(tmp_path):
    """psi is undefined with the elbow on the shoulder-wrist line: such rows are dropouts."""
    p = tmp_path / "straight.csv"
    rows = [_row(i, 0.001 * i) for i in range(10)]
    rows[4] = "4,0,0,0,0,0,-0.27,0,0,-0.55\n"  # arm hanging straight
    p.write_text(HEADER + "".join(rows))
    with pytest.warns(DroppedRowsWarning, match=r"straight/folded arm at line\(s\) 6"):
        d = read_arm_csv(p)
    assert d.dropped_lines == [6] and np.all(np.isfinite(d.psi()))


# ---------------------------------------------------------------- file names
def test_builtin_name_patterns():
    p = parse_name("ADL003_DL2_L")
    assert (p.pattern, p.subject, p.task, p.repetition, p.side) == (
        "ue_adl",
        "ADL003",
        "drinking",
        2,
        "left",
    )
    p = parse_name("ADL012_CR5_R")
    assert (p.subject, p.task, p.repetition, p.side) == ("ADL012", "combing_hair", 5, "right")
    p = parse_name("02_07_R")
    assert (p.pattern, p.subject, p.task, p.repetition, p.side) == (
        "cmu_mocap",
        "02",
        "",
        None,
        "right",
    )
    assert p.fields["trial"] == "07"
    p = parse_name("Task3_Human2_trial1")
    assert (p.pattern, p.subject, p.task, p.repetition, p.side) == (
        "human_assembly",
        "Human2",
        "Task3",
        1,
        None,
    )
    assert parse_name("my_recording") is None
    assert parse_name("ADL001_FR1_R.csv") is None  # stems, not file names


def test_custom_name_pattern_and_its_errors():
    pat = r"(?P<subject>P\d+)-(?P<task>[a-z]+)-(?P<rep>\d+)(?:-(?P<side>left|right))?"
    p = parse_name("P07-reach-3-left", pat)
    assert (p.pattern, p.subject, p.task, p.repetition, p.side) == (
        "custom",
        "P07",
        "reach",
        3,
        "left",
    )
    assert parse_name("P07-reach-3", pat).side is None
    assert parse_name("ADL001_FR1_R", pat) is None  # a custom pattern replaces the built-in ones
    with pytest.raises(InvalidInputError, match=r"^Expected name_pattern as a regular expression"):
        parse_name("x", "(?P<subject>")
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "Expected name_pattern with at least one of the named groups (?P<subject>...), "
            "(?P<task>...), (?P<rep>...), (?P<side>...), got '(\\\\w+)_(\\\\d+)'"
        ),
    ):
        parse_name("a_1", r"(\w+)_(\d+)")
    with pytest.raises(
        DataFormatError,
        match=re.escape(
            "P1-x: expected the side (?P<side>...) of name pattern 'custom' as R, L, right or "
            "left, got 'x'"
        ),
    ):
        parse_name("P1-x", r"(?P<subject>P\d)-(?P<side>\w)")
    with pytest.raises(DataFormatError, match=r"repetition .* as digits, got 'a'"):
        parse_name("P1-a", r"(?P<subject>P\d)-(?P<rep>\w)")


def _write_named(folder: Path, demo: Demonstration, stem: str, scale: float = 1.0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    d = replace(
        demo,
        shoulder=demo.shoulder * scale,
        elbow=demo.elbow * scale,
        wrist=demo.wrist * scale,
        side="left" if stem.endswith("_L") else demo.side,  # the header agrees with the name
    )
    return write_arm_csv(d, folder / f"{stem}.csv")


def test_load_parses_names_reads_subfolders_and_filters_sides(tmp_path, demos):
    d = demos[0].select(slice(0, 200))
    _write_named(tmp_path / "right", d, "ADL001_FR1_R")
    _write_named(tmp_path / "right", d, "ADL002_AR2_R")
    _write_named(tmp_path / "left", d, "ADL001_FL3_L")
    both = load_demonstrations(tmp_path)
    assert [(x.name, x.subject, x.task, x.repetition, x.side) for x in both] == [
        ("ADL001_FL3_L", "ADL001", "forward_reach", 3, "left"),
        ("ADL001_FR1_R", "ADL001", "forward_reach", 1, "right"),
        ("ADL002_AR2_R", "ADL002", "reach_across", 2, "right"),
    ]
    assert both[0].meta["name_pattern"] == "ue_adl" and both[0].meta["name_fields"]["rep"] == "3"
    # the file says left: psi is mirrored for the model
    np.testing.assert_allclose(both[0].target_psi(), -both[0].psi())
    assert [x.name for x in load_demonstrations(tmp_path, side="right")] == [
        "ADL001_FR1_R",
        "ADL002_AR2_R",
    ]
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            f"Expected right-arm recordings in {tmp_path / 'left'}, got only left-arm ones by "
            "their names or header comments (ADL001_FL3_L.csv); pass side='left', or "
            "side=None for both arms"
        ),
    ):
        load_demonstrations(tmp_path / "left", side="right")
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "Expected a right-arm recording (side='right'), got ADL001_FL3_L.csv, whose name says "
            "left (name pattern 'ue_adl'); pass side='left' or side=None"
        ),
    ):
        load_demonstrations(tmp_path / "left" / "ADL001_FL3_L.csv", side="right")
    # a name that says no side: the header comment says it (right), like a name would: asked
    # for the other arm, the file is refused when named and skipped in a folder
    p = _write_named(tmp_path / "other", d, "session")
    assert load_demonstrations(p)[0].side == "right"
    assert load_demonstrations(p, side="right")[0].side == "right"
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "Expected a left-arm recording (side='left'), got session.csv, whose header comment "
            "says side = right (line 3); pass side='right' or side=None"
        ),
    ):
        load_demonstrations(p, side="left")
    _write_named(tmp_path / "other", d, "ADL003_FL1_L")
    assert [x.name for x in load_demonstrations(tmp_path / "other", side="left")] == [
        "ADL003_FL1_L"
    ]
    plain = load_demonstrations(p)[0]
    assert plain.subject == "" and plain.repetition is None and "name_pattern" not in plain.meta
    with pytest.raises(InvalidInputError, match=r"Expected side 'right', 'left' or None"):
        load_demonstrations(p, side="both")


def test_load_with_a_custom_name_pattern(tmp_path, demos):
    d = demos[0].select(slice(0, 200))
    for stem in ("P01-reach-1", "P01-reach-2", "P02-wipe-1"):
        _write_named(tmp_path, d, stem)
    got = load_demonstrations(
        tmp_path, name_pattern=r"(?P<subject>P\d+)-(?P<task>\w+)-(?P<rep>\d+)"
    )
    assert [(x.subject, x.task, x.repetition) for x in got] == [
        ("P01", "reach", 1),
        ("P01", "reach", 2),
        ("P02", "wipe", 1),
    ]
    assert [f.name for f in group_folds(got, "task")] == ["reach", "wipe"]
    # without the pattern, these names carry no subject: a subject split says so
    plain = load_demonstrations(tmp_path)
    with pytest.raises(MissingGroupKeyError) as exc:
        group_folds(plain, "subject")
    msg = str(exc.value)
    assert msg.startswith(
        "Expected a subject label on every recording to split by subject, got none on 3 of 3: "
        "P01-reach-1.csv, P01-reach-2.csv, P02-wipe-1.csv. The subject comes from the file "
        "name: built-in patterns ue_adl: "
    )
    assert msg.endswith("pass name_pattern= with a (?P<subject>...) group for other names")
    assert "(e.g. ADL001_FR1_R)" in msg and "(e.g. Task1_Human2_trial1)" in msg


def test_demonstration_repetition_is_an_int_or_none(demos):
    d = demos[0]
    assert d.repetition is None
    assert replace(d, repetition=np.int64(3)).repetition == 3
    with pytest.raises(InvalidInputError, match=r"Expected repetition as an int or None, got '3'"):
        replace(d, repetition="3")
    assert d.select(slice(0, 10)).repetition is None
    assert replace(d, repetition=2).split(2)[1].repetition == 2


# ---------------------------------------------------------------- well-conditioned frames
def test_well_conditioned_frames_exact_thresholds():
    """Elbow offset and axis angle at, just above and just below the thresholds."""
    assert MIN_ELBOW_OFFSET == 0.03 and MIN_AXIS_ANGLE == np.deg2rad(18.0)
    down = np.array([0.0, 0.0, -1.0])
    eps_angle = np.deg2rad(0.01)
    rows = []
    expect = []
    # (axis angle from the vertical [rad], elbow offset [m]) -> kept?
    cases = [
        (np.deg2rad(60), 0.03, True),
        (np.deg2rad(60), 0.03 + 1e-6, True),
        (np.deg2rad(60), 0.03 - 1e-6, False),
        (np.deg2rad(60), 0.0, False),
        (MIN_AXIS_ANGLE + eps_angle, 0.10, True),
        (MIN_AXIS_ANGLE - eps_angle, 0.10, False),
        (np.pi - MIN_AXIS_ANGLE - eps_angle, 0.10, True),  # raised arm, 18 deg from up
        (np.pi - MIN_AXIS_ANGLE + eps_angle, 0.10, False),
        (0.0, 0.10, False),  # hanging straight down the vertical
        (np.pi / 2, 0.10, True),
    ]
    for ang, off, keep in cases:
        # shoulder-wrist line in the x-z plane at `ang` from down, elbow offset along y
        u = np.array([np.sin(ang), 0.0, -np.cos(ang)])
        rows.append((np.zeros(3), 0.3 * u + np.array([0.0, off, 0.0]), 0.5 * u))
        expect.append(keep)
    S, E, W = (np.array(x) for x in zip(*rows, strict=True))
    # any recording frame: rotate everything, down included
    Rw = _rot_x(0.7) @ _rot_z(1.1)
    got = well_conditioned_frames(S @ Rw.T + 1.0, E @ Rw.T + 1.0, W @ Rw.T + 1.0, Rw @ down)
    assert got.tolist() == expect
    # the method on a recording (frames with a zero offset cannot be one: psi undefined)
    keep = np.array([c[1] for c in cases]) > 0
    demo = Demonstration(
        t=np.arange(keep.sum()) * 0.01, shoulder=S[keep], elbow=E[keep], wrist=W[keep], down=down
    )
    assert demo.well_conditioned().tolist() == list(np.array(expect)[keep])
    assert demo.well_conditioned(min_elbow_offset=0.0, min_axis_angle=0.0).all()
    wrist_on_shoulder = well_conditioned_frames(np.zeros((1, 3)), E[:1], np.zeros((1, 3)))
    assert wrist_on_shoulder.tolist() == [False]
    with pytest.raises(InvalidInputError, match=r"Expected min_axis_angle in \[0, pi/2\] \[rad\]"):
        well_conditioned_frames(S, E, W, min_axis_angle=2.0)
    with pytest.raises(InvalidInputError, match=r"one shape \(n, 3\), got \(10, 3\), \(9, 3\)"):
        well_conditioned_frames(S, E[:9], W)


def test_synthetic_data_is_mostly_well_conditioned(demos):
    for d in demos:
        m = d.well_conditioned()
        assert m.shape == (len(d),) and m.dtype == bool
        assert m.mean() > 0.8


# ---------------------------------------------------------------- folds
def test_group_folds_by_trajectory_is_round_robin(demos):
    names = [d.name for d in demos]
    folds = group_folds(demos)
    assert [f.name for f in folds] == names
    assert [f.test for f in folds] == [[i] for i in range(5)]
    assert folds[2].train == [0, 1, 3, 4]
    folds = group_folds(demos, "trajectory", k=2)
    assert [f.test for f in folds] == [[0, 2, 4], [1, 3]]
    assert [f.train for f in folds] == [[1, 3], [0, 2, 4]]
    assert [f.name for f in folds] == [f"{names[0]}+2", f"{names[1]}+{names[3]}"]
    with pytest.raises(InvalidInputError, match=r"^Expected 2 <= k <= 5 recordings, got 6$"):
        group_folds(demos, k=6)
    with pytest.raises(InvalidInputError, match=r"Expected by among \('trajectory', 'subject'"):
        group_folds(demos, "side")


def test_group_folds_by_subject_and_task(demos):
    ds = [
        replace(demos[0], subject=s, task=t, name=f"{s}{t}")
        for s, t in [("b", "x"), ("a", "x"), ("c", "y"), ("a", "y"), ("d", "x")]
    ]
    folds = group_folds(ds, "subject")
    assert [(f.name, f.test) for f in folds] == [("a", [1, 3]), ("b", [0]), ("c", [2]), ("d", [4])]
    assert folds[0].train == [0, 2, 4]
    folds = group_folds(ds, "subject", k=3)  # sorted labels dealt round-robin
    assert [(f.name, f.test) for f in folds] == [("a+d", [1, 3, 4]), ("b", [0]), ("c", [2])]
    assert [(f.name, f.test) for f in group_folds(ds, "task")] == [
        ("x", [0, 1, 4]),
        ("y", [2, 3]),
    ]
    with pytest.raises(
        InvalidInputError, match=re.escape("Expected 2 <= k <= 2 tasks (x, y), got 3")
    ):
        group_folds(ds, "task", k=3)
    with pytest.raises(
        InvalidInputError, match=re.escape("Expected at least 2 tasks (x) to leave one out, got 1")
    ):
        group_folds(ds[:2], "task")


# ---------------------------------------------------------------- consistent sets
def test_legit_sets_pass_the_consistency_check(demos):
    check_consistent(demos)
    # people of other sizes (x0.8 and x1.25) are one unit
    sized = [
        replace(d, shoulder=s * d.shoulder, elbow=s * d.elbow, wrist=s * d.wrist)
        for d, s in zip(demos, [0.8, 1.0, 1.25, 1.0, 1.1], strict=True)
    ]
    check_consistent(sized)
    # recordings of different frames, each with its own down, combine as objects
    Rw = _rot_x(0.7)
    cam = replace(
        demos[0],
        shoulder=demos[0].shoulder @ Rw.T,
        elbow=demos[0].elbow @ Rw.T,
        wrist=demos[0].wrist @ Rw.T,
        down=Rw @ demos[0].down,
    )
    assert len(load_demonstrations([cam, *demos[1:]])) == 5
    with pytest.raises(InconsistentRecordingsError, match="one frame"):
        check_consistent([cam, *demos[1:]])
    check_consistent([cam, *demos[1:]], frames=False)


def test_a_unit_mix_is_refused_naming_the_file(tmp_path, demos):
    d = demos[0].select(slice(0, 200))
    for i in range(3):
        _write_named(tmp_path, d, f"trial{i}")
    _write_named(tmp_path, d, "trial_mm", scale=1000.0)
    L = sum(d.arm_lengths())
    with pytest.raises(InconsistentRecordingsError) as exc:
        load_demonstrations(tmp_path)
    assert str(exc.value) == (
        "Expected one length unit (metres) for all recordings: upper arm + forearm within a "
        f"factor 4 of the set's median {L:.3g} m, got trial_mm.csv ({1000 * L:.4g} m, x1e+03) "
        "(about x1000: millimetres?)"
    )
    (tmp_path / "trial_mm.csv").unlink()
    _write_named(tmp_path, d, "trial_cm", scale=100.0)
    with pytest.raises(InconsistentRecordingsError, match=r"trial_cm\.csv .*centimetres\?\)$"):
        load_demonstrations(tmp_path)
    assert len(load_demonstrations(tmp_path, check=False)) == 4
    # a set entirely in millimetres is not metres either
    for f in tmp_path.iterdir():
        f.unlink()
    for i in range(2):
        _write_named(tmp_path, d, f"mm{i}", scale=1000.0)
    with pytest.raises(
        InconsistentRecordingsError,
        match=r"^Expected positions in metres: upper arm \+ forearm between 0.1 and 3 m, got "
        r"mm0.csv \(\d+\.?\d*\), mm1.csv .*\(about x1000: millimetres\?\)$",
    ):
        load_demonstrations(tmp_path)


def test_a_frame_mix_is_refused_naming_the_files(tmp_path, demos):
    """Files read under their formats' default frames: a z-up arm CSV and y-down OpenPose."""
    d = demos[0].select(slice(0, 200))
    for i in range(2):
        _write_named(tmp_path, d, f"mocap{i}")
    table = np.hstack(
        [d.wrist + 0.3, d.wrist, d.elbow + 0.3, d.elbow, d.shoulder + 0.3, d.shoulder]
    )
    np.savetxt(tmp_path / "camera.txt", table, fmt="%.6f")
    with pytest.raises(InconsistentRecordingsError) as exc:
        load_demonstrations(tmp_path)
    assert str(exc.value) == (
        "Expected the recordings of one set to share one frame (one down direction), got 2: "
        "down = (0, 0, -1) for 2 (mocap0.csv, mocap1.csv); down = (0, 1, 0) for 1 (camera.txt). "
        "Read each setup with its own down= and combine the Demonstration lists"
    )
    # one down for all files: the caller says they share a frame
    assert len(load_demonstrations(tmp_path, down="0,0,-1")) == 3
