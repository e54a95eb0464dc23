"""Bad inputs of the learning package (issue 11): model files and the training options.

* Model files: a seeded mutation test (hypothesis is not installed) mutates valid small model
  files (a residual DCNN ensemble with a calibration, an LSTM, a CFNN) in their JSON metadata
  and in their tensors, many ways; every mutated file is either refused with
  :class:`~humanlike.exceptions.ModelFileError` or loads with predictions identical to the
  original's, batch and single-sample. Then the named cases of the issue, each by its message.
* ``fit_swivel`` / ``make_config`` options: every bad value an InvalidInputError naming the
  option and what was expected; the defaults still pass.
"""

from __future__ import annotations

import copy
import json
import math
import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import save_file

import humanlike
from humanlike.datasets import ComfortPrior, default_demonstrations
from humanlike.exceptions import InvalidInputError, ModelFileError
from humanlike.learning import SwivelModel, load_swivel
from humanlike.learning.models import MODEL_KINDS, config_class
from humanlike.learning.training import make_config, train_swivel_model

torch.set_num_threads(1)

PRIOR = ComfortPrior(
    w_wrist=0.9, w_pronation=0.4, w_torso=2.0, w_back=1.5, phi0=-0.4, psi_offset=0.3
)


@pytest.fixture(scope="module")
def small():
    return [d.select(slice(0, 200)) for d in default_demonstrations(0)]


@pytest.fixture(scope="module")
def files(small, tmp_path_factory):
    """Three valid model files and the inputs their predictions are compared on."""
    folder = tmp_path_factory.mktemp("models")
    dcnn = make_config("dcnn", base="prior", max_epochs=1, channels1=2, channels2=3)
    members = [train_swivel_model("dcnn", small, replace(dcnn, seed=s), base=PRIOR) for s in (0, 1)]
    models = {
        "dcnn": SwivelModel.from_members(members, {"a": 1.5, "b": 0.1}),
        "lstm": train_swivel_model(
            "lstm", small, make_config("lstm", base="none", max_epochs=1, hidden=4, window=3)
        ),
        "cfnn": train_swivel_model(
            "cfnn", small, make_config("cfnn", base="none", max_epochs=1, hidden=4)
        ),
    }
    X = small[1].features(True)[:12]
    out = {}
    for name, m in models.items():
        p = m.save(folder / f"{name}.safetensors")
        out[name] = (p, _predictions(load_swivel(p), X))
    return out, X


