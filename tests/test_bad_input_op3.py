"""Bad OP3 files and options (issue 11): model files, checkpoints, demonstration files and
results.json are checked before use; each bad one is refused with its exception class and a
message naming the field, never a raw torch/numpy error, a MemoryError or a silent NaN.

The property tests mutate a valid file with a seeded generator (hypothesis is not installed):
every mutation is either loaded with identical predictions or refused with CheckpointError.
"""

from __future__ import annotations

import io
import json
import os
import signal
import zipfile

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import save_file

from humanlike.exceptions import DataFormatError, InvalidInputError
from humanlike.op3 import train as train_module
from humanlike.op3.dataset import generate_dataset, load_dataset, save_dataset
from humanlike.op3.exceptions import CheckpointError, DatasetFileError
from humanlike.op3.models import build_model, load_model, save_model
from humanlike.op3.report import read_results
from humanlike.op3.train import preset

SHAPE = (3, 145, 145)  # the smallest input Model 1 takes: small and fast files


@pytest.fixture(autouse=True)
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    torch.manual_seed(0)
    net = build_model(4, SHAPE).eval()
    net.set_label_stats(0.1, 0.3)
    p = save_model(net, tmp_path_factory.mktemp("m") / "m.safetensors", {"joint": "roll"})
    return p


def _parts(p):
    with safe_open(str(p), framework="pt") as f:
        return {k: f.get_tensor(k) for k in f.keys()}, dict(f.metadata())


def _rewrite(src, dst, tensors=None, meta=None, config=None):
    t, m = _parts(src)
    t.update(tensors or {})
    m.update(meta or {})
    if config is not None:
        cfg = json.loads(m["config"])
        cfg.update(config)
        m["config"] = json.dumps(cfg)
    m = {k: v for k, v in m.items() if v is not None}
    save_file({k: v for k, v in t.items() if v is not None}, str(dst), m)
    return dst


# ------------------------------------------------------------------ model files
@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"maps": [-1, 24, 36, 48]}, "expected config maps as a list of 4 integers in 1..4096"),
        ({"dropout": 7}, "expected config dropout in [0, 1), got 7"),
        ({"dropout": "0.25"}, "expected config dropout in [0, 1), got '0.25'"),
        ({"lstm_hidden": 0}, "expected config lstm_hidden an integer in 1..4096, got 0"),
        ({"lstm_hidden": 10**9}, "expected config lstm_hidden an integer in 1..4096"),
        ({"lstm_hidden": 36.0}, "expected config lstm_hidden an integer in 1..4096, got 36.0"),
        ({"model": 9}, "expected config model an integer in 1..6, got 9"),
        ({"model": True}, "expected config model an integer in 1..6, got True"),
        ({"stride": "2"}, "expected config stride an integer in 1..16, got '2'"),
        ({"lstm": 1}, "expected config lstm true or false, got 1"),
        ({"input_shape": [1, 145, 145]}, "expected config input_shape (3, H, W)"),
        ({"input_shape": [3, 145]}, "expected config input_shape as a list of 3 integers"),
        ({"input_shape": [3, 40, 40]}, "stored config does not make a model: input_shape"),
        ({"kernels": [[5, 5]] * 3}, "expected config kernels as 4 pairs of integers in 1..64"),
        ({"dense": [100, -50]}, "expected config dense as a list of up to 16 integers"),
        ({"extra": 1}, "unknown ['extra']"),
    ],
)
def test_bad_stored_config_is_refused_naming_the_field(model_file, tmp_path, change, message):
    p = _rewrite(model_file, tmp_path / "bad.safetensors", config=change)
    with pytest.raises(CheckpointError) as err:
        load_model(p)
    assert message in str(err.value)
    assert str(p) in str(err.value)


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ({"config": None}, "expected a stored config (JSON text), got none"),
        ({"config": "{not json"}, "expected the stored config as JSON, got invalid JSON"),
        ({"config": "[1, 2]"}, "expected the stored config as a JSON object, got [1, 2]"),
        ({"config": "null"}, "expected the stored config as a JSON object, got None"),
        ({"meta": "[1]"}, "expected the stored meta as a JSON object"),
        ({"meta": "null"}, "expected the stored meta as a JSON object"),
        ({"format": "humanlike.op3.model/1"}, "expected format 'humanlike.op3.model/2'"),
    ],
)
def test_bad_metadata_is_refused(model_file, tmp_path, meta, message):
    p = _rewrite(model_file, tmp_path / "bad.safetensors", meta=meta)
    with pytest.raises(CheckpointError) as err:
        load_model(p)
    assert message in str(err.value)


