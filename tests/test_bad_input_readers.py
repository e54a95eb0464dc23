"""Bad input to the readers and the Demonstration (issue 11): every case a HumanlikeError whose
message names the argument or the file, never a silent wrong result, a hang or a raw exception.

The property test mutates a valid arm CSV with a seeded generator (hypothesis is not installed):
each mutated file is either read into a finite Demonstration or refused with a HumanlikeError.
"""

from __future__ import annotations

import os
import signal
import sys
import warnings

import numpy as np
import pytest

from humanlike.datasets import (
    ComfortPrior,
    Demonstration,
    check_consistent,
    default_demonstrations,
    generate_demonstration,
    group_folds,
    load_demonstrations,
    load_prior,
    parse_name,
    read_arm_csv,
    read_kinect_csv,
    split_segments,
    well_conditioned_frames,
    write_arm_csv,
)
from humanlike.datasets import readers as readers_module
from humanlike.datasets.features import pose_features
from humanlike.datasets.readers import parse_vector
from humanlike.exceptions import DataFormatError, HumanlikeError, InvalidInputError, ModelFileError

HEADER = "t,shoulder_x,shoulder_y,shoulder_z,elbow_x,elbow_y,elbow_z,wrist_x,wrist_y,wrist_z"


def _rows(n=30):
    t = np.arange(n) * 0.01
    a = 0.3 * np.sin(t * 3)
    S = np.zeros((n, 3))
    E = np.column_stack([0.05 * np.ones(n), 0.05 * np.cos(a), -0.3 * np.ones(n)])
    W = np.column_stack([0.3 * np.ones(n), 0.1 * np.sin(a), -0.35 * np.ones(n)])
    return t, S, E, W


def _csv_text(n=30):
    t, S, E, W = _rows(n)
    table = np.column_stack([t, S, E, W])
    return HEADER + "\n" + "\n".join(",".join(f"{v:.6g}" for v in row) for row in table) + "\n"


@pytest.fixture
def demo():
    return Demonstration(*_rows())


# ------------------------------------------------------------------ the Demonstration
@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("t", [0.0, np.nan], "Expected finite times t [s], got NaN/inf at samples [1]"),
        ("t", [0.0, np.inf], "Expected finite times t [s], got NaN/inf at samples [1]"),
        ("t", [0.0, 1j], "Expected t to be real sample times [s], got complex values"),
        ("t", ["0", "1"], "Expected t to be real sample times [s], got an array of <U1"),
        ("t", [[0.0, 1.0]], "Expected t to have shape (n,) [s], got shape (1, 2)"),
        ("t", "01", "Expected t to be real sample times [s], got str"),
    ],
)
def test_demonstration_refuses_bad_times(field, value, message):
    n = len(value) if isinstance(value, list) and not isinstance(value[0], list) else 2
    kw = {"shoulder": np.zeros((n, 3)), "elbow": np.ones((n, 3)), "wrist": np.full((n, 3), 2.0)}
    kw[field] = value
    with pytest.raises(InvalidInputError) as err:
        Demonstration(**kw)
    assert str(err.value).startswith(message)


@pytest.mark.parametrize("field", ["shoulder", "elbow", "wrist", "hand_quat"])
def test_demonstration_refuses_complex_positions(field, demo):
    width = 4 if field == "hand_quat" else 3
    bad = np.zeros((len(demo), width), dtype=complex)
    bad[:, -1] = 1.0 + 1e-3j
    kw = {"t": demo.t, "shoulder": demo.shoulder, "elbow": demo.elbow, "wrist": demo.wrist}
    kw[field] = bad
    with pytest.raises(InvalidInputError, match=rf"^Expected {field} to be real .*complex"):
        Demonstration(**kw)


@pytest.mark.parametrize(
    ("field", "value"),
    [("down", [0, 0, 0]), ("down", [0, 0, 1j]), ("left", [np.nan, 0, 0]), ("forward", "x")],
)
def test_demonstration_refuses_bad_directions(field, value, demo):
    kw = {"t": demo.t, "shoulder": demo.shoulder, "elbow": demo.elbow, "wrist": demo.wrist}
    with pytest.raises(InvalidInputError, match=rf"^Expected {field} as a"):
        Demonstration(**kw, **{field: value})


