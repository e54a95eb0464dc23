"""OP3 training: it learns, what it saves is what it trained, the report says what results.json
says, and a resume gives the run an interruption broke off.

The demonstrations of the ``quick`` preset (40 frames at 160 x 288 px and 16 test frames) are
rendered once per module and copied into every run folder, where ``run_training`` reuses them.
"""

import json
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.exceptions import InvalidInputError
from humanlike.op3 import train as train_module
from humanlike.op3.augment import AugmentConfig, split_indices
from humanlike.op3.dataset import load_dataset
from humanlike.op3.exceptions import CheckpointError
from humanlike.op3.models import build_model, load_model
from humanlike.op3.train import predict, preset, run_training
from humanlike.parallel import JobError

KEYS = {"train_loss", "val_loss", "n_params", "train_s", "test_s", "test_mse"}
# Enough optimiser steps to learn on 32 frames: batch 2, 8 epochs, no augmentation (chosen so
# that seeds 0-5 all learn with a wide margin: last/first train loss <= 0.46, training-frame
# MSE <= 0.48 of the constant prediction's).
LEARN = {
    "models": (1,),
    "epochs": 8,
    "batch_size": 2,
    "lr": 1e-3,
    "augment": AugmentConfig(brightness=0.0, max_rotation=0.0, label_noise=0.0),
    "progress": False,
}


@pytest.fixture(autouse=True)
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="module")
def quick_data(tmp_path_factory):
    """The quick preset's rendered demonstrations (``data/`` of a run folder)."""
    out = tmp_path_factory.mktemp("quick_data")
    train_module._data(preset("quick", progress=False), out)
    return out / "data"


def _folder(tmp_path, quick_data, name):
    out = tmp_path / name
    shutil.copytree(quick_data, out / "data")
    return out