def _tensor_cases():
    return [
        ("head.0.weight", "nan", "expected finite values in tensor head.0.weight, got NaN/inf"),
        ("conv1.bias", "inf", "expected finite values in tensor conv1.bias, got NaN/inf"),
        ("lstm.weight_hh_l0", "nan", "expected finite values in tensor lstm.weight_hh_l0"),
        ("conv1.weight", "float64", "expected tensor conv1.weight torch.float32 of shape"),
        ("conv1.weight", "shape", "expected tensor conv1.weight torch.float32 of shape"),
        ("head.0.bias", "drop", "missing tensors ['head.0.bias']"),
        ("label_std", "zero", "expected a positive label_std [rad], got 0.0"),
        ("label_std", "negative", "expected a positive label_std [rad], got -1.0"),
        ("label_mean", "nan", "expected finite values in tensor label_mean"),
    ]


@pytest.mark.parametrize(("name", "how", "message"), _tensor_cases())
def test_bad_stored_tensor_is_refused_naming_it(model_file, tmp_path, name, how, message):
    tensors, _ = _parts(model_file)
    t = tensors[name].clone()
    if how == "nan":
        t.view(-1)[0] = float("nan")
    elif how == "inf":
        t.view(-1)[-1] = float("inf")
    elif how == "float64":
        t = t.double()
    elif how == "shape":
        t = t[:1]
    elif how == "zero":
        t.fill_(0.0)
    elif how == "negative":
        t.fill_(-1.0)
    p = _rewrite(
        model_file, tmp_path / "bad.safetensors", tensors={name: None if how == "drop" else t}
    )
    with pytest.raises(CheckpointError) as err:
        load_model(p)
    assert message in str(err.value)


def test_an_unknown_tensor_is_refused(model_file, tmp_path):
    p = _rewrite(model_file, tmp_path / "bad.safetensors", tensors={"extra": torch.zeros(2)})
    with pytest.raises(CheckpointError, match=r"unknown tensors \['extra'\]"):
        load_model(p)


@pytest.fixture
def alarm():
    """Fail instead of hanging if a read blocks on a FIFO."""
    if not hasattr(signal, "SIGALRM"):
        pytest.skip("needs SIGALRM")

    def boom(*_):
        raise TimeoutError("the loader blocked")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_model_checkpoint_and_data_loaders_refuse_a_fifo_and_a_folder(tmp_path, alarm):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for load, cls in ((load_model, CheckpointError), (load_dataset, DatasetFileError)):
        with pytest.raises(cls, match="not a regular file"):
            load(fifo)
        with pytest.raises(cls, match="got a folder"):
            load(tmp_path)
    with pytest.raises(DataFormatError, match="not a regular file"):
        read_results(fifo)