def test_all_equal_points_refuse_features_instead_of_dividing_by_zero():
    n = 5
    d = Demonstration(np.arange(n) * 0.1, np.ones((n, 3)), np.ones((n, 3)), np.ones((n, 3)))
    with pytest.raises(InvalidInputError) as err:
        d.features()
    assert str(err.value) == (
        "Expected an arm of positive length to scale the features of 'demo', got median upper "
        "arm 0 m and forearm 0 m (shoulder, elbow and wrist on one point)"
    )


@pytest.mark.parametrize("flag", ["no", "yes", 1, 0.0])
def test_features_refuse_a_use_orientation_that_is_not_a_bool(flag):
    n = 5
    t = np.arange(n) * 0.1
    d = Demonstration(t, np.zeros((n, 3)), np.tile([0.0, 0.0, -0.3], (n, 1)),
                      np.tile([0.25, 0.0, -0.3], (n, 1)))  # fmt: skip
    with pytest.raises(InvalidInputError) as err:
        d.features(flag)
    assert str(err.value) == f"Expected use_orientation True, False or None, got {flag!r}"
    assert d.features(np.bool_(False)).shape == (n, 3)


@pytest.mark.parametrize("length", [0.0, -1.0, np.nan, np.inf, "0.5", 1j])
def test_pose_features_refuses_a_bad_arm_length(length):
    with pytest.raises(InvalidInputError, match="arm_length"):
        pose_features(np.zeros((2, 3)), None, arm_length=length)


def test_pose_features_refuses_complex_and_misshaped_input():
    with pytest.raises(InvalidInputError, match="positions to be real.*complex"):
        pose_features(np.zeros((2, 3), dtype=complex))
    with pytest.raises(InvalidInputError, match=r"positions to have shape \(n, 3\)"):
        pose_features(np.zeros((2, 4)))
    with pytest.raises(InvalidInputError, match=r"rotations to have shape \(2, 3, 3\)"):
        pose_features(np.zeros((2, 3)), np.stack([np.eye(3)] * 3))


@pytest.mark.parametrize("value", [[0, 0, 1j], "0,0", [0, 0, 0], {"x": 1}])
def test_parse_vector_refuses_bad_directions(value):
    with pytest.raises(InvalidInputError, match="^Expected down as three numbers"):
        parse_vector(value)


# ------------------------------------------------------------------ arm CSV content
@pytest.mark.parametrize("column", ["elbow_x", "t", "wrist_z"])
def test_duplicated_column_is_refused_naming_it(tmp_path, column):
    text = _csv_text().splitlines()
    cols = text[0].split(",")
    j = cols.index(column)
    text[0] = ",".join([*cols, column.upper()])  # case and spaces do not make it another column
    text[1:] = [row + "," + row.split(",")[j] for row in text[1:]]
    p = tmp_path / "dup.csv"
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(DataFormatError) as err:
        read_arm_csv(p)
    assert str(err.value) == (
        f"{p}: line 1: expected each column name once, got {column.upper()!r} twice (columns "
        f"{j + 1} and {len(cols) + 1})"
    )


def test_duplicated_kinect_column_is_refused(tmp_path):
    p = tmp_path / "k.csv"
    p.write_text("ShoulderRight.x,ShoulderRight.x\n1,2\n")
    with pytest.raises(DataFormatError, match="'ShoulderRight.x' twice"):
        read_kinect_csv(p)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "expected data rows, found none"),
        (b"\xff\xfe\x00binary\x00" * 20, "expected a UTF-8 text file, got binary data"),
        (HEADER.encode() + b"\n0,0,0", "malformed rows - line 2: 3 columns, expected 10"),
        # one row: the Demonstration's "at least 2 samples" did not name the file (found by
        # tests/test_property_readers.py)
        (_csv_text(1).encode(), "expected at least 2 data rows, got 1"),
    ],
)
def test_empty_binary_and_truncated_files_stay_refused(tmp_path, content, message):
    p = tmp_path / "x.csv"
    p.write_bytes(content)
    with pytest.raises(DataFormatError, match=message):
        read_arm_csv(p)


