"""``humanlike nav world | train | eval`` (the train-and-eval run is slow)."""

import json

import pytest
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.nav import load_world


def test_world_writes_a_loadable_world_file(tmp_path):
    out = tmp_path / "w.json"
    r = CliRunner().invoke(main, ["nav", "world", "--seed", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "solids" in r.output and load_world(out).seed == 2


def test_eval_refuses_a_missing_model_in_one_line(tmp_path):
    r = CliRunner().invoke(
        main, ["nav", "eval", "--model", str(tmp_path / "m.safetensors"), "--out", str(tmp_path)]
    )
    assert r.exit_code == 2
    assert "Error: TaiNet model file not found" in r.output


def test_train_passes_the_operator_s_exploration_mode(tmp_path, monkeypatch):
    import humanlike.nav.train as train

    seen = {}

    def fake_run(preset, out, log):
        seen["explore"] = preset.explore
        raise SystemExit(0)  # stop before any data is made

    monkeypatch.setattr(train, "run_training", fake_run)
    for args, want in (([], "view"), (["--explore", "graph"], "graph")):
        r = CliRunner().invoke(main, ["nav", "train", *args, "--out", str(tmp_path / want)])
        assert r.exit_code == 0, r.output
        assert seen.pop("explore") == want
    r = CliRunner().invoke(main, ["nav", "train", "--explore", "map", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "'map' is not one of 'view', 'graph'" in r.output


def test_eval_passes_its_test_worlds_and_refuses_a_bad_list(tmp_path, monkeypatch):
    import humanlike.nav.evaluate as evaluate

    seen = {}

    def fake_eval(model, out, test_worlds=None, **kw):
        seen["worlds"] = test_worlds
        raise SystemExit(0)

    monkeypatch.setattr(evaluate, "run_evaluation", fake_eval)
    model = tmp_path / "m.safetensors"
    model.write_bytes(b"")
    for text, want in (("100-103", (100, 101, 102, 103)), ("7, 9", (7, 9)), ("5", (5,))):
        r = CliRunner().invoke(
            main,
            ["nav", "eval", "--model", str(model), "--test-worlds", text, "--out", str(tmp_path)],
        )
        assert r.exit_code == 0, r.output
        assert seen.pop("worlds") == want
    for bad in ("100-", "a,b", "103-100", "4,4"):
        r = CliRunner().invoke(
            main,
            ["nav", "eval", "--model", str(model), "--test-worlds", bad, "--out", str(tmp_path)],
        )
        assert r.exit_code == 2 and "--test-worlds" in r.output, (bad, r.output)
        assert "worlds" not in seen


@pytest.mark.slow
def test_train_quick_then_eval_write_the_report(tmp_path):
    r = CliRunner().invoke(
        main, ["nav", "train", "--preset", "quick", "--out", str(tmp_path / "m")]
    )
    assert r.exit_code == 0, r.output
    res = json.loads((tmp_path / "m" / "train.json").read_text())
    assert res["counts"]["train"] and 0.0 < res["history"]["temperature"]
    r = CliRunner().invoke(
        main,
        [
            "nav",
            "eval",
            "--model",
            str(tmp_path / "m" / "tainet.safetensors"),
            "--seconds",
            "10",
            "--test-worlds",
            "100,101",
            "--out",
            str(tmp_path / "e"),
        ],
    )
    assert r.exit_code == 0, r.output
    for name in (
        "report.md",
        "results.json",
        "trajectories.png",
        "angular_velocity.png",
        "angular_velocity_explore.png",
        "confusion.png",
        "run.html",
    ):
        assert (tmp_path / "e" / name).stat().st_size > 0, name
    res = json.loads((tmp_path / "e" / "results.json").read_text())
    assert set(res["explore"]) == {
        "operator",
        "wta",
        "confidence",
        "confidence_raw",
        "local",
        "confidence_speed",
        "wta_prior",
        "confidence_prior",
    }
    assert len(res["log_prior_shift"]) == 5 and "with_prior" in res["unseen_all"]
    assert "mad_confidence_prior" in res["explore_compare"]
    assert "mad_confidence" in res["route"]
    assert res["operator_explore"] == "view" and res["explore_compare"]["explore"] == "view"
    assert res["explore_compare"]["n_frames"] > 0 and "mad_local" in res["route"]
    assert 0.0 <= res["explore"]["confidence"]["split_fraction"] <= 1.0
    assert res["explore"]["operator"]["split_fraction"] is None
    assert res["test_worlds"] == [100, 101]
    for key in ("route", "explore_compare"):
        assert [r["world"] for r in res[f"{key}_worlds"]] == [100, 101]
        n = [r["n_frames"] for r in res[f"{key}_worlds"]]
        mads = [r["mad_wta"] for r in res[f"{key}_worlds"]]
        assert res[f"{key}_pooled"]["n_frames"] == sum(n)
        assert min(mads) <= res[f"{key}_pooled"]["mad_wta"] <= max(mads)
    assert [r["world"] for r in res["explore"]["wta"]["per_world"]] == [100, 101]
    assert set(res["explore_minus_wta"]) == set(res["explore"]) - {"operator", "wta"}


def _refused(r, words):
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and words in r.output, r.output


def test_a_negative_seed_is_refused_by_click(tmp_path):
    for args in (
        ["nav", "world", "--seed", "-1", "--out", str(tmp_path / "w.json")],
        ["nav", "train", "--preset", "quick", "--seed", "-1", "--out", str(tmp_path / "t")],
        ["nav", "imitate", "--preset", "smoke", "--seed", "-1", "--out", str(tmp_path / "i")],
    ):
        _refused(CliRunner().invoke(main, args), "-1 is not in the range x>=0")
    assert list(tmp_path.iterdir()) == []


def test_train_refuses_a_pool_too_small_for_the_preset(tmp_path):
    out = tmp_path / "q"
    r = CliRunner().invoke(
        main, ["nav", "train", "--preset", "quick", "--seconds", "1", "--out", str(out)]
    )
    _refused(r, "Expected a pool of more than the preset's 150 training frames from 2 worlds")
    assert not out.exists()  # the refused run leaves no empty folder


def test_eval_refuses_a_network_saved_without_the_training_meta(tmp_path):
    from humanlike.nav.tainet import TaiNet, save_tainet

    m = tmp_path / "nometa.safetensors"
    save_tainet(TaiNet(), m)
    out = tmp_path / "ev"
    r = CliRunner().invoke(main, ["nav", "eval", "--model", str(m), "--out", str(out)])
    _refused(r, "expected the meta of `humanlike nav train` (a 'preset' object, got none)")
    assert not out.exists()


@pytest.mark.parametrize(
    "change, words",
    [
        ({"bogus": 1}, "got unknown ['bogus']"),
        ({"test_worlds": []}, "preset 'test_worlds' a non-empty list of world seeds, got []"),
        ({"train_worlds": [0, -1]}, "preset 'train_worlds' a non-empty list of world seeds"),
    ],
)
def test_training_preset_checks_the_stored_preset(change, words):
    from dataclasses import asdict

    from humanlike.nav.evaluate import training_preset
    from humanlike.nav.exceptions import NavModelFileError
    from humanlike.nav.train import PRESETS

    stored = {**asdict(PRESETS["quick"]), "train_worlds": [0, 1], "test_worlds": [100]}
    assert training_preset("m", {"preset": stored}) == PRESETS["quick"]
    with pytest.raises(NavModelFileError) as e:
        training_preset("m", {"preset": {**stored, **change}})
    assert words in str(e.value)
    del stored["epochs"]
    with pytest.raises(NavModelFileError, match="every preset field, got"):
        training_preset("m", {"preset": stored})
    counts = {"train": [1, 2, 3, 4, 5]}  # no pool
    with pytest.raises(NavModelFileError, match="'class_counts' with 'train' and 'pool' lists"):
        training_preset("m", {"preset": {**stored, "epochs": 1}, "class_counts": counts})