def test_model_file_mutations_load_identically_or_are_refused(model_file, tmp_path):
    """Every byte mutation: refused with CheckpointError, or the same predictions."""
    net, _ = load_model(model_file)
    x = torch.rand(2, *SHAPE, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        ref = net(x)
    data = model_file.read_bytes()
    header_len = 8 + int.from_bytes(data[:8], "little")
    rng = np.random.default_rng(3)
    p = tmp_path / "mut.safetensors"
    outcomes = {"same": 0, "refused": 0}
    for i in range(60):
        b = bytearray(data)
        if i % 3 == 0:  # the JSON header: config, metadata, offsets
            j = int(rng.integers(8, header_len))
            b[j] = int(rng.integers(32, 127))
        elif i % 3 == 1:  # the weights: a NaN or an exponent byte
            j = int(rng.integers(header_len, len(b) - 4)) & ~3
            b[j : j + 4] = (
                np.float32("nan").tobytes() if rng.random() < 0.5 else bytes([0, 0, 0x80, 0x7F])
            )
        else:  # truncation
            b = b[: int(rng.integers(0, len(b)))]
        p.write_bytes(bytes(b))
        try:
            got, _ = load_model(p)
        except CheckpointError:
            outcomes["refused"] += 1
            continue
        with torch.no_grad():
            out = got(x)
        assert torch.equal(out, ref), f"mutation {i} loaded with other predictions"
        outcomes["same"] += 1
    assert outcomes["refused"] >= 40, outcomes


def test_save_model_is_atomic(model_file, tmp_path, monkeypatch):
    p = tmp_path / "m.safetensors"
    p.write_bytes(model_file.read_bytes())
    import safetensors.torch

    def broken(tensors, filename, metadata=None):
        with open(filename, "wb") as fh:
            fh.write(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(safetensors.torch, "save_file", broken)
    with pytest.raises(OSError, match="disk full"):
        save_model(build_model(1, SHAPE), p)
    assert p.read_bytes() == model_file.read_bytes()
    assert [f.name for f in tmp_path.iterdir()] == ["m.safetensors"]


def test_label_stats_must_be_finite():
    net = build_model(1, SHAPE)
    for mean, std in ((float("nan"), 1.0), (0.0, float("nan")), (0.0, 0.0), (float("inf"), 1.0)):
        with pytest.raises(InvalidInputError, match="finite positive label std"):
            net.set_label_stats(mean, std)


# ------------------------------------------------------------------ checkpoints
@pytest.fixture
def checkpoint(tmp_path):
    """A valid one-epoch checkpoint of Model 1 and what _resume needs to read it."""
    cfg = preset("quick", models=(1,), checkpoint=True, progress=False, height=145, width=145)
    torch.manual_seed(0)
    net = build_model(1, SHAPE)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    loss = net(torch.rand(2, *SHAPE)).pow(2).mean()
    loss.backward()
    opt.step()
    state = {
        "key": train_module._config_key(cfg, 1),
        "net": net.state_dict(),
        "opt": opt.state_dict(),
        "gen": torch.Generator().manual_seed(1).get_state(),
        "order_rng": np.random.default_rng(2).bit_generator.state,
        "torch_rng": torch.get_rng_state(),
        "hist": {"train": [0.5], "val": [0.6]},
        "train_s": 1.0,
        "epoch": 1,
    }
    return cfg, state, tmp_path / "model1_roll.pt"


def _resume(cfg, path):
    net = build_model(1, SHAPE)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    key = train_module._config_key(cfg, 1)
    gen, rng = torch.Generator(), np.random.default_rng(0)
    return train_module._resume(path, key, cfg, net, opt, gen, rng), net


def test_a_valid_checkpoint_resumes(checkpoint):
    cfg, state, p = checkpoint
    torch.save(state, p)
    (hist, train_s, epoch), net = _resume(cfg, p)
    assert (hist, train_s, epoch) == (state["hist"], 1.0, 1)
    for k, v in net.state_dict().items():
        assert torch.equal(v, state["net"][k])


def _nan_weight(s):
    s["net"]["conv1.weight"] = s["net"]["conv1.weight"].clone().fill_(float("nan"))


def _nan_moment(s):
    s["opt"]["state"][0]["exp_avg"] = s["opt"]["state"][0]["exp_avg"].clone().fill_(float("nan"))


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda s: s.pop("net"), "expected the entries"),
        (lambda s: s.update(epoch=99), "expected epoch in 0..2, got 99"),
        (lambda s: s.update(epoch="1"), "expected epoch in 0..2, got '1'"),
        (lambda s: s.update(train_s=float("nan")), "expected train_s >= 0 [s], got nan"),
        (lambda s: s.update(hist={"train": [0.5]}), "expected a history of 1 finite train and val"),
        (lambda s: s["hist"].update(val=[float("inf")]), "expected a history of 1 finite"),
        (_nan_weight, "expected finite values in tensor conv1.weight"),
        (lambda s: s["net"].pop("head.0.bias"), "missing tensors ['head.0.bias']"),
        (_nan_moment, "expected a finite optimiser state"),
        (lambda s: s.update(gen=torch.zeros(3, dtype=torch.uint8)), "generator state does not fit"),
        (lambda s: s.update(key="other"), "belongs to another configuration"),
    ],
)
def test_a_bad_checkpoint_is_refused_before_use(checkpoint, mutate, message):
    cfg, state, p = checkpoint
    mutate(state)
    torch.save(state, p)
    with pytest.raises(CheckpointError) as err:
        _resume(cfg, p)
    assert message in str(err.value)


@pytest.mark.parametrize("content", [b"garbage" * 10, b"", b"PK\x03\x04broken zip"])
def test_garbage_checkpoint_does_not_suggest_unsafe_loading(checkpoint, content):
    cfg, _, p = checkpoint
    p.write_bytes(content)
    with pytest.raises(CheckpointError) as err:
        _resume(cfg, p)
    text = str(err.value)
    assert text.startswith(f"cannot read checkpoint {p}") and "delete it" in text
    assert "weights_only" not in text and "pickle" not in text.lower()


def test_a_pickled_object_in_a_checkpoint_is_not_loaded(checkpoint):
    cfg, _, p = checkpoint
    torch.save({"key": object()}, p)
    with pytest.raises(CheckpointError) as err:
        _resume(cfg, p)
    assert "weights_only" not in str(err.value)