# ------------------------------------------------------------------ what the path is
def test_missing_file_and_folder(tmp_path):
    with pytest.raises(InvalidInputError) as err:
        read_arm_csv(tmp_path / "nope.csv")
    assert (
        str(err.value) == f"Expected a recording file, got {str(tmp_path / 'nope.csv')!r} (missing)"
    )
    with pytest.raises(InvalidInputError, match=r"^Expected a recording file, got .*, a folder"):
        read_arm_csv(tmp_path)


@pytest.mark.skipif(sys.platform == "win32", reason="symlinks need privileges on Windows")
def test_symlink_loop(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.symlink_to(b)
    b.symlink_to(a)
    with pytest.raises(
        InvalidInputError, match=r"^Expected a readable recording file, got .*a\.csv"
    ):
        read_arm_csv(a)
    with pytest.raises(InvalidInputError, match=r"a\.csv"):
        load_demonstrations(a)


@pytest.fixture
def alarm():
    """Fail instead of hanging if a read blocks (the FIFO case did, before the fix)."""
    if not hasattr(signal, "SIGALRM"):
        pytest.skip("needs SIGALRM")

    def boom(*_):
        raise TimeoutError("the reader blocked")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_fifo_is_refused_without_blocking(tmp_path, alarm):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(InvalidInputError) as err:
        read_arm_csv(fifo)
    assert str(err.value) == (
        f"Expected a regular recording file, got {str(fifo)!r}, a FIFO (named pipe)"
    )
    with pytest.raises(InvalidInputError, match="FIFO"):
        load_demonstrations(fifo)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_dev_zero_is_refused_before_it_fills_the_memory(alarm):
    with pytest.raises(InvalidInputError) as err:
        read_arm_csv("/dev/zero")
    assert str(err.value) == (
        "Expected a regular recording file, got '/dev/zero', a character device"
    )


def test_file_over_the_size_cap(tmp_path, monkeypatch):
    p = tmp_path / "big.csv"
    p.write_text(_csv_text())
    monkeypatch.setattr(readers_module, "MAX_FILE_BYTES", 1024)
    with pytest.raises(DataFormatError, match=r"expected a recording of at most 0 MiB, got"):
        read_arm_csv(p)
    monkeypatch.undo()
    assert len(read_arm_csv(p)) == 30


def test_write_arm_csv_is_atomic(tmp_path, demo, monkeypatch):
    p = tmp_path / "d.csv"
    write_arm_csv(demo, p)
    before = p.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(readers_module, "_csv_rows", broken)
    with pytest.raises(OSError, match="disk full"):
        write_arm_csv(demo.select(slice(0, 5)), p)
    assert p.read_bytes() == before
    assert sorted(f.name for f in tmp_path.iterdir()) == ["d.csv"]  # no temporary left


# ------------------------------------------------------------------ names and folds
def test_messages_of_names_folds_and_segments(demo):
    with pytest.raises(InvalidInputError, match=r"^Expected stem as a file name \(str\), got int"):
        parse_name(5)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="got str at index 1"):
        group_folds([demo, "x.csv"])  # type: ignore[list-item]
    with pytest.raises(InvalidInputError) as err:
        group_folds([demo])
    assert str(err.value) == "Expected at least 2 recordings to leave one out, got 1"
    with pytest.raises(InvalidInputError) as err:
        split_segments(demo, 5)
    assert str(err.value) == (
        "Expected k segments with 2 <= k <= 3 (10 samples each at least) for 'demo' of 30 "
        "samples, got 5"
    )
    for k in (1, True, 2.0):
        with pytest.raises(InvalidInputError, match="2 <= k <= 3"):
            split_segments(demo, k)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError) as err:
        split_segments(demo.select(slice(0, 15)), 2)
    assert str(err.value) == (
        "Expected a recording of at least 20 samples to split into segments (2 or more, 10 "
        "samples each at least), got 'demo' of 15 samples"
    )


