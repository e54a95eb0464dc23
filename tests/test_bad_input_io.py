"""The shared boundary helpers of issue 11: atomic writes and output checks (humanlike._io), and
the refusal of complex, text and ragged input by humanlike._checks."""

from __future__ import annotations

import os
import stat
import sys

import numpy as np
import pytest

from humanlike._checks import as_real_array, check_pose, check_rotation, check_vector
from humanlike._io import (
    atomic_path,
    atomic_write_text,
    check_output_dir,
    check_output_file,
    check_regular_file,
    forget_created_dirs,
    output_dir,
    remove_created_empty_dirs,
)
from humanlike.exceptions import DataFormatError, InvalidInputError


# ------------------------------------------------------------------ atomic writes
def test_atomic_write_replaces_whole_and_keeps_the_usual_mode(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert stat.S_IMODE(p.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["a.txt", "plain.txt"]


def test_a_writer_that_recreates_its_file_still_gets_the_usual_mode(tmp_path):
    # safetensors' save_file (the swivel model files, the shipped one included) recreates the
    # file it is given: the mode is set on what was written, not on mkstemp's 0600 file
    p = tmp_path / "m.bin"
    with atomic_path(p) as tmp:
        tmp.unlink()
        fd = os.open(tmp, os.O_CREAT | os.O_WRONLY, 0o600)
        os.write(fd, b"data")
        os.close(fd)
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert stat.S_IMODE(p.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    p = tmp_path / "plot.png"
    p.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="renderer died"):
        with atomic_path(p) as tmp:
            assert tmp.parent == tmp_path and tmp.suffix == ".png"  # writers pick the format by it
            tmp.write_bytes(b"half a pl")
            raise RuntimeError("renderer died")
    assert p.read_bytes() == b"old"
    assert [f.name for f in tmp_path.iterdir()] == ["plot.png"]


# ------------------------------------------------------------------ output locations
def test_check_output_dir_with_parents(tmp_path):
    deep = check_output_dir(tmp_path / "a" / "b" / "c", parents=True)
    assert deep.is_dir() and list(deep.iterdir()) == []
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(InvalidInputError, match="Expected the parent folder of --out"):
        check_output_dir(f / "sub" / "deeper", parents=True)
    assert not (tmp_path / "f" / "sub").exists() and f.read_text() == "x"


def test_check_output_dir(tmp_path):
    new = check_output_dir(tmp_path / "new")
    assert new.is_dir() and list(new.iterdir()) == []  # created, the probe file removed
    assert check_output_dir(new) == new  # an existing folder is fine
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(InvalidInputError) as err:
        check_output_dir(f, "--report")
    assert str(err.value) == f"Expected --report to be a folder, got {str(f)!r}, an existing file"
    with pytest.raises(InvalidInputError) as err:
        check_output_dir(tmp_path / "a" / "b")
    assert str(err.value) == (
        f"Expected the parent folder of --out {str(tmp_path / 'a' / 'b')!r} to exist, got no "
        f"folder {str(tmp_path / 'a')!r}"
    )


def test_only_the_created_folders_that_stay_empty_are_removed(tmp_path):
    forget_created_dirs()
    (tmp_path / "kept").mkdir()
    check_output_dir(tmp_path / "kept")  # it existed: never removed
    deep = check_output_dir(tmp_path / "a" / "b", parents=True)
    used = check_output_dir(tmp_path / "used")
    (used / "report.md").write_text("x")  # a command wrote here: never removed
    removed = remove_created_empty_dirs()
    assert sorted(removed) == sorted([deep.absolute(), deep.parent.absolute()])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept", "used"]
    assert (used / "report.md").read_text() == "x"
    assert remove_created_empty_dirs() == []  # forgotten after one clean-up


def test_output_dir_removes_only_its_own_empty_folders_when_the_block_fails(tmp_path):
    forget_created_dirs()
    earlier = check_output_dir(tmp_path / "earlier")  # made before the block: the CLI's to clean
    with pytest.raises(RuntimeError, match="refused later"):
        with output_dir(tmp_path / "a" / "b", "out", parents=True) as out:
            assert out.is_dir()
            raise RuntimeError("refused later")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["earlier"]
    with pytest.raises(RuntimeError):
        with output_dir(tmp_path / "kept") as out:
            (out / "partial.json").write_text("{}")  # written: never removed
            raise RuntimeError
    assert (tmp_path / "kept" / "partial.json").exists()
    with output_dir(tmp_path / "done") as out:  # a block that succeeds keeps its folder
        pass
    assert out.is_dir()
    assert remove_created_empty_dirs() == [(tmp_path / "done").absolute(), earlier.absolute()]


def test_check_output_file(tmp_path):
    assert check_output_file(tmp_path / "m.safetensors") == tmp_path / "m.safetensors"
    assert list(tmp_path.iterdir()) == []  # nothing created
    with pytest.raises(
        InvalidInputError, match="^Expected --out to be a file name, got .*a folder"
    ):
        check_output_file(tmp_path)
    with pytest.raises(InvalidInputError, match="^Expected the parent folder of --out"):
        check_output_file(tmp_path / "none" / "m.safetensors")


UNWRITABLE = ["chmod", "kernel", "probe"]


def make_unwritable(how: str, tmp_path, monkeypatch, files: dict[str, str] | None = None):
    """A folder that cannot be written, three ways (CI runs as root, which ignores modes):

    * ``chmod``: a folder of mode 0555 (skipped as root);
    * ``kernel``: ``/sys``, which the kernel refuses to root too (skipped where it is not so,
      and where ``files`` are asked for);
    * ``probe``: a folder whose file creation fails with EACCES, as a read-only one does, by
      a ``tempfile.mkstemp`` (what the probe and every atomic write call) that refuses it.

    ``files`` (name -> text) are written into the folder before it is locked. Returns the
    folder; tmp_path, monkeypatch and the ``restore_modes`` fixture undo the rest.
    """
    import errno
    import tempfile

    if how == "kernel":
        from pathlib import Path

        if files:
            pytest.skip("no file can be put into /sys")
        try:
            fd, name = tempfile.mkstemp(dir="/sys")
        except OSError:
            return Path("/sys")
        os.close(fd)
        os.unlink(name)
        pytest.skip("/sys is missing or writable here")
    if how == "chmod" and hasattr(os, "geteuid") and os.geteuid() == 0:
        pytest.skip("root writes into folders of mode 0555 (the other ways run)")
    ro = tmp_path / "ro"
    ro.mkdir()
    for name, text in (files or {}).items():
        (ro / name).write_text(text)
    if how == "chmod":
        ro.chmod(0o555)
        return ro
    real = tempfile.mkstemp
    locked = str(ro.resolve())

    def refuse(*args, dir=None, **kwargs):
        if dir is not None and os.path.realpath(dir).startswith(locked):
            raise PermissionError(errno.EACCES, "Permission denied", str(dir))
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    return ro


@pytest.fixture
def restore_modes(tmp_path):
    yield
    for p in [tmp_path, *tmp_path.rglob("*")]:
        if p.is_dir():
            p.chmod(0o755)


@pytest.mark.parametrize("how", UNWRITABLE)
def test_an_unwritable_folder_is_refused(tmp_path, monkeypatch, restore_modes, how):
    ro = make_unwritable(how, tmp_path, monkeypatch)
    for check, path in (
        (check_output_dir, ro),
        (check_output_dir, ro / "new"),
        (check_output_file, ro / "x.npz"),
    ):
        with pytest.raises(InvalidInputError) as err:
            check(path, "--out")
        assert str(err.value) == (
            f"Expected --out in a writable folder, got {str(ro)!r}, which cannot be written "
            "(Permission denied)"
        )
    assert not (ro / "new").exists()


@pytest.mark.parametrize("how", UNWRITABLE)
def test_an_atomic_write_into_an_unwritable_folder_leaves_the_old_file(
    tmp_path, monkeypatch, restore_modes, how
):
    ro = make_unwritable(how, tmp_path, monkeypatch, files={"a.txt": "old"})
    with pytest.raises(PermissionError):
        atomic_write_text(ro / "a.txt", "new")
    assert (ro / "a.txt").read_text() == "old"
    assert [f.name for f in ro.iterdir()] == ["a.txt"]


def test_an_output_under_a_regular_file_is_refused(tmp_path):
    f = tmp_path / "f.txt"
    f.write_text("x")
    with pytest.raises(InvalidInputError) as err:
        check_output_dir(f / "sub")
    assert str(err.value) == (
        f"Expected the parent folder of --out {str(f / 'sub')!r} to exist, got no folder {str(f)!r}"
    )
    with pytest.raises(InvalidInputError, match="^Expected the parent folder of --out"):
        check_output_file(f / "m.safetensors")
    assert f.read_text() == "x"


@pytest.mark.skipif(sys.platform == "win32", reason="FIFOs and symlinks")
def test_check_regular_file(tmp_path):
    f = tmp_path / "f.bin"
    f.write_bytes(b"x")
    assert check_regular_file(f, "model file").st_size == 1
    with pytest.raises(DataFormatError, match="^model file not found: "):
        check_regular_file(tmp_path / "none", "model file", DataFormatError)
    with pytest.raises(InvalidInputError, match="got a folder$"):
        check_regular_file(tmp_path, "model file")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(InvalidInputError, match=r"got not a regular file \(FIFO, device\)$"):
        check_regular_file(fifo, "model file")
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    with pytest.raises(InvalidInputError, match="Too many levels of symbolic links"):
        check_regular_file(loop, "model file")


# ------------------------------------------------------------------ real numbers only
@pytest.mark.parametrize(
    ("value", "got"),
    [
        ([1.0, 2j, 0.0], "complex values (the imaginary part would be lost)"),
        (np.array([1.0, 2.0, 3.0]) + 0j, "complex values (the imaginary part would be lost)"),
        (
            np.array([1.0, 2j, 3.0], dtype=object),
            "complex values (the imaginary part would be lost)",
        ),
        (np.array(["1", "2", "3"]), "an array of <U1"),
        (np.array([1.0, "2", 3.0], dtype=object), "text entries"),
        ("1,2,3", "str"),
        ({"x": 1}, "dict"),
        ([1.0, [2.0, 3.0]], "list"),
        ([10**400, 0, 0], "an integer too large for a float"),
        (None, "NoneType"),
    ],
)
def test_as_real_array_refuses(value, got):
    with pytest.raises(InvalidInputError) as err:
        as_real_array(value, "x to be real numbers [m]")
    assert str(err.value) == f"Expected x to be real numbers [m], got {got}"


@pytest.mark.parametrize("value", [[1, 2, 3], [True, False, True], np.arange(3, dtype=np.float32)])
def test_as_real_array_accepts_real_numbers(value):
    a = as_real_array(value, "x")
    assert a.dtype == np.float64 and a.tolist() == np.asarray(value, dtype=float).tolist()


def test_complex_input_is_refused_by_every_check():
    with pytest.raises(
        InvalidInputError, match=r"^Expected q to be a numeric .*got complex values"
    ):
        check_vector(np.zeros(7) + 1e-9j, 7, "q", "[rad]")
    with pytest.raises(InvalidInputError, match=r"^Expected target to be .*got complex values"):
        check_pose(np.eye(4) + 0j, "target")
    with pytest.raises(InvalidInputError, match=r"^Expected R to be .*got complex values"):
        check_rotation(np.eye(3) * (1 + 0j), "R")
    # a finite large value is not called "not finite"
    assert check_vector(np.full(7, 1e200), 7, "q").tolist() == [1e200] * 7


def test_check_range_and_check_int_messages():
    from humanlike._checks import check_int, check_range

    assert check_range(0.5, "slip", 0.0, 1.0, hi_open=True) == 0.5
    assert check_int(np.int64(3), "n", 1) == 3
    for x, message in (
        (1.0, "Expected slip in [0, 1), got 1.0"),
        (-0.1, "Expected slip in [0, 1), got -0.1"),
        (np.nan, "Expected slip to be a finite scalar, got nan"),
        ("0.5", "Expected slip to be a finite scalar, got '0.5'"),
    ):
        with pytest.raises(InvalidInputError) as err:
            check_range(x, "slip", 0.0, 1.0, hi_open=True)
        assert str(err.value) == message
    with pytest.raises(InvalidInputError, match=r"^Expected rate in \(0, inf\) \[Hz\], got 0$"):
        check_range(0, "rate", 0.0, None, "[Hz]", lo_open=True)
    for x in (True, 2.0, "2", 0, None):
        with pytest.raises(InvalidInputError, match=r"^Expected n an integer >= 1, got "):
            check_int(x, "n", 1)


# ------------------------------------------------------------------ the viewer's export
class _NoScene:
    """A meshcat connection whose scene must not be fetched: the path is checked first."""

    def static_html(self):
        raise AssertionError("the scene was fetched before the path was checked")


@pytest.fixture
def viewer_without_server():
    from humanlike import load_robot
    from humanlike.viz import Viewer

    v = Viewer(load_robot("kuka_lwr4"), enabled=False)
    v.enabled, v.vis = True, _NoScene()
    return v


def test_export_html_checks_its_path_before_fetching_the_scene(tmp_path, viewer_without_server):
    f = tmp_path / "f.txt"
    f.write_text("x")
    with pytest.raises(InvalidInputError) as err:  # NotADirectoryError, a traceback, before
        viewer_without_server.export_html(f / "sub" / "scene.html")
    assert str(err.value) == (
        f"Expected path {str(f / 'sub' / 'scene.html')!r} under folders, got {str(f)!r}, a file"
    )
    with pytest.raises(
        InvalidInputError, match=r"^Expected path to be a file name, got .*a folder"
    ):
        viewer_without_server.export_html(tmp_path)
    assert f.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]


@pytest.mark.parametrize("how", UNWRITABLE)
def test_export_html_refuses_an_unwritable_folder(
    tmp_path, monkeypatch, restore_modes, viewer_without_server, how
):
    ro = make_unwritable(how, tmp_path, monkeypatch)
    with pytest.raises(InvalidInputError, match="which cannot be written"):
        viewer_without_server.export_html(ro / "scene.html")


def test_as_path_and_make_output_file(tmp_path):
    from humanlike._io import as_path, make_output_file

    assert as_path(tmp_path / "a", "path") == tmp_path / "a"
    with pytest.raises(DataFormatError) as err:
        as_path(5, "recording", DataFormatError)
    assert str(err.value) == "Expected recording as a file name (str or os.PathLike), got int"
    p = make_output_file(tmp_path / "a" / "b" / "m.bin")  # the folders are made
    assert p.parent.is_dir() and list(p.parent.iterdir()) == []
    (tmp_path / "f").write_text("x")
    with pytest.raises(InvalidInputError) as err:
        make_output_file(tmp_path / "f" / "g" / "m.bin")
    assert str(err.value) == (
        f"Expected path {str(tmp_path / 'f' / 'g' / 'm.bin')!r} under folders, got "
        f"{str(tmp_path / 'f')!r}, a file"
    )
    with pytest.raises(InvalidInputError, match="^Expected path to be a file name, got"):
        make_output_file(tmp_path / "a")
