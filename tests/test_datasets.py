"""Demonstrations, readers, features and the synthetic default data."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from humanlike.datasets import (
    TASKS,
    Demonstration,
    DroppedRowsWarning,
    default_demonstrations,
    generate_demonstration,
    load_demonstrations,
    read_arm_csv,
    read_human_assembly,
    read_kinect_csv,
    split_segments,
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
    cam = Demonstration(t=d.t, shoulder=d.shoulder @ C.T, elbow=d.elbow @ C.T, wrist=d.wrist @ C.T)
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