# ------------------------------------------------------------------ property: mutated files
def _mutate(text: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(text)
    for _ in range(int(rng.integers(1, 3))):
        op = int(rng.integers(0, 9))
        i = int(rng.integers(0, len(b))) if b else 0
        if op == 0:  # flip a byte
            if b:
                b[i] = int(rng.integers(0, 256))
        elif op == 1:  # delete a span
            del b[i : i + int(rng.integers(1, 40))]
        elif op == 2:  # insert random bytes
            b[i:i] = bytes(rng.integers(0, 256, int(rng.integers(1, 10))).astype(np.uint8))
        elif op == 3:  # truncate
            del b[i:]
        elif op == 4:  # insert a token that parses as a number or not
            tok = [b"nan", b"inf", b"-", b",", b"1e400", b"\n", b"#", b"0x1", b"1j"]
            b[i:i] = tok[int(rng.integers(0, len(tok)))]
        elif op == 5:  # duplicate a line
            lines = bytes(b).split(b"\n")
            k = int(rng.integers(0, len(lines)))
            lines.insert(k, lines[k])
            b = bytearray(b"\n".join(lines))
        elif op in (7, 8):  # blank or scale one field of a data row (a dropout, a jump)
            lines = bytes(b).split(b"\n")
            k = int(rng.integers(1, max(2, len(lines))))
            fields = lines[k].split(b",") if k < len(lines) else []
            if len(fields) > 1:
                j = int(rng.integers(0, len(fields)))
                fields[j] = b"" if op == 7 else fields[j] + b"e3"
                lines[k] = b",".join(fields)
            b = bytearray(b"\n".join(lines))
        else:  # swap two lines (time order)
            lines = bytes(b).split(b"\n")
            j, k = rng.integers(0, len(lines), 2)
            lines[j], lines[k] = lines[k], lines[j]
            b = bytearray(b"\n".join(lines))
    return bytes(b)


def test_mutated_arm_csv_is_read_or_refused_never_a_raw_error(tmp_path):
    rng = np.random.default_rng(11)
    base = _csv_text(40).encode()
    p = tmp_path / "m.csv"
    outcomes = {"read": 0, "refused": 0}
    for _ in range(300):
        p.write_bytes(_mutate(base, rng))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                d = read_arm_csv(p)
            except HumanlikeError:
                outcomes["refused"] += 1
                continue
        outcomes["read"] += 1
        assert np.all(np.diff(d.t) > 0)
        for a in (d.t, d.shoulder, d.elbow, d.wrist):
            assert a.dtype == np.float64 and np.all(np.isfinite(a))
        assert np.all(np.isfinite(d.features()))
    assert outcomes["read"] >= 20 and outcomes["refused"] >= 20, outcomes


# ------------------------------------------------------------------ reader arguments
@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"side": "both"}, "Expected side 'right' or 'left', got 'both'"),
        ({"side": ["right"]}, "Expected side 'right' or 'left', got ['right']"),
        ({"bad_rows": "skip"}, "Expected bad_rows 'drop' or 'raise', got 'skip'"),
        ({"down": "0,0,nan"}, "Expected down as three numbers like '0,0,-1', got '0,0,nan'"),
        ({"forward": [1j, 0, 0]}, "Expected forward as three numbers like '0,0,-1'"),
    ],
)
def test_read_arm_csv_arguments(tmp_path, kw, message):
    p = tmp_path / "a.csv"
    p.write_text(_csv_text())
    with pytest.raises(InvalidInputError) as err:
        read_arm_csv(p, **kw)
    assert str(err.value).startswith(message)


@pytest.mark.parametrize("reader", [read_kinect_csv, readers_module.read_human_assembly])
@pytest.mark.parametrize("rate", [0.0, -30.0, np.nan, "30", 1j])
def test_a_frame_rate_that_is_not_positive_is_refused(tmp_path, reader, rate):
    with pytest.raises(InvalidInputError, match=r"rate"):
        reader(tmp_path / "x.csv", rate=rate)