def _predictions(model: SwivelModel, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batch and single-sample psi of the rows of X (the LSTM's history reset before each)."""
    model.reset()
    batch = np.asarray(model.predict(X))
    model.reset()
    one = np.array([model.predict(x) for x in X])
    model.reset()
    return batch, one


def _read(p: Path) -> tuple[dict, dict[str, torch.Tensor]]:
    with safe_open(str(p), framework="pt") as fh:
        return json.loads(fh.metadata()["humanlike"]), {k: fh.get_tensor(k) for k in fh.keys()}


def _write(p: Path, meta_json: str, tensors: dict[str, torch.Tensor]) -> Path:
    save_file(tensors, str(p), metadata={"humanlike": meta_json})
    return p


# ---------------------------------------------------------------------- mutations
_BAD = object()  # a key deleted


def _leaves(obj, path=()):
    """Every (path, value) of a JSON tree, dicts and lists included (a path is a key tuple)."""
    yield path, obj
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, (*path, i))


def _set(obj, path, value):
    out = copy.deepcopy(obj)
    if not path:
        return value
    node = out
    for k in path[:-1]:
        node = node[k]
    if value is _BAD:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


# values that no field may hold, or that are valid only where they change no prediction
_ANY_VALUES = [None, "x", "1.0", True, False, [], {}, [1.0], math.nan, math.inf, -math.inf]
_NUMBERS = [0, -1, 2.5, 1e9, -1e9, 10**12, 2**70]


def _meta_mutations(meta: dict) -> list[tuple[str, object]]:
    """(description, mutated metadata) pairs: every leaf replaced or deleted, the whole JSON."""
    out: list[tuple[str, object]] = [
        (f"metadata {v!r}", v) for v in ([1, 2], None, 3, "x", [{"format": "humanlike.swivel"}])
    ]
    for path, _ in _leaves(meta):
        if not path:
            continue
        # the prior's weights are numbers of a valid, different model: only non-numbers there
        values = _ANY_VALUES if path[0] == "base" else _ANY_VALUES + _NUMBERS
        out += [(f"{path} = {v!r}", _set(meta, path, v)) for v in values]
        out.append((f"{path} deleted", _set(meta, path, _BAD)))
    return out


def _tensor_mutations(tensors: dict[str, torch.Tensor]) -> list[tuple[str, dict]]:
    out: list[tuple[str, dict]] = []
    for k, t in tensors.items():

        def put(v, k=k):
            return dict(tensors, **{k: v})

        if t.is_floating_point():
            for v in (math.nan, math.inf, -math.inf):
                bad = t.clone()
                bad.view(-1)[0] = v
                out.append((f"{k}[0] = {v}", put(bad)))
            other = torch.float32 if t.dtype == torch.float64 else torch.float64
            for dt in (other, torch.float16):
                out.append((f"{k} as {dt}", put(t.to(dt))))
        out.append((f"{k} as int32", put(t.to(torch.int32))))
        if t.numel() > 1:
            out.append((f"{k} one short", put(t.reshape(-1)[:-1].clone())))
        out.append((f"{k} with a leading axis", put(t.unsqueeze(0).clone())))
        out.append((f"{k} deleted", {q: v for q, v in tensors.items() if q != k}))
        if k == "x_std" or k.endswith("running_var"):
            for v in (-1.0, 0.0) if k == "x_std" else (-1.0,):
                bad = t.clone()
                bad[-1] = v
                out.append((f"{k}[-1] = {v}", put(bad)))
        if k in ("x_lo", "x_hi"):
            bad = t.clone()
            bad[0] = math.inf if k == "x_lo" else -math.inf
            out.append((f"{k}[0] = {bad[0].item()}", put(bad)))
    out.append(("an extra member", dict(tensors, **{"member7.fc.bias": torch.zeros(2)})))
    return out


def _check_mutation(path: Path, expected, X) -> str:
    try:
        model = load_swivel(path)
    except ModelFileError:
        return "refused"
    got = _predictions(model, X)
    assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1]), (
        f"loaded with other predictions: batch {got[0][:3]}, single {got[1][:3]}, expected "
        f"{expected[0][:3]}"
    )
    return "same"


def _run_mutations(files, tmp_path, kind: str, fraction: float, seed: int) -> dict[str, int]:
    (good, expected), X = files[0][kind], files[1]
    meta, tensors = _read(good)
    rng = random.Random(seed)
    cases = [(d, json.dumps(m), tensors) for d, m in _meta_mutations(meta)]
    cases += [(d, json.dumps(meta), t) for d, t in _tensor_mutations(tensors)]
    picked = [c for c in cases if rng.random() < fraction]
    counts = {"refused": 0, "same": 0}
    for i, (desc, meta_json, ts) in enumerate(picked):
        p = _write(tmp_path / f"m{i}.safetensors", meta_json, ts)
        try:
            counts[_check_mutation(p, expected, X)] += 1
        except AssertionError as exc:
            raise AssertionError(f"{kind} file, mutation {desc}: {exc}") from None
        except Exception as exc:  # anything but ModelFileError is a failure
            why = f"{type(exc).__name__}: {exc}"
            raise AssertionError(f"{kind} file, mutation {desc}: {why}") from None
    return counts


@pytest.mark.parametrize("kind", ["dcnn", "lstm", "cfnn"])
def test_every_mutation_of_a_model_file_is_refused_or_changes_no_prediction(files, tmp_path, kind):
    counts = _run_mutations(files, tmp_path, kind, fraction=0.25, seed=11)
    assert counts["refused"] > 50  # the bad values are refused, and some mutations are harmless
    assert counts["same"] > 5


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["dcnn", "lstm", "cfnn"])
def test_every_mutation_of_a_model_file_all_of_them(files, tmp_path, kind):
    counts = _run_mutations(files, tmp_path, kind, fraction=1.0, seed=0)
    assert counts["refused"] > 200


# ---------------------------------------------------------------------- the named cases
def _mutated(files, tmp_path, kind="dcnn", meta_change=None, tensor_change=None):
    good = files[0][kind][0]
    meta, tensors = _read(good)
    if meta_change:
        meta = meta_change(copy.deepcopy(meta))
    if tensor_change:
        tensors = dict(tensors)
        tensor_change(tensors)
    return _write(tmp_path / "bad.safetensors", json.dumps(meta), tensors)