def test_training_options_out_of_range():
    for kw, message in (
        ({"lr": float("nan")}, "expected lr > 0, got nan"),
        ({"lr": -1.0}, "expected lr > 0, got -1.0"),
        ({"seed": -1}, "expected seed >= 0, got -1"),
        ({"threads": 0}, "expected threads >= 1 or None, got 0"),
        ({"height": 0}, "expected height >= 1 [px], got 0"),
        ({"n_test_images": 0}, "expected n_test_images >= 1 or None, got 0"),
    ):
        with pytest.raises(InvalidInputError) as err:
            preset("quick", **kw)
        assert str(err.value) == message


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        # each of these passed validate() before and failed after the rendering (or never)
        ({"n_images": "40"}, "expected n_images an integer, got '40'"),
        ({"epochs": 2.5}, "expected epochs an integer, got 2.5"),
        ({"seed": 1.5}, "expected seed an integer, got 1.5"),
        ({"seed": True}, "expected seed an integer, got True"),
        ({"seed": 2**32}, "expected seed <= 4294967295 (2**32 - 1), got 4294967296"),
        ({"threads": 1.0}, "expected threads an integer or None, got 1.0"),
        ({"lr": "a"}, "expected lr > 0, got 'a'"),
        ({"models": 1}, "expected models as a tuple of model numbers from 1..6, got 1"),
        ({"models": "14"}, "expected models as a tuple of model numbers from 1..6, got '14'"),
        ({"models": (1, 1)}, "expected each model once, got (1, 1)"),
        ({"augment": {}}, "expected augment an AugmentConfig, got dict"),
        (
            {"height": 50},
            "input_shape (3, 50, 288) is too small for Model 1: the feature map vanishes",
        ),
    ],
)
def test_training_options_refused_before_any_rendering(kw, message):
    with pytest.raises(InvalidInputError) as err:
        preset("quick", **kw)
    assert str(err.value).startswith(message), str(err.value)


def test_train_cli_refuses_a_repeated_model_and_a_huge_seed_before_rendering(tmp_path):
    from click.testing import CliRunner

    from humanlike.cli import main
    from humanlike.cli.op3 import MAX_SEED

    assert MAX_SEED == train_module.MAX_SEED
    out = tmp_path / "run"
    for args, message in (
        (["--models", "1,1"], "expected each model number once, got '1,1'"),
        (["--seed", str(2**32)], "4294967296 is not in the range 0<=x<=4294967295"),
    ):
        res = CliRunner().invoke(
            main, ["op3", "train", "--preset", "quick", "--out", str(out), *args]
        )
        assert res.exit_code == 2 and message in res.output, res.output
        assert not out.exists()  # nothing rendered


# ------------------------------------------------------------------ demonstration files
@pytest.fixture(scope="module")
def ds():
    return generate_dataset(6, 24, 32, objects=("ball",), seed=1)


@pytest.fixture
def good(ds, tmp_path):
    return save_dataset(ds, tmp_path / "good.npz")


def _replace_member(src, dst, name, payload):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = payload if info.filename == f"{name}.npy" else zin.read(info)
            zout.writestr(info.filename, data)
    return dst


def _npy(header, body=b""):
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    return buf.getvalue() + body


def test_a_header_claiming_terabytes_is_refused_without_allocating(good, tmp_path):
    # 1.26 TiB of float64 claimed by a header over 48 bytes of data
    shape = (173_000_000_000,)
    header = {"descr": "<f8", "fortran_order": False, "shape": shape}
    p = _replace_member(good, tmp_path / "huge.npz", "q", _npy(header, b"\0" * 48))
    with pytest.raises(DatasetFileError) as err:
        load_dataset(p)
    assert "the array header claims (173000000000,) float64 (1.26 TiB)" in str(err.value)
    assert str(p) in str(err.value) and "[q]" in str(err.value)


def test_a_header_that_disagrees_with_the_data_is_refused(good, tmp_path):
    header = {"descr": "<f8", "fortran_order": False, "shape": (6, 9)}
    p = _replace_member(good, tmp_path / "odd.npz", "q", _npy(header, b"\0" * 8 * 48))
    with pytest.raises(
        DatasetFileError, match=r"claims \(6, 9\) float64 \(432 bytes\), the file stores 384 bytes"
    ):
        load_dataset(p)


def test_an_object_array_is_refused_without_suggesting_allow_pickle(good, tmp_path):
    buf = io.BytesIO()
    np.save(buf, np.array([{"a": 1}] * 6, dtype=object), allow_pickle=True)
    p = _replace_member(good, tmp_path / "obj.npz", "episode", buf.getvalue())
    with pytest.raises(DatasetFileError) as err:
        load_dataset(p)
    assert "got Python objects (a pickle, which humanlike never loads)" in str(err.value)
    assert "allow_pickle" not in str(err.value)