@pytest.mark.parametrize("path", [5, None, b"x.csv", [3, "a.csv"]])
def test_paths_that_are_not_paths(path):
    with pytest.raises(InvalidInputError, match=r"^Expected (path as a file name|data as)"):
        if isinstance(path, list):
            load_demonstrations(path)
        else:
            read_arm_csv(path)  # type: ignore[arg-type]


# ------------------------------------------------------------------ the rest of the datasets API
def _demo_fixture():
    return Demonstration(*_rows())


@pytest.mark.parametrize(
    ("call", "cls", "message"),
    [
        (lambda d, p: d.select("x"), InvalidInputError, "Expected idx as a slice, integer "),
        (lambda d, p: d.select(np.ones(3, bool)), InvalidInputError, "Expected idx as a slice"),
        (lambda d, p: d.select(slice(0, 1)), InvalidInputError, "Expected at least 2 samples"),
        (
            lambda d, p: d.well_conditioned(min_elbow_offset="x"),
            InvalidInputError,
            "Expected min_elbow_offset >= 0 [m], got 'x'",
        ),
        (
            lambda d, p: d.well_conditioned(min_axis_angle=True),
            InvalidInputError,
            "Expected min_axis_angle in [0, pi/2] [rad], got True",
        ),
        (
            lambda d, p: split_segments("x.csv", 2),
            InvalidInputError,
            "Expected demo as a Demonstration, got str",
        ),
        (
            lambda d, p: write_arm_csv("x", p / "a.csv"),
            InvalidInputError,
            "Expected demo as a Demonstration, got str",
        ),
        (
            lambda d, p: write_arm_csv(d, 5),
            InvalidInputError,
            "Expected path as a file name (str or os.PathLike), got int",
        ),
        (
            lambda d, p: write_arm_csv(d, p),
            InvalidInputError,
            "Expected path to be a file name, got ",
        ),
        (
            lambda d, p: write_arm_csv(d, p / "no" / "a.csv"),
            InvalidInputError,
            "Expected the parent folder of path ",
        ),
        (
            lambda d, p: check_consistent("x"),
            InvalidInputError,
            "Expected demos as a sequence of Demonstration objects, got str",
        ),
        (
            lambda d, p: check_consistent([d, "x"]),
            InvalidInputError,
            "Expected demos as Demonstration objects, got str at index 1",
        ),
        (
            lambda d, p: well_conditioned_frames("x", "y", "z"),
            InvalidInputError,
            "Expected shoulder to be real numbers of shape (n, 3) [m], got str",
        ),
        (
            lambda d, p: generate_demonstration("reach", seed="5"),
            InvalidInputError,
            "Expected seed an integer >= 0, got '5'",
        ),
        (
            lambda d, p: generate_demonstration("reach", n_samples=2.5),
            InvalidInputError,
            "Expected n_samples an integer >= 20, got 2.5",
        ),
        (
            lambda d, p: default_demonstrations("x"),
            InvalidInputError,
            "Expected seed an integer >= 0, got 'x'",
        ),
        (
            lambda d, p: ComfortPrior().save(p),
            InvalidInputError,
            "Expected path to be a file name, got ",
        ),
        (
            lambda d, p: ComfortPrior().save(p / "no" / "prior.json"),
            InvalidInputError,
            "Expected the parent folder of path ",
        ),
        (
            lambda d, p: load_prior(5),
            ModelFileError,
            "Expected prior file as a file name (str or os.PathLike), got int",
        ),
    ],
)
def test_datasets_entry_points_refuse_bad_arguments_by_name(tmp_path, call, cls, message):
    # each was a raw IndexError, TypeError, AttributeError, ValueError or OSError before
    with pytest.raises(cls) as err:
        call(_demo_fixture(), tmp_path)
    assert str(err.value).startswith(message), str(err.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written


def test_the_prior_file_keeps_the_usual_mode(tmp_path):
    # it was written through mkstemp, which makes 0600 files
    import stat

    p = ComfortPrior().save(tmp_path / "prior.json")
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert stat.S_IMODE(p.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)
    assert load_prior(p) == ComfortPrior()