def _set_first(key, value):
    def change(ts):
        t = ts[key].clone()
        t.view(-1)[0] = value
        ts[key] = t

    return change


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("x_mean", math.inf, "expected a finite x_mean, got ["),
        ("x_std", 0.0, "expected a finite x_std > 0, got [0."),
        ("x_std", -0.5, "expected a finite x_std > 0, got [-0.5"),
        ("x_std", math.nan, "expected a finite x_std > 0, got ["),
        ("x_lo", 10.0, "expected a clipping range x_lo <= x_hi (not NaN), got x_lo [10."),
        ("x_hi", math.nan, "expected a clipping range x_lo <= x_hi (not NaN)"),
        ("module.bn1.running_var", -1.0, "weight 'bn1.running_var': expected a running variance"),
        ("module.bn2.running_var", math.nan, "weight 'bn2.running_var': expected finite values"),
        ("member1.conv1.weight", math.nan, "weight 'conv1.weight' of member 1: expected finite"),
        ("module.fc.bias", math.inf, "weight 'fc.bias': expected finite values, got NaN/inf"),
    ],
)
def test_a_corrupt_tensor_is_refused_naming_it(files, tmp_path, key, value, message):
    p = _mutated(files, tmp_path, tensor_change=_set_first(key, value))
    with pytest.raises(ModelFileError) as exc:
        load_swivel(p)
    assert str(exc.value).startswith(f"{p}: ")
    assert message in str(exc.value)


@pytest.mark.parametrize(
    ("kind", "field", "value", "message"),
    [
        ("dcnn", "channels1", -1, "Expected channels1 an integer in 1..1024, got -1"),
        ("dcnn", "dropout", 7, "Expected dropout in [0, 1), got 7"),
        ("dcnn", "lr", "0.001", "Expected lr to be a finite scalar, got '0.001'"),
        ("dcnn", "head", "tanh", "Expected head in ('angle', 'sincos'), got 'tanh'"),
        ("dcnn", "base", "auto", "Expected base in ('none', 'prior'), got 'auto'"),
        ("dcnn", "clip_inputs", "false", "Expected clip_inputs True or False, got 'false'"),
        ("lstm", "window", 0, "Expected window an integer in 1..10000, got 0"),
        ("lstm", "window", 10**9, "Expected window an integer in 1..10000, got 1000000000"),
        ("lstm", "window", 1e9, "Expected window an integer in 1..10000, got 1000000000.0"),
        ("cfnn", "hidden", 2.5, "Expected hidden an integer in 1..4096, got 2.5"),
        ("cfnn", "seed", -3, "Expected seed an integer in 0..9223372036854775807, got -3"),
    ],
)
def test_a_bad_stored_config_value_is_refused_naming_the_field(
    files, tmp_path, kind, field, value, message
):
    def change(meta):
        meta["config"][field] = value
        return meta

    with pytest.raises(ModelFileError) as exc:
        load_swivel(_mutated(files, tmp_path, kind, meta_change=change))
    assert str(exc.value).endswith(f"bad config field: {message}")


def test_a_missing_prediction_field_is_refused_not_defaulted(files, tmp_path):
    def change(meta):
        del meta["config"]["window"]  # the default 10 would load with other predictions
        return meta

    p = _mutated(files, tmp_path, "lstm", meta_change=change)
    with pytest.raises(ModelFileError, match=r"config lacks \['window'\], which a lstm prediction"):
        load_swivel(p)