@pytest.fixture(scope="module")
def learned(tmp_path_factory, quick_data):
    """``(cfg, results, out)`` of Model 1 trained long enough to learn."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    out = _folder(tmp_path_factory.mktemp("learned"), quick_data, "run")
    cfg = preset("quick", **LEARN)
    yield cfg, run_training(cfg, out), out
    torch.set_num_threads(n)


def _datasets(cfg, out):
    train = load_dataset(next((out / "data").glob("demos_*.npz")), (cfg.height, cfg.width))
    test = load_dataset(next((out / "data").glob("test_*.npz")), (cfg.height, cfg.width))
    return train, test


def test_training_loss_falls_and_the_model_beats_the_training_mean(learned):
    cfg, results, out = learned
    r = results["models"]["1"]
    train_loss = r["history"]["train"]
    assert len(train_loss) == cfg.epochs == len(r["history"]["val"])
    assert train_loss[-1] < 0.7 * train_loss[0]
    train, _ = _datasets(cfg, out)
    y = train.labels(cfg.joint)
    tr, va = split_indices(len(train), cfg.augment.val_fraction, np.random.default_rng(cfg.seed))
    assert (r["n_val"], len(tr) + len(va)) == (len(va), len(train))
    net, meta = load_model(out / "models" / "model1_roll.safetensors")
    mse = float(np.mean((predict(net, train.images[tr]) - y[tr]) ** 2))
    constant = float(np.mean((y[tr] - y[tr].mean()) ** 2))
    assert mse < 0.7 * constant
    # the label normalisation is the training frames' (never the validation frames')
    assert meta["label_mean"] == pytest.approx(y[tr].mean(), rel=1e-6)
    # the recorded validation loss is the saved model's MSE on the held-out frames
    val = float(np.mean((predict(net, train.images[va]) - y[va]) ** 2))
    assert val == pytest.approx(r["history"]["val"][-1], rel=1e-5)
    assert r["val_loss"] == r["history"]["val"][-1] and r["train_loss"] == train_loss[-1]


def test_saved_model_predicts_what_the_run_recorded(learned):
    cfg, results, out = learned
    _, test = _datasets(cfg, out)
    net, meta = load_model(out / "models" / "model1_roll.safetensors")
    assert meta["joint"] == "roll" and meta["resolution"] == [cfg.height, cfg.width]
    assert net.n_params() == build_model(1, (3, cfg.height, cfg.width)).n_params()
    assert results["models"]["1"]["n_params"] == net.n_params()
    pred = predict(net, test.images)
    np.testing.assert_allclose(pred, results["test"]["pred"]["1"], rtol=0, atol=1e-6)
    real = test.labels(cfg.joint)
    np.testing.assert_array_equal(real, results["test"]["real"])
    assert results["models"]["1"]["test_mse"] == pytest.approx(np.mean((pred - real) ** 2))
    assert json.loads((out / "results.json").read_text()) == json.loads(json.dumps(results))


def _report_rows(report):
    rows = {}
    for line in report.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 13 and cells[0].isdigit():
            rows[cells[0]] = cells
    return rows


def test_report_states_the_numbers_of_results_json(learned):
    _, results, out = learned
    rows = _report_rows((out / "report.md").read_text())
    assert set(rows) == {"1"}
    r, cells = results["models"]["1"], rows["1"]
    assert float(cells[2]) == pytest.approx(r["train_loss"], abs=5e-5)
    assert float(cells[4]) == pytest.approx(r["val_loss"], abs=5e-5)
    assert float(cells[6]) == pytest.approx(r["test_mse"], abs=5e-5)
    assert int(cells[7].replace(",", "")) == r["n_params"]
    assert float(cells[9]) == pytest.approx(r["train_s"], abs=0.05)
    assert float(cells[11]) == pytest.approx(r["test_s"], abs=0.005)
    # the paper's columns are Table 7 (roll)
    assert (cells[3], cells[5], cells[8]) == ("0.0025", "0.0017", "233,331")
    # where it ran: device, precision, backend, as results.json has them
    text = (out / "report.md").read_text()
    assert results["device"] == "cpu" and results["amp"] == "off"
    assert f"on the CPU, float32 with {results['torch_threads']} thread(s)" in text
    assert f"jobs on {results['backend']}" in text


def test_report_names_an_accelerator_and_its_precision():
    from humanlike.op3.report import _device_text

    assert _device_text({"device": "cuda:0", "amp": "float16"}) == "cuda:0, float16 autocast"
    assert _device_text({}) == "the CPU, float32"  # results.json from before the fields


def test_train_cli_writes_report_and_models(tmp_path, quick_data):
    out = _folder(tmp_path, quick_data, "run")
    args = ["op3", "train", "--preset", "quick", "--joint", "pitch", "--models", "1,4"]
    res = CliRunner().invoke(main, [*args, "--epochs", "1", "--out", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    results = json.loads((out / "results.json").read_text())
    assert set(results["models"]) == {"1", "4"} and results["config"]["epochs"] == 1
    for m, r in results["models"].items():
        assert KEYS <= set(r)
        assert f"Model {m}: train {r['train_loss']:.5f}  val {r['val_loss']:.5f}" in res.output
        net, meta = load_model(out / "models" / f"model{m}_pitch.safetensors")
        assert meta["joint"] == "pitch" and net.cfg.lstm == (m == "4")
    report = (out / "report.md").read_text()
    assert "Table 8" in report and set(_report_rows(report)) == {"1", "4"}
    v1, v4 = results["models"]["1"]["val_loss"], results["models"]["4"]["val_loss"]
    assert (
        f"- Model 4 (CNN-LSTM) vs Model 1 (CNN): validation {v4:.5f} vs {v1:.5f} "
        f"(CNN-LSTM better: {'yes' if v4 < v1 else 'no'})" in report
    )
    assert "(the paper: 1 of 1)" in report
    # `op3 report` rewrites the same report from results.json alone
    (out / "report.md").unlink()
    res = CliRunner().invoke(main, ["op3", "report", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "report.md").read_text() == report


class _Interrupted(Exception):
    pass


RESUMABLE = {"models": (2,), "checkpoint": True, "progress": False}


@pytest.fixture(scope="module")
def whole(tmp_path_factory, quick_data):
    """The uninterrupted checkpointed run that the interrupted ones must reproduce."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    out = _folder(tmp_path_factory.mktemp("whole"), quick_data, "whole")
    yield run_training(preset("quick", **RESUMABLE), out)
    torch.set_num_threads(n)