@pytest.mark.parametrize(
    "content",
    [
        b"\x80\x04\x95garbage pickle",  # what np.load would try to unpickle
        np.lib.format.MAGIC_PREFIX + b"\x01\x00garbage",  # a lone .npy
        b"",
        b"PK\x03\x04" + b"\0" * 30,
    ],
)
def test_garbage_npz_does_not_suggest_allow_pickle(tmp_path, content):
    p = tmp_path / "g.npz"
    p.write_bytes(content)
    with pytest.raises(DatasetFileError) as err:
        load_dataset(p)
    assert str(err.value).startswith(f"cannot read OP3 demonstration file {p}")
    assert "allow_pickle" not in str(err.value) and "pickled" not in str(err.value)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        (
            "joint_names",
            ("a",) * 7,
            "expected 8 joint_names (the OP3's joints), got 7: " + str(["a"] * 7),
        ),
        ("q", "nan", "expected finite q, got NaN/inf at frame(s) [0]"),
        ("object_center", "inf", "expected finite object_center, got NaN/inf at frame(s) [0]"),
        ("q", "complex", "expected q of shape (6, 8) float, got (6, 8) complex128"),
        ("episode", "float", "expected episode integers of shape (6,), got float64 (6,)"),
        ("meta", [1, 2], "expected meta as a JSON object, got list"),
        ("object", "big", "expected object indices in 0..0 (object_names), got 0..5"),
        ("images", [[1]], "expected images as a numpy array, got list"),  # AttributeError
        ("key", ["a"] * 6, "expected key as a numpy array, got list"),  # before
    ],
)
def test_inconsistent_data_sets_are_refused_naming_the_field(ds, tmp_path, field, value, message):
    bad = ds.subset(np.arange(len(ds)))
    if value == "nan":
        bad.q[0, 0] = np.nan
    elif value == "inf":
        bad.object_center[0, 0] = np.inf
    elif value == "complex":
        bad.q = bad.q.astype(complex)
    elif value == "float":
        bad.episode = bad.episode.astype(float)
    elif value == "big":
        bad.object = np.arange(len(ds), dtype=np.int8)
    else:
        setattr(bad, field, value)
    with pytest.raises(DatasetFileError) as err:
        save_dataset(bad, tmp_path / "x.npz")
    assert str(err.value) == f"data set: {message}"
    assert not (tmp_path / "x.npz").exists()


def test_a_file_with_foreign_joint_names_is_refused_on_load(good, tmp_path):
    # eight names, none the OP3's: it loaded, then labels() raised a raw ValueError
    names = np.array([f"j{i}" for i in range(8)])
    buf = io.BytesIO()
    np.lib.format.write_array(buf, names)
    p = _replace_member(good, tmp_path / "foreign.npz", "joint_names", buf.getvalue())
    with pytest.raises(DatasetFileError) as err:
        load_dataset(p)
    assert str(err.value) == (
        f"{p}: expected joint_names ['head_pan', 'head_tilt', 'l_sho_pitch', 'l_sho_roll', "
        f"'l_el', 'r_sho_pitch', 'r_sho_roll', 'r_el'] (the OP3's joints, in any order), got "
        f"{names.tolist()}"
    )


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        # () divided by zero, a str was read letter by letter, the others were raw errors or
        # (teleop={}, n_episodes=True) silently replaced by the defaults
        ({"objects": ()}, "expected objects as a non-empty tuple of names from ["),
        ({"objects": "ball"}, "expected objects as a non-empty tuple of names from ["),
        ({"n_episodes": True}, "expected n_episodes >= 1 or None, got True"),
        ({"robot": "op3"}, "Expected robot as an Op3Robot (humanlike.load_robot('op3')) or None"),
        ({"teleop": {}}, "Expected teleop as a TeleopConfig or None, got dict"),
        ({"n_images": 10**9, "height": 360, "width": 640}, "expected images that fit this "),
    ],
)
def test_generate_dataset_refuses_bad_objects_and_helpers(kw, message):
    args = {"n_images": 3, "height": 24, "width": 32, **kw}
    with pytest.raises(InvalidInputError) as err:
        generate_dataset(**args)
    assert str(err.value).startswith(message), str(err.value)


