import json

import pytest
import torch
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.exceptions import InvalidInputError
from humanlike.op3.exceptions import CheckpointError
from humanlike.op3.models import load_model
from humanlike.op3.train import preset, run_training

KEYS = {"train_loss", "val_loss", "n_params", "train_s", "test_s"}


@pytest.fixture(autouse=True)
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_train_quick_cli_writes_report(tmp_path):
    out = tmp_path / "run"
    res = CliRunner().invoke(
        main,
        [
            "op3",
            "train",
            "--preset",
            "quick",
            "--joint",
            "pitch",
            "--models",
            "1,4",
            "--out",
            str(out),
            "--no-progress",
        ],
    )
    assert res.exit_code == 0, res.output
    results = json.loads((out / "results.json").read_text())
    assert set(results["models"]) == {"1", "4"}
    for r in results["models"].values():
        assert KEYS <= set(r)
        assert r["train_loss"] > 0 and r["val_loss"] > 0 and r["train_s"] > 0
    report = (out / "report.md").read_text()
    assert "Table 8" in report
    for col in ("train loss", "val loss", "parameters", "train time", "test time"):
        assert col in report
    assert "CNN-LSTM" in report and "Model 4 (CNN-LSTM) vs Model 1 (CNN)" in report
    assert (out / "loss_curves.png").stat().st_size > 0
    assert (out / "test_predictions.png").stat().st_size > 0
    net, meta = load_model(out / "models" / "model4_pitch.safetensors")
    assert meta["joint"] == "pitch" and net.cfg.lstm


def test_resume_from_checkpoint(tmp_path):
    cfg = preset("quick", models=(2,), checkpoint=True, progress=False)
    first = run_training(cfg, tmp_path)
    assert (tmp_path / "checkpoints" / "model2_roll.pt").is_file()
    again = run_training(cfg, tmp_path)  # finds the finished checkpoint: no new epochs
    assert again["models"]["2"]["history"] == first["models"]["2"]["history"]
    other = preset("quick", models=(2,), checkpoint=True, progress=False, lr=0.01)
    with pytest.raises(CheckpointError, match="another configuration"):
        run_training(other, tmp_path)


def test_bad_training_options():
    with pytest.raises(InvalidInputError, match="unknown preset"):
        preset("huge")
    with pytest.raises(InvalidInputError, match="'roll' or 'pitch'"):
        preset("quick", joint="yaw")
    res = CliRunner().invoke(main, ["op3", "train", "--models", "1,9", "--out", "x"])
    assert res.exit_code != 0 and "1..6" in res.output
