"""``humanlike nav imitate``: refused inputs (fast), the deprecated top-level alias, and a whole
smoke run with resume (slow)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from humanlike.cli import main


def _run(args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_unknown_algorithm_is_refused_by_click(tmp_path):
    res = _run(["nav", "imitate", "--algo", "reinforce", "--out", tmp_path / "o"])
    assert res.exit_code == 2 and "Invalid value for '--algo'" in res.output


def test_model_all_needs_algo_all(tmp_path):
    res = _run(
        [
            "nav",
            "imitate",
            "--algo",
            "bc",
            "--model",
            "all",
            "--preset",
            "smoke",
            "--out",
            tmp_path / "o",
        ]
    )
    assert res.exit_code == 2
    assert "expected one model with a single --algo" in res.output


def test_out_under_a_file_is_refused_before_any_work(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    res = _run(["nav", "imitate", "--algo", "bc", "--out", f / "o"])
    assert res.exit_code == 2
    assert "Expected the parent folder of --out" in res.output


def test_jobs_and_backend_need_the_comparison(tmp_path):
    res = _run(["nav", "imitate", "--algo", "bc", "--jobs", "2", "--out", tmp_path / "o"])
    assert res.exit_code == 2
    assert "expected --jobs and --backend only with --algo all" in res.output
    assert not (tmp_path / "o").exists()


def test_scheduler_needs_the_dask_backend(tmp_path):
    args = ["nav", "imitate", "--algo", "all", "--scheduler", "local", "--out", tmp_path / "o"]
    res = _run(args)
    assert res.exit_code == 2
    assert "expected --backend dask with a scheduler, got --backend local" in res.output


def test_the_top_level_alias_is_hidden_and_points_to_nav_imitate(tmp_path):
    assert "imitate" not in _run(["--help"]).output
    f = tmp_path / "file"
    f.write_text("x")
    res = CliRunner().invoke(main, ["imitate", "--algo", "bc", "--out", str(f / "o")])
    # the alias runs the same command: the same refusal, after the deprecation warning
    assert res.exit_code == 2
    assert "use 'humanlike nav imitate'" in res.output
    assert "Expected the parent folder of --out" in res.output


@pytest.mark.slow
def test_smoke_run_writes_the_report_and_a_rerun_resumes(tmp_path):
    out = tmp_path / "run"
    args = [
        "nav",
        "imitate",
        "--algo",
        "hg-dagger",
        "--model",
        "smil",
        "--preset",
        "smoke",
        "--out",
        out,
    ]
    res = _run(args)
    assert res.exit_code == 0, res.output
    for name in ("report.md", "results.json", "curves.png", "episodes.html"):
        assert (out / name).stat().st_size > 0
    r = json.loads((out / "results.json").read_text())
    assert r["timing"]["resumed_iterations"] == 0
    assert r["evaluation"]["overall"]["episodes"] == 4
    assert len(r["collection"]) == 2 and r["totals"]["takeovers"] >= 0
    assert "traverse-corridor" in (out / "report.md").read_text()
    assert (out / "episodes.html").read_text().count("<canvas") == 4
    res = _run(args)
    assert res.exit_code == 0, res.output
    r2 = json.loads((out / "results.json").read_text())
    assert r2["timing"]["resumed_iterations"] == 2
    assert r2["evaluation"] == r["evaluation"] and r2["totals"] == r["totals"]
