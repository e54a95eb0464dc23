"""``run_and_save``'s output folder: checked with the project's helper before the work (a bad
``out`` is an ``InvalidInputError``, not a raw ``FileNotFoundError``), and no empty folder left
behind where the scenario is then refused.
"""

from __future__ import annotations

import pytest

from humanlike.control.runner import run_and_save
from humanlike.control.scenarios import ScenarioConfig
from humanlike.exceptions import InvalidInputError


def test_an_out_under_a_file_is_an_invalid_input_error(tmp_path):
    # was NotADirectoryError from a raw mkdir
    f = tmp_path / "f.txt"
    f.write_text("x")
    with pytest.raises(InvalidInputError) as exc:
        run_and_save(ScenarioConfig(name="nullspace", duration=0.01), f / "a" / "o")
    assert str(exc.value) == (
        f"Expected the parent folder of out {str(f / 'a' / 'o')!r} to exist, got no folder "
        f"{str(f / 'a')!r}"
    )


def test_an_out_that_is_a_file_is_an_invalid_input_error(tmp_path):
    # was FileExistsError from a raw mkdir
    f = tmp_path / "f.txt"
    f.write_text("x")
    with pytest.raises(InvalidInputError) as exc:
        run_and_save(ScenarioConfig(name="nullspace", duration=0.01), f)
    assert str(exc.value) == f"Expected out to be a folder, got {str(f)!r}, an existing file"
    assert f.read_text() == "x"


def test_a_bad_config_and_out_are_refused_before_any_folder_is_made(tmp_path):
    with pytest.raises(InvalidInputError) as exc:
        run_and_save(ScenarioConfig(name="pour"), tmp_path / "o")
    assert str(exc.value) == (
        "Expected scenario in ('impedance', 'nullspace', 'teleop'), got 'pour'"
    )
    with pytest.raises(InvalidInputError) as exc:
        run_and_save({"name": "nullspace"}, tmp_path / "o")  # type: ignore[arg-type]
    assert str(exc.value) == "Expected cfg as a ScenarioConfig, got dict"
    with pytest.raises(InvalidInputError) as exc:
        run_and_save(ScenarioConfig(name="nullspace"), 3)  # type: ignore[arg-type]
    assert str(exc.value) == "Expected out as a file name (str or os.PathLike), got int"
    assert list(tmp_path.iterdir()) == []


def test_a_refused_scenario_leaves_no_folder_behind(tmp_path):
    # the impedance scenario refuses a non-finite push only once it runs: the folders made for
    # out (two levels here) were left behind, empty
    cfg = ScenarioConfig(name="impedance", duration=0.01, force=float("nan"))
    with pytest.raises(InvalidInputError, match=r"^Expected wrench to be finite \[N\]"):
        run_and_save(cfg, tmp_path / "a" / "o")
    assert list(tmp_path.iterdir()) == []


def test_a_refused_scenario_keeps_a_folder_that_was_there(tmp_path):
    # only what run_and_save made is removed, and only while empty
    kept = tmp_path / "kept"
    kept.mkdir()
    cfg = ScenarioConfig(name="impedance", duration=0.01, force=float("inf"))
    with pytest.raises(InvalidInputError, match=r"^Expected wrench to be finite \[N\]"):
        run_and_save(cfg, kept)
    with pytest.raises(InvalidInputError, match=r"^Expected wrench to be finite \[N\]"):
        run_and_save(cfg, kept / "new")
    assert kept.is_dir() and list(kept.iterdir()) == []