def test_renderer_and_symmetric_q_refuse_bad_arguments():
    from humanlike.op3 import load_op3
    from humanlike.op3.render import Renderer

    robot = load_op3()
    with pytest.raises(InvalidInputError) as err:
        Renderer(None, 10, 10)  # AttributeError before
    assert str(err.value) == (
        "Expected robot as an Op3Robot (humanlike.load_robot('op3')), got NoneType"
    )
    with pytest.raises(InvalidInputError) as err:
        Renderer(robot, 10, 12).render(np.zeros(8), obj="ball")  # AttributeError before
    assert str(err.value) == (
        "Expected obj as a PlacedObject (humanlike.op3.scene.place_object) or None, got str"
    )
    with pytest.raises(InvalidInputError) as err:
        robot.symmetric_q(np.nan, 0.0, 0.0)  # NaN went into q before
    assert str(err.value) == "Expected pitch to be a finite scalar [rad], got nan"
    with pytest.raises(InvalidInputError) as err:
        robot.symmetric_q(0.0, 0.0, 0.0, head=(1.0,))  # IndexError before
    assert str(err.value) == "Expected head (pan, tilt) to have shape (2,) [rad], got shape (1,)"


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        # a step <= 0 froze or reversed the servo and NaN made q NaN, all without a word
        ({"max_step": -0.1}, "Expected max_step in (0, inf) [rad], got -0.1"),
        ({"max_step": 0}, "Expected max_step in (0, inf) [rad], got 0"),
        ({"max_step": float("nan")}, "Expected max_step to be a finite scalar [rad], got nan"),
        ({"grasp_tolerance": -1}, "Expected grasp_tolerance in [0, inf) [m], got -1"),
        ({"max_frames": 2.5}, "expected max_frames an integer >= 1 or None, got 2.5"),
        ({"seed": -1}, "Expected seed an integer >= 0, got -1"),
        ({"robot": "op3"}, "Expected robot as an Op3Robot (humanlike.load_robot('op3')) or None"),
        ({"models": {"roll": "m.safetensors"}}, "Expected models['roll'] as an OP3 model"),
    ],
)
def test_closed_loop_arguments_are_checked_before_the_run(kw, message):
    from humanlike.op3.closed_loop import run_closed_loop

    args = {"models": {"roll": build_model(1, SHAPE)}, "max_frames": 2, **kw}
    with pytest.raises(InvalidInputError) as err:
        run_closed_loop(**args)
    assert str(err.value).startswith(message), str(err.value)


def test_augment_helpers_refuse_nan_labels_and_bad_counts():
    from humanlike.op3.augment import oversample_rare, split_indices
    from humanlike.op3.scene import place_object

    rng = np.random.default_rng(0)
    with pytest.raises(InvalidInputError) as err:  # numpy's ValueError before
        oversample_rare(np.array([0.1, np.nan, 0.2]), 20, 0.5, rng)
    assert str(err.value) == "expected finite labels [rad], got NaN/inf at [1]"
    with pytest.raises(InvalidInputError) as err:
        oversample_rare(np.array([0.1, 0.2]), 0, 0.5, rng)
    assert str(err.value) == "Expected bins an integer in 1..10000, got 0"
    with pytest.raises(InvalidInputError) as err:  # numpy's AxisError before
        split_indices(10.5, 0.2, rng)
    assert str(err.value) == "expected at least 2 frames to split, got 10.5"
    with pytest.raises(InvalidInputError) as err:
        place_object("ball", None)
    assert str(err.value) == (
        "Expected rng as a numpy.random.Generator (np.random.default_rng(seed)), got NoneType"
    )


def test_dataset_mutations_load_or_are_refused(good, ds, tmp_path):
    data = good.read_bytes()
    rng = np.random.default_rng(5)
    p = tmp_path / "mut.npz"
    refused = 0
    for _ in range(40):
        b = bytearray(data)
        j = int(rng.integers(0, len(b)))
        if rng.random() < 0.5:
            b[j] = int(rng.integers(0, 256))
        else:
            del b[j:]
        p.write_bytes(bytes(b))
        try:
            back = load_dataset(p)
        except DatasetFileError:
            refused += 1
            continue
        assert np.array_equal(back.images, ds.images) and np.array_equal(back.q, ds.q)
    assert refused >= 20


# ------------------------------------------------------------------ results.json
@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "expected the JSON written by humanlike op3 train, got invalid JSON"),
        ("[1, 2]", "expected a JSON object, got [1, 2]"),
        ("{}", "expected the field 'joint', missing"),
    ],
)
def test_corrupt_results_json(tmp_path, content, message):
    p = tmp_path / "results.json"
    p.write_text(content)
    with pytest.raises(DataFormatError) as err:
        read_results(p)
    assert str(err.value).startswith(f"{p}: {message}")


def test_write_report_checks_the_results_it_is_given(tmp_path):
    from humanlike.op3.report import write_report

    with pytest.raises(DataFormatError) as err:  # a raw KeyError before
        write_report({}, tmp_path / "run")
    assert str(err.value) == "results: expected the field 'joint', missing"
    (tmp_path / "f").write_text("x")
    with pytest.raises(DataFormatError) as err:
        write_report([], tmp_path / "f")
    assert str(err.value) == "results: expected a JSON object, got []"
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------ arguments
def test_predict_refuses_float_images():
    from humanlike.op3.exceptions import ImageShapeError
    from humanlike.op3.train import predict

    net = build_model(1, SHAPE)
    with pytest.raises(ImageShapeError) as err:
        predict(net, np.zeros((2, 145, 145, 3)))  # float images would be scaled twice
    assert (
        str(err.value)
        == "expected images uint8 of shape (N, H, W, 3), got float64 (2, 145, 145, 3)"
    )


