"""``humanlike fit --card``: the model card names the data, keeps its licence, holds the numbers."""

from __future__ import annotations

from click.testing import CliRunner

from humanlike.cli import main
from humanlike.datasets import default_demonstrations, write_arm_csv


def test_fit_card_keeps_the_data_licence_and_the_evaluation(tmp_path):
    data = tmp_path / "corpus"
    data.mkdir()
    (data / "LICENSE").write_text("Test licence: keep this notice with derived models.\n")
    for i, d in enumerate(default_demonstrations(0)[:3]):
        write_arm_csv(d, data / f"S{i}_{d.name}.csv")
    out = tmp_path / "m.safetensors"
    res = CliRunner().invoke(
        main,
        [
            "fit",
            "--model",
            "ffnn",
            "--data",
            str(data),
            "--epochs",
            "2",
            "--set",
            "train_rate_hz=3",
            "--card",
            "--card-eval",
            "trajectory",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    card = out.with_suffix(".md").read_text()
    assert "Test licence: keep this notice with derived models." in card
    assert "| `train_rate_hz` | 3 |" in card
    assert "leave-one-trajectory-out, 3 folds" in card and "| FFNN |" in card
    # the card's training-frame count is the model's own
    import humanlike

    m = humanlike.load_swivel(out)
    assert f"{m.train_info_['n_train']} training frames" in card
    assert m.config.train_rate_hz == 3


def test_fit_card_of_an_ensemble_scores_the_ensemble_held_out(tmp_path):
    data = tmp_path / "corpus"
    data.mkdir()
    for i, d in enumerate(default_demonstrations(0)[:3]):
        write_arm_csv(d, data / f"S{i}_{d.name}.csv")
    out = tmp_path / "m.safetensors"
    args = ["fit", "--model", "ffnn", "--data", str(data), "--epochs", "2", "--ensemble", "2"]
    args += ["--set", "train_rate_hz=3", "--card", "--card-eval", "trajectory", "--out", str(out)]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    card = out.with_suffix(".md").read_text()
    assert "| FFNN ensemble of 2 (the recipe's mean prediction) |" in card
    assert "| FFNN, one network (mean over the 2 seeds) |" in card


def test_set_refuses_text_without_a_value(tmp_path):
    res = CliRunner().invoke(
        main, ["fit", "--set", "train_rate_hz", "--out", str(tmp_path / "m.safetensors")]
    )
    assert res.exit_code != 0 and "expected KEY=VALUE" in res.output


def test_fit_init_human_adapts_the_shipped_model_to_new_recordings(tmp_path):
    """`humanlike fit --init human --data NEW`: a new person whose elbow sits 0.4 rad further
    out than the shipped model expects; the adapted file predicts them better."""
    from helpers import rotate_elbow

    import humanlike
    from humanlike.swivel import angle_rmse

    d = default_demonstrations(0)[0].select(slice(0, 900))  # 30 s at 30 Hz
    new = rotate_elbow(d, 0.4, "new_person")
    path = write_arm_csv(new, tmp_path / "new_person.csv")
    out = tmp_path / "adapted.safetensors"
    res = CliRunner().invoke(
        main, ["fit", "--init", "human", "--data", str(path), "--seconds", "20", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    base, adapted = humanlike.load_swivel("human"), humanlike.load_swivel(out)
    assert adapted.adaptation_ is not None and adapted.n_members == base.n_members
    test = humanlike.datasets.read_arm_csv(path).select(slice(600, 900))  # the last 10 s
    y = test.psi()
    before = angle_rmse(base.predict_demo(test), y)
    after = angle_rmse(adapted.predict_demo(test), y)
    assert after < 0.8 * before, (before, after)


def test_fit_init_without_data_is_refused(tmp_path):
    res = CliRunner().invoke(main, ["fit", "--init", "human", "--out", str(tmp_path / "a.st")])
    assert res.exit_code != 0 and "--init adapts a model to --data" in res.output


def test_fit_init_refuses_options_it_would_ignore(tmp_path):
    res = CliRunner().invoke(
        main,
        ["fit", "--init", "human", "--data", str(tmp_path), "--card", "--out", str(tmp_path / "a")],
    )
    assert res.exit_code != 0 and "--card would be ignored" in res.output