def test_an_interrupted_run_resumes_to_the_uninterrupted_one(
    tmp_path, quick_data, monkeypatch, whole
):
    cfg = preset("quick", **RESUMABLE)
    out = _folder(tmp_path, quick_data, "broken")
    ckpt = out / "checkpoints" / "model2_roll.pt"
    real_augment = train_module.augment_batch

    def augment_until_the_first_checkpoint(*args):
        if ckpt.is_file():  # epoch 1 is saved: break off in epoch 2
            raise _Interrupted
        return real_augment(*args)

    monkeypatch.setattr(train_module, "augment_batch", augment_until_the_first_checkpoint)
    with pytest.raises(JobError, match=r"op3 model 2 \[roll\]: _Interrupted") as info:
        run_training(cfg, out)
    assert isinstance(info.value.__cause__, _Interrupted)
    assert torch.load(ckpt, weights_only=True)["epoch"] == 1
    monkeypatch.undo()
    resumed = run_training(cfg, out)
    assert resumed["models"]["2"]["history"] == whole["models"]["2"]["history"]
    assert resumed["test"]["pred"] == whole["test"]["pred"]
    again = run_training(cfg, out)  # finds the finished checkpoint: no new epochs
    assert again["models"]["2"]["history"] == whole["models"]["2"]["history"]
    assert again["models"]["2"]["train_s"] == resumed["models"]["2"]["train_s"]
    other = preset("quick", **RESUMABLE, lr=0.01)
    with pytest.raises(JobError, match="CheckpointError: .*another configuration") as info:
        run_training(other, out)
    assert isinstance(info.value.__cause__, CheckpointError)


def test_bad_training_options():
    with pytest.raises(InvalidInputError, match="unknown preset"):
        preset("huge")
    with pytest.raises(InvalidInputError, match="'roll' or 'pitch'"):
        preset("quick", joint="yaw")
    res = CliRunner().invoke(main, ["op3", "train", "--models", "1,9", "--out", "x"])
    assert res.exit_code != 0 and "1..6" in res.output