def test_predict_and_to_tensor_refuse_what_they_cannot_read():
    from humanlike.op3.exceptions import ImageShapeError
    from humanlike.op3.train import predict, to_tensor

    net = build_model(1, SHAPE)
    img = np.zeros((2, 145, 145, 3), np.uint8)
    for bs in (0, -1, 2.0):  # -1 returned an empty array, 0 a raw ValueError
        with pytest.raises(InvalidInputError) as err:
            predict(net, img, batch_size=bs)
        assert str(err.value) == f"Expected batch_size an integer >= 1, got {bs!r}"
    with pytest.raises(InvalidInputError) as err:
        predict(None, img)
    assert str(err.value) == "Expected net as an OP3 model (Op3Net), got NoneType"
    for bad in (np.zeros((1, 4, 4, 3)), np.zeros((4, 4, 3), np.uint8)):  # scaled twice / raw
        with pytest.raises(ImageShapeError) as err:
            to_tensor(bad)
        assert str(err.value) == (
            f"expected images uint8 of shape (N, H, W, 3), got {bad.dtype} {bad.shape}"
        )


def test_the_network_refuses_uint8_non_tensor_and_nan_images():
    from humanlike.op3.exceptions import ImageShapeError

    net = build_model(1, SHAPE).eval()
    tail = "; uint8 images (N, H, W, 3) go through humanlike.op3.train.predict or to_tensor"
    head = "expected a float image tensor in [0, 1] of shape (N, 3, H, W), got "
    # a uint8 tensor was read as values up to 255: a silent wrong prediction before
    with pytest.raises(ImageShapeError) as err:
        net(torch.zeros((1, *SHAPE), dtype=torch.uint8))
    assert str(err.value) == head + "a torch.uint8 tensor" + tail
    with pytest.raises(ImageShapeError) as err:
        net(np.zeros((1, *SHAPE), np.float32))
    assert str(err.value) == head + "ndarray" + tail
    with pytest.raises(InvalidInputError) as err:
        net(torch.full((1, *SHAPE), float("nan")))
    assert str(err.value) == "expected finite image values in [0, 1], got NaN/inf entries"
    x = torch.rand((1, *SHAPE), generator=torch.Generator().manual_seed(0))
    with torch.no_grad():  # float64 is cast to the weights' dtype (a raw RuntimeError before)
        assert torch.equal(net(x.double()), net(x))


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"dropout": 2.0}, "Expected dropout in [0, 1), got 2.0"),
        ({"stride": 0}, "Expected stride an integer in 1..16, got 0"),
        ({"dense": (100, 0)}, "Expected dense as a sequence of up to 16 integers in 1..65536"),
        ({"maps": (12, 24)}, "Expected maps as a sequence of 4 integers in 1..4096"),
        ({"lstm": True}, "expected model options among ['maps', 'stride', 'pool', 'dropout'"),
        ({"foo": 1}, "expected model options among"),
    ],
)
def test_build_model_options_are_checked(kw, message):
    # raw ValueError (dropout), TypeError (unknown or fixed fields) or torch errors before
    with pytest.raises(InvalidInputError) as err:
        build_model(1, SHAPE, **kw)
    assert str(err.value).startswith(message), str(err.value)


def test_a_huge_input_is_refused_before_torch_allocates_it():
    from click.testing import CliRunner

    from humanlike.cli import main

    with pytest.raises(InvalidInputError) as err:
        build_model(1, (3, 99999, 99999))  # 46 GB asked of torch's allocator before
    assert str(err.value) == (
        "expected input_shape (3, height, width) with sides of at most 8192 px, "
        "got (3, 99999, 99999)"
    )
    res = CliRunner().invoke(main, ["op3", "summary", "--height", "99999", "--models", "1"])
    assert res.exit_code != 0 and "with sides of at most 8192 px" in res.output, res.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((0, 24, 32), "expected n_images an integer >= 1, got 0"),
        ((2.5, 24, 32), "expected n_images an integer >= 1, got 2.5"),
        ((3, 0, 32), "expected height an integer >= 1, got 0"),
        ((3, 24, "32"), "expected width an integer >= 1, got '32'"),
    ],
)
def test_generate_dataset_arguments(args, message):
    with pytest.raises(InvalidInputError) as err:
        generate_dataset(*args)
    assert str(err.value) == message
    with pytest.raises(InvalidInputError, match="expected seed an integer >= 0, got -1"):
        generate_dataset(3, 24, 32, seed=-1)


@pytest.mark.parametrize(
    ("model", "shape"),
    [(True, SHAPE), (1.5, SHAPE), (1, (3, "a", 5)), (1, (3, 145)), (1, 145), (1, (3, -145, 145))],
)
def test_model_config_arguments(model, shape):
    from humanlike.op3.models import model_config

    with pytest.raises(InvalidInputError, match=r"expected (a model number in 1..6|input_shape)"):
        model_config(model, shape)