@pytest.mark.parametrize(("meta", "what"), [([1, 2], "list"), (None, "NoneType"), (3, "int")])
def test_metadata_that_is_not_an_object_is_refused(files, tmp_path, meta, what):
    p = _mutated(files, tmp_path, meta_change=lambda _: meta)
    with pytest.raises(ModelFileError) as exc:
        load_swivel(p)
    assert str(exc.value) == (
        f"{p}: expected the humanlike metadata to be a JSON object, got {what}"
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda m: dict(m, n_features=6.0), "expected n_features 3 or 6, got 6.0"),
        (lambda m: dict(m, psi_center="0"), "expected psi_center a number in [-pi, pi], got '0'"),
        (lambda m: dict(m, config=[1]), "expected config as a JSON object, got list"),
        (lambda m: dict(m, train_info=[1]), "expected train_info as a JSON object or absent"),
        (
            lambda m: dict(m, ensemble={"n_members": 2, "seeds": [0, 1.5]}),
            "expected ensemble seeds a list of 2 integers",
        ),
        (lambda m: dict(m, ensemble=None), "expected ensemble as a JSON object, got NoneType"),
        (
            lambda m: dict(m, uncertainty={"a": "1", "b": 0.1}),
            "expected uncertainty a and b finite numbers >= 0, got a='1'",
        ),
    ],
)
def test_bad_metadata_values_are_refused_naming_them(files, tmp_path, change, message):
    with pytest.raises(ModelFileError) as exc:
        load_swivel(_mutated(files, tmp_path, meta_change=change))
    assert message in str(exc.value)


def test_the_valid_files_load_with_their_predictions(files):
    for kind, (p, expected) in files[0].items():
        got = _predictions(load_swivel(p), files[1])
        assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1]), kind
        assert np.allclose(got[0], got[1], atol=1e-5), kind  # the two paths agree


# ---------------------------------------------------------------------- training options
_OPTIONS = [
    ("lr", math.nan, "Expected lr to be a finite scalar, got nan"),
    ("lr", -0.1, "Expected lr in (0, inf), got -0.1"),
    ("lr", 0, "Expected lr in (0, inf), got 0"),
    ("lr", True, "Expected lr to be a number, got True"),
    ("batch_size", "50", "Expected batch_size an integer >= 1, got '50'"),
    ("batch_size", 0, "Expected batch_size an integer >= 1, got 0"),
    ("lr_drop_factor", math.nan, "Expected lr_drop_factor to be a finite scalar, got nan"),
    ("lr_drop_factor", 0.0, "Expected lr_drop_factor in (0, 1], got 0.0"),
    ("lr_drop_period", 0, "Expected lr_drop_period an integer >= 1, got 0"),
    ("max_epochs", 0, "Expected max_epochs an integer >= 1, got 0"),
    ("max_epochs", 2.0, "Expected max_epochs an integer >= 1, got 2.0"),
    ("val_fraction", 1.0, "Expected val_fraction in (0, 1), got 1.0"),
    ("val_fraction", math.nan, "Expected val_fraction to be a finite scalar, got nan"),
    ("patience", 0, "Expected patience an integer >= 1, got 0"),
    ("weight_decay", -1e-4, "Expected weight_decay in [0, inf), got -0.0001"),
    ("seed", 2**70, f"Expected seed an integer in 0..{2**63 - 1}, got {2**70}"),
    ("seed", -1, f"Expected seed an integer in 0..{2**63 - 1}, got -1"),
    ("train_rate_hz", 0, "Expected train_rate_hz in (0, inf) [Hz], got 0"),
    ("train_rate_hz", -5.0, "Expected train_rate_hz in (0, inf) [Hz], got -5.0"),
    ("train_min_frames", 0, "Expected train_min_frames an integer >= 1, got 0"),
    ("early_stopping", 1, "Expected early_stopping True or False, got 1"),
    ("head", "sin", "Expected head in ('angle', 'sincos'), got 'sin'"),
    ("base", "prior2", "Expected base in ('auto', 'none', 'prior'), got 'prior2'"),
]
_ARCH = [
    ("dcnn", "channels1", 0, "Expected channels1 an integer in 1..1024, got 0"),
    ("dcnn", "channels2", -1, "Expected channels2 an integer in 1..1024, got -1"),
    ("dcnn", "dropout", 1.0, "Expected dropout in [0, 1), got 1.0"),
    ("dcnn", "dropout", -0.1, "Expected dropout in [0, 1), got -0.1"),
    ("ffnn", "hidden", 0, "Expected hidden an integer in 1..4096, got 0"),
    ("ffnn", "hidden", 2.5, "Expected hidden an integer in 1..4096, got 2.5"),
    ("cfnn", "hidden", 10**6, "Expected hidden an integer in 1..4096, got 1000000"),
    ("lstm", "window", 0, "Expected window an integer in 1..10000, got 0"),
    ("lstm", "window", 10**9, "Expected window an integer in 1..10000, got 1000000000"),
    ("lstm", "dropout", 7, "Expected dropout in [0, 1), got 7"),
]