_KILLED_CHILD = """
import sys, time
import torch
from humanlike.op3 import train
from humanlike.op3.train import preset, run_training

torch.set_num_threads(1)
ckpt, real = train.Path(sys.argv[1]) / "checkpoints" / "model2_roll.pt", train.augment_batch


def augment(*args):
    if ckpt.is_file():  # epoch 1 is saved: wait in epoch 2 for the kill
        print("in epoch 2", flush=True)
        time.sleep(600)
    return real(*args)


train.augment_batch = augment
run_training(preset("quick", models=(2,), checkpoint=True, progress=False), sys.argv[1])
"""


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_a_killed_run_resumes_to_the_uninterrupted_one(tmp_path, quick_data, whole):
    """A process killed (SIGKILL, no cleanup) in epoch 2 resumes from its epoch-1 checkpoint."""
    out = _folder(tmp_path, quick_data, "killed")
    child = subprocess.Popen(
        [sys.executable, "-c", _KILLED_CHILD, str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = child.stdout.readline()  # blocks until the child waits in epoch 2
        assert line.strip() == "in epoch 2", child.stderr.read()
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=60)
        child.stdout.close()
        child.stderr.close()
    assert child.returncode == -signal.SIGKILL
    ckpt_dir = out / "checkpoints"
    assert [p.name for p in ckpt_dir.iterdir()] == ["model2_roll.pt"]  # no torn temporary
    assert torch.load(ckpt_dir / "model2_roll.pt", weights_only=True)["epoch"] == 1
    assert not (out / "results.json").exists()
    resumed = run_training(preset("quick", **RESUMABLE), out)
    assert resumed["models"]["2"]["history"] == whole["models"]["2"]["history"]
    assert resumed["test"]["pred"] == whole["test"]["pred"]


# ---------------------------------------------------------------------- device and precision
def test_auto_device_falls_back_to_the_cpu_and_cuda_without_a_gpu_is_refused(monkeypatch, tmp_path):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert train_module.resolve_device("auto") == torch.device("cpu")
    assert train_module.resolve_device("cpu") == torch.device("cpu")
    want = (
        "expected a CUDA device for device 'cuda', got 0 visible to torch "
        f"{torch.__version__}; use device 'auto' or 'cpu'"
    )
    with pytest.raises(InvalidInputError) as err:
        run_training(preset("quick", device="cuda", progress=False), tmp_path / "run")
    assert str(err.value) == want
    assert not (tmp_path / "run").exists()  # refused before any work
    res = CliRunner().invoke(
        main, ["op3", "train", "--preset", "quick", "--device", "cuda", "--out", str(tmp_path)]
    )
    assert res.exit_code == 2 and want in " ".join(res.output.split())
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    assert train_module.resolve_device("auto") == torch.device("cuda")
    assert train_module.amp_dtype("auto", torch.device("cuda")) == torch.float16
    assert train_module.amp_dtype("auto", torch.device("cpu")) is None
    assert train_module.amp_dtype("bf16", torch.device("cpu")) == torch.bfloat16
    with pytest.raises(InvalidInputError, match=r"^expected device among \('cpu', 'cuda', "):
        preset("quick", device="tpu")
    with pytest.raises(InvalidInputError, match=r"^expected amp among \('auto', 'off', 'fp16'"):
        preset("quick", amp="half")


def _one_epoch(tmp_path, quick_data, name, **kw):
    out = _folder(tmp_path, quick_data, name)
    return run_training(preset("quick", models=(1,), epochs=1, progress=False, **kw), out), out


def test_mixed_precision_trains_through_autocast_on_the_cpu(tmp_path, quick_data):
    """The CUDA code path (autocast, loss in float32, the scaler) with bfloat16 on the CPU:
    the same batches, losses within bfloat16's precision of float32, not equal to them."""
    full, _ = _one_epoch(tmp_path, quick_data, "fp32")
    mixed, out = _one_epoch(tmp_path, quick_data, "bf16", amp="bf16")
    assert (full["device"], full["amp"], mixed["amp"]) == ("cpu", "off", "bfloat16")
    a, b = full["models"]["1"]["history"], mixed["models"]["1"]["history"]
    assert a != b  # autocast ran in bfloat16
    np.testing.assert_allclose(b["train"], a["train"], rtol=0.05)
    np.testing.assert_allclose(b["val"], a["val"], rtol=0.05)
    net, _ = load_model(out / "models" / "model1_roll.safetensors")  # saved in float32
    assert all(v.dtype == torch.float32 for k, v in net.state_dict().items())


@pytest.mark.slow
def test_float16_with_gradient_scaling_resumes_to_the_uninterrupted_run(tmp_path, quick_data):
    """float16 autocast and the gradient scaler (CUDA's default; slow on a CPU): the scaler's
    state is checkpointed and a resumed run gives the uninterrupted one's numbers."""
    kw = {"models": (1,), "epochs": 2, "progress": False, "amp": "fp16", "checkpoint": True}
    whole = run_training(preset("quick", **kw), _folder(tmp_path, quick_data, "whole"))
    out = _folder(tmp_path, quick_data, "resumed")
    run_training(preset("quick", **dict(kw, epochs=1)), out)
    state = torch.load(out / "checkpoints" / "model1_roll.pt", weights_only=True)
    assert state["scaler"]["scale"] > 0 and state["epoch"] == 1
    # a checkpoint of the 1-epoch config is another configuration: take it over under 2 epochs
    state["key"] = train_module._config_key(preset("quick", **kw), 1)
    torch.save(state, out / "checkpoints" / "model1_roll.pt")
    resumed = run_training(preset("quick", **kw), out)
    assert resumed["models"]["1"]["history"] == whole["models"]["1"]["history"]
    assert resumed["test"]["pred"] == whole["test"]["pred"]


@pytest.mark.slow  # a process pool and two trainings: about 20 s on the loaded 2-core machine
def test_models_trained_in_parallel_show_their_progress(tmp_path, quick_data, capsys):
    # the workers draw no bars; before, a --jobs run was silent until its end
    from humanlike.parallel import Backend

    out = _folder(tmp_path, quick_data, "run")
    cfg = preset("quick", models=(5, 6), epochs=1, progress=True)
    run_training(cfg, out, backend=Backend(workers=2, threads=1))
    err = capsys.readouterr().err
    assert "models [roll]" in err and "2/2" in err, err[-500:]


def test_a_lookahead_past_every_episode_is_refused_before_training(tmp_path, quick_data):
    # the quick data are one episode cut at 40 frames: every label became the 40th frame's and
    # the run "trained" to a loss of 0.00000
    out = _folder(tmp_path, quick_data, "run")
    with pytest.raises(InvalidInputError) as err:
        run_training(preset("quick", lookahead=40, progress=False), out)
    assert str(err.value).startswith("expected r_sho_roll labels that vary, got all 40 equal to ")
    assert str(err.value).endswith(" rad (lookahead 40; the longest episode here has 40 frames)")
    assert not (out / "models").exists()
