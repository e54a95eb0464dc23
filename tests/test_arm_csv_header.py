"""The arm CSV header comment: write_arm_csv -> read_arm_csv gives back the same recording."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from humanlike.datasets import (
    ArmCsvHeaderWarning,
    Demonstration,
    DroppedRowsWarning,
    generate_demonstration,
    load_demonstrations,
    read_arm_csv,
    read_human_assembly,
    write_arm_csv,
)
from humanlike.exceptions import DataFormatError, InvalidInputError

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
UE_LEFT = SHARED_DATA / "ue_adl" / "left" / "ADL001_AL1_L.csv"
ASSEMBLY = SHARED_DATA / "human_assembly" / "Task1_Human1_trial1.txt"


def _assert_same(back: Demonstration, d: Demonstration) -> None:
    """Same arrays and frame fields bit for bit; features to rounding (quaternions made unit)."""
    for key in ("t", "shoulder", "elbow", "wrist", "down"):
        np.testing.assert_array_equal(getattr(back, key), getattr(d, key), err_msg=key)
    for key in ("left", "forward"):
        a, b = getattr(back, key), getattr(d, key)
        assert (a is None) == (b is None), key
        if a is not None:
            np.testing.assert_array_equal(a, b, err_msg=key)
    assert back.side == d.side
    assert back.has_orientation == d.has_orientation
    if d.hand_quat is not None:
        np.testing.assert_allclose(back.hand_quat, d.hand_quat, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(back.target_psi(), d.target_psi())
    np.testing.assert_allclose(back.features(), d.features(), rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def camera_left_arm() -> Demonstration:
    """A synthetic left arm in a y-up camera frame, with a shoulder line (``left``) set."""
    d = generate_demonstration("wipe", 3, n_samples=300)
    C = np.array([[0.0, -1, 0], [0, 0, 1], [-1, 0, 0]])  # x fwd, y left, z up -> camera
    q = d.hand_quat
    return Demonstration(
        t=d.t,
        shoulder=d.shoulder @ C.T,
        elbow=d.elbow @ C.T,
        wrist=d.wrist @ C.T,
        hand_quat=q,
        name="cam_left",
        down=np.array([0.0, -1.0, 0.0]),
        side="left",
        left=np.array([0.0, 0.3, 0.01]) @ C.T,
    )


def test_round_trip_is_exact_without_arguments(tmp_path, camera_left_arm):
    d = camera_left_arm
    back = read_arm_csv(write_arm_csv(d, tmp_path / "cam.csv"))
    _assert_same(back, d)
    # forward (no left) and a position-only recording
    po = Demonstration(
        t=d.t, shoulder=d.shoulder, elbow=d.elbow, wrist=d.wrist, down=d.down, forward=[0, 0, -2.0]
    )
    back = read_arm_csv(write_arm_csv(po, tmp_path / "po.csv"))
    _assert_same(back, po)
    assert back.forward is not None and back.left is None


def test_header_lines_as_documented(tmp_path, camera_left_arm):
    p = write_arm_csv(camera_left_arm, tmp_path / "cam.csv")
    head = p.read_text().splitlines()[:5]
    assert head[:3] == ["# humanlike arm CSV: cam_left", "# down = 0.0,-1.0,0.0", "# side = left"]
    assert head[3].startswith("# left = ") and head[4].startswith("t,shoulder_x,")


def test_arguments_win_over_the_header_with_a_warning(tmp_path, camera_left_arm):
    p = write_arm_csv(camera_left_arm, tmp_path / "cam.csv")
    with pytest.warns(ArmCsvHeaderWarning) as rec:
        back = read_arm_csv(p, down="0,0,-1", side="right", forward="1,0,0")
    msgs = [str(w.message) for w in rec]
    assert msgs[0] == (
        f"{p}: line 2: the header comment gives down = 0.0,-1.0,0.0, the argument "
        "down=0.0,0.0,-1.0; using the argument"
    )
    assert msgs[1] == (
        f"{p}: line 3: the header comment gives side = left, the argument side='right'; "
        "using the argument"
    )
    assert re.fullmatch(
        rf"{re.escape(str(p))}: line 4: the header comment gives left = .*", msgs[2]
    )
    assert len(msgs) == 3
    assert back.side == "right" and back.left is None
    np.testing.assert_array_equal(back.down, [0.0, 0.0, -1.0])
    np.testing.assert_array_equal(back.forward, [1.0, 0.0, 0.0])
    # arguments that agree with the header: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", ArmCsvHeaderWarning)
        read_arm_csv(p, down=(0, -2, 0), side="left")


def test_folder_of_unnamed_files_takes_the_side_from_the_header(tmp_path, camera_left_arm):
    write_arm_csv(camera_left_arm, tmp_path / "cam.csv")
    (d,) = load_demonstrations(tmp_path)  # the name says no side
    assert d.side == "left" and d.left is not None
    np.testing.assert_array_equal(d.down, [0.0, -1.0, 0.0])


def test_header_side_filters_like_a_name_would(tmp_path, camera_left_arm):
    """The default --side right of the CLI must not read a written left arm as a right one:
    the header's side counts as the file's own, like an ``_L`` in its name."""
    p = write_arm_csv(camera_left_arm, tmp_path / "cam.csv")
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            "Expected a right-arm recording (side='right'), got cam.csv, whose header comment "
            "says side = left (line 3); pass side='left' or side=None"
        ),
    ):
        load_demonstrations(p, side="right")
    with pytest.raises(
        InvalidInputError,
        match=re.escape(
            f"Expected right-arm recordings in {tmp_path}, got only left-arm ones by their names "
            "or header comments (cam.csv); pass side='left', or side=None for both arms"
        ),
    ):
        load_demonstrations(tmp_path, side="right")
    with warnings.catch_warnings():
        warnings.simplefilter("error", ArmCsvHeaderWarning)
        (d,) = load_demonstrations(p, side="left")
    _assert_same(d, camera_left_arm)


def test_file_without_a_side_is_read_as_the_side_asked_for(tmp_path):
    p = tmp_path / "theirs.csv"
    p.write_text(HEADER + ROWS)
    assert load_demonstrations(p, side="left")[0].side == "left"
    assert load_demonstrations(p)[0].side == "right"


HEADER = "t,shoulder_x,shoulder_y,shoulder_z,elbow_x,elbow_y,elbow_z,wrist_x,wrist_y,wrist_z\n"
ROWS = "".join(f"{i / 10},0,0,0,0.05,-0.05,-0.27,0.3,-0.05,{-0.2 + 0.001 * i}\n" for i in range(5))


def test_older_one_line_header_is_read(tmp_path):
    p = tmp_path / "old.csv"
    p.write_text("# humanlike arm CSV: old; down = 0,1,0; side = left\n" + HEADER + ROWS)
    d = read_arm_csv(p)
    assert d.side == "left"
    np.testing.assert_array_equal(d.down, [0.0, 1.0, 0.0])


def test_comments_of_other_files_are_not_a_header(tmp_path):
    p = tmp_path / "theirs.csv"
    p.write_text("# exported by someone\n# side = left\n# down = 0,1,0\n" + HEADER + ROWS)
    d = read_arm_csv(p)
    assert d.side == "right"
    np.testing.assert_array_equal(d.down, [0.0, 0.0, -1.0])


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (
            "# side = up\n",
            "line 2: expected side = right or left in the header comment, got 'up'",
        ),
        (
            "# down = 0,0\n",
            "line 2: expected down as three numbers like '0,0,-1' in the header comment, got '0,0'",
        ),
        (
            "# left = 0,nan,1\n",
            "line 2: expected left as three numbers like '0,0,-1' in the header comment, "
            "got '0,nan,1'",
        ),
        (
            "# side = left\n# side = right\n",
            "line 3: expected side once in the header comment, got it again (first at line 2)",
        ),
    ],
)
def test_bad_header_names_the_line(tmp_path, lines, message):
    p = tmp_path / "bad.csv"
    p.write_text("# humanlike arm CSV: bad\n" + lines + HEADER + ROWS)
    with pytest.raises(DataFormatError) as exc:
        read_arm_csv(p)
    assert str(exc.value) == f"{p}: {message}"


# ---------------------------------------------------------------- real recordings
@pytest.mark.skipif(not UE_LEFT.is_file(), reason=f"ue_adl recording not found at {UE_LEFT}")
def test_ue_adl_left_recording_round_trip(tmp_path):
    (d,) = load_demonstrations(UE_LEFT, side=None)
    assert d.side == "left" and d.has_orientation
    p = write_arm_csv(d, tmp_path / "renamed.csv")  # a name that says no side
    _assert_same(read_arm_csv(p), d)
    _assert_same(load_demonstrations(p, side=None)[0], d)


@pytest.mark.skipif(
    not ASSEMBLY.is_file(), reason=f"human_assembly recording not found at {ASSEMBLY}"
)
def test_human_assembly_recording_round_trip(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DroppedRowsWarning)
        d = read_human_assembly(ASSEMBLY)
    assert d.left is not None and not d.has_orientation
    _assert_same(read_arm_csv(write_arm_csv(d, tmp_path / "ha.csv")), d)