@pytest.mark.parametrize(("field", "value", "message"), _OPTIONS)
@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_make_config_refuses_a_bad_option_naming_it(kind, field, value, message):
    with pytest.raises(InvalidInputError) as exc:
        make_config(kind, **{field: value})
    assert str(exc.value) == message


@pytest.mark.parametrize(("kind", "field", "value", "message"), _ARCH)
def test_make_config_refuses_a_bad_architecture(kind, field, value, message):
    with pytest.raises(InvalidInputError) as exc:
        make_config(kind, **{field: value})
    assert str(exc.value) == message


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"lr": math.nan}, "Expected lr to be a finite scalar, got nan"),
        ({"hidden": 0}, "Expected hidden an integer in 1..4096, got 0"),
        ({"batch_size": "50"}, "Expected batch_size an integer >= 1, got '50'"),
        ({"ensemble": 2.5}, "Expected ensemble an integer, got 2.5"),
        ({"calibrate": "yes"}, "Expected calibrate True, False or None, got 'yes'"),
    ],
)
def test_fit_swivel_refuses_bad_options_before_reading_data(options, message):
    # data that does not exist: the options are checked first, no file is read
    with pytest.raises(InvalidInputError) as exc:
        humanlike.fit_swivel("/nonexistent/recording.csv", "ffnn", **options)
    assert str(exc.value) == message


@pytest.mark.parametrize("kind", MODEL_KINDS)
def test_the_defaults_and_the_edges_of_every_range_pass(kind):
    cfg = make_config(kind)
    assert cfg == config_class(kind)()  # no default changed by the checks
    make_config(kind, lr_drop_factor=1.0, train_rate_hz=None, weight_decay=0.0, seed=2**63 - 1)


# ---------------------------------------------------------------------- nothing lost
def test_save_is_atomic_an_interrupted_save_leaves_the_old_file(files, tmp_path, monkeypatch):
    import safetensors.torch

    good, expected = files[0]["cfnn"]
    model = load_swivel(good)
    p = model.save(tmp_path / "model.safetensors")
    before = p.read_bytes()

    def torn(tensors, filename, metadata=None):
        Path(filename).write_bytes(b"half a file")
        raise KeyboardInterrupt  # an interruption in the middle of the write

    monkeypatch.setattr(safetensors.torch, "save_file", torn)
    with pytest.raises(KeyboardInterrupt):
        model.save(p)
    assert p.read_bytes() == before  # the old file, whole
    assert sorted(f.name for f in tmp_path.iterdir()) == ["model.safetensors"]  # no temp left
    got = _predictions(load_swivel(p), files[1])
    assert np.array_equal(got[0], expected[0])


def test_save_refuses_a_missing_folder_before_writing(files, tmp_path):
    model = load_swivel(files[0]["cfnn"][0])
    with pytest.raises(InvalidInputError, match="Expected the parent folder of path"):
        model.save(tmp_path / "missing" / "m.safetensors")
    with pytest.raises(InvalidInputError, match="Expected path to be a file name, got"):
        model.save(tmp_path)


# ---------------------------------------------------------------------- garbage files
def _garbage(kind: str, p: Path) -> Path:
    import pickle

    if kind == "pickle":
        p.write_bytes(pickle.dumps({"model": "dcnn"}))
    elif kind == "torch.save":
        torch.save({"w": torch.zeros(2)}, str(p))
    elif kind == "npz":
        with open(p, "wb") as fh:
            np.savez(fh, w=np.array([{"a": 1}], dtype=object))
    elif kind == "empty":
        p.write_bytes(b"")
    else:
        p.write_bytes(b"\x00garbage" * 10)
    return p


@pytest.mark.parametrize("kind", ["pickle", "torch.save", "npz", "empty", "bytes"])
def test_garbage_model_files_do_not_suggest_unsafe_loading(tmp_path, kind):
    # issue 11, section 6: numpy/torch text suggested allow_pickle or weights_only=False
    p = _garbage(kind, tmp_path / "m.safetensors")
    with pytest.raises(ModelFileError) as exc:
        load_swivel(p)
    text = str(exc.value)
    assert text.startswith(f"{p}: cannot read the model file: it is truncated or corrupt, or not")
    for word in ("allow_pickle", "weights_only", "pickle"):
        assert word not in text, text