def test_labels_arguments(ds):
    for lookahead in (-1, 1.5, "2", True):
        with pytest.raises(InvalidInputError, match="expected lookahead >= 0 frames"):
            ds.labels("roll", lookahead)
    with pytest.raises(InvalidInputError, match="expected joint 'roll' or 'pitch', got 3"):
        ds.labels(3)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"slip": 1.5}, "Expected slip in [0, 1), got 1.5"),
        ({"step": 0}, "Expected step in (0, 1] [rad], got 0"),
        ({"step": float("nan")}, "Expected step to be a finite scalar [rad], got nan"),
        ({"max_frames": 2.5}, "Expected max_frames an integer in 1..1000000, got 2.5"),
        ({"start_jitter": -1}, "Expected start_jitter an integer in 0..1000, got -1"),
        ({"squeeze": "0.1"}, "Expected squeeze to be a finite scalar [m], got '0.1'"),
    ],
)
def test_teleop_config_ranges(kw, message):
    from humanlike.op3.teleop import TeleopConfig

    with pytest.raises(InvalidInputError) as err:
        TeleopConfig(**kw)
    assert str(err.value) == message


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"val_fraction": 1.0}, "Expected val_fraction in (0, 1), got 1.0"),
        ({"val_fraction": float("nan")}, "Expected val_fraction to be a finite scalar, got nan"),
        ({"brightness": -1}, "Expected brightness in [0, 1), got -1"),
        ({"oversample_bins": True}, "Expected oversample_bins an integer in 1..10000, got True"),
        ({"label_noise": -0.1}, "Expected label_noise in [0, inf) [rad], got -0.1"),
        ({"max_rotation": 4.0}, "Expected max_rotation in [0, 3.14159] [rad], got 4.0"),
    ],
)
def test_augment_config_ranges(kw, message):
    from humanlike.op3.augment import AugmentConfig

    with pytest.raises(InvalidInputError) as err:
        AugmentConfig(**kw)
    assert str(err.value) == message


# ------------------------------------------------------------------ paths and objects
@pytest.mark.parametrize(
    ("call", "cls", "message"),
    [
        (
            lambda p, ds: load_model(5),
            CheckpointError,
            "Expected OP3 model file as a file name (str or os.PathLike), got int",
        ),
        (
            lambda p, ds: load_dataset(5),
            DatasetFileError,
            "Expected OP3 demonstration file as a file name (str or os.PathLike), got int",
        ),
        (
            lambda p, ds: read_results(5),
            DataFormatError,
            "Expected results.json of a training run as a file name (str or os.PathLike), got int",
        ),
        (
            lambda p, ds: save_model("net", p / "m.safetensors"),
            InvalidInputError,
            "Expected net as an OP3 model (Op3Net), got str",
        ),
        (
            lambda p, ds: save_model(build_model(1, SHAPE), p),
            InvalidInputError,
            "Expected path to be a file name, got ",
        ),
        (
            lambda p, ds: save_model(build_model(1, SHAPE), p / "f.txt" / "m.safetensors"),
            InvalidInputError,
            "Expected path ",
        ),
        (
            lambda p, ds: save_dataset("ds", p / "d.npz"),
            InvalidInputError,
            "Expected ds as an Op3Dataset, got str",
        ),
        (
            lambda p, ds: save_dataset(ds, p),
            InvalidInputError,
            "Expected path to be a file name, got ",
        ),
        (
            lambda p, ds: save_dataset(ds, 5),
            InvalidInputError,
            "Expected path as a file name (str or os.PathLike), got int",
        ),
        (
            lambda p, ds: ds.subset("x"),
            InvalidInputError,
            "Expected idx as integer indices, a slice",
        ),
        (
            lambda p, ds: ds.subset(np.array([99])),
            InvalidInputError,
            "Expected idx as integer indices, a slice or a boolean mask of 6 frames, got ndarray",
        ),
    ],
)
def test_op3_files_and_objects_refused_by_name(tmp_path, ds, call, cls, message):
    # raw TypeError, IsADirectoryError, AttributeError and IndexError before
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(cls) as err:
        call(tmp_path, ds)
    assert str(err.value).startswith(message), str(err.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]  # nothing written


def test_hand_ik_refuses_no_iterations_and_a_zero_tolerance():
    from humanlike.op3 import load_op3
    from humanlike.op3.teleop import hand_ik

    robot, target = load_op3(), np.array([0.15, -0.06, 0.03])
    with pytest.raises(InvalidInputError) as err:  # returned the seed and an error of inf
        hand_ik(robot, target, iters=0)
    assert str(err.value) == "Expected iters an integer >= 1, got 0"
    with pytest.raises(InvalidInputError) as err:
        hand_ik(robot, target, tol=0.0)
    assert str(err.value) == "Expected tol in (0, inf) [m], got 0.0"
