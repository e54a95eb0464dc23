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


def test_set_refuses_text_without_a_value(tmp_path):
    res = CliRunner().invoke(
        main, ["fit", "--set", "train_rate_hz", "--out", str(tmp_path / "m.safetensors")]
    )
    assert res.exit_code != 0 and "expected KEY=VALUE" in res.output
