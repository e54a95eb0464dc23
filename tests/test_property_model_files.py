"""Property tests of the swivel model files (issue 11): a mutated file is refused or predicts
as the file says.

Small valid files (a residual DCNN on a comfort prior, an LSTM, a CFNN, saved as safetensors
with their JSON metadata) are mutated by hypothesis (bounded, derandomised, no example
database): any JSON value put at any place of the metadata or a place deleted, a tensor entry
set to any float, a tensor cast, cut or deleted, a byte of the file changed, the file cut.
Each mutated file is either refused with :class:`~humanlike.exceptions.ModelFileError` or
loaded, and then

* where the mutation changed nothing a prediction reads (a type changed, NaN/inf, a place
  deleted, a tensor cast or cut), its batch and single-sample predictions are *identical* to
  the original's;
* where it made another valid model (a number replaced by another finite number, a byte
  of a weight changed), its batch and single-sample predictions are finite and agree (the
  issue's corrupt files gave NaN on one path and a finite constant on the other).

Any other exception fails the test.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from safetensors import safe_open
from safetensors.torch import save_file

from humanlike.datasets import TASKS, ComfortPrior, generate_demonstration
from humanlike.exceptions import ModelFileError
from humanlike.learning import SwivelModel, load_swivel
from humanlike.learning.training import make_config, train_swivel_model

torch.set_num_threads(1)

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
KINDS = ("dcnn", "lstm", "cfnn")
PRIOR = ComfortPrior(
    w_wrist=0.9, w_pronation=0.4, w_torso=2.0, w_back=1.5, phi0=-0.4, psi_offset=0.3
)


def _predictions(model: SwivelModel, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batch and single-sample psi of the rows of X (the LSTM's history reset before each)."""
    model.reset()
    batch = np.asarray(model.predict(X))
    model.reset()
    one = np.array([model.predict(x) for x in X])
    model.reset()
    return batch, one


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    """kind -> (file bytes, metadata, tensors, predictions); and the inputs X."""
    small = [generate_demonstration(task, i, n_samples=150) for i, task in enumerate(TASKS[:3])]
    dcnn = make_config("dcnn", base="prior", max_epochs=1, channels1=2, channels2=3)
    models = {
        "dcnn": SwivelModel.from_members(
            [train_swivel_model("dcnn", small, replace(dcnn, seed=0), base=PRIOR)],
            {"a": 1.5, "b": 0.1},
        ),
        "lstm": train_swivel_model(
            "lstm", small, make_config("lstm", base="none", max_epochs=1, hidden=4, window=3)
        ),
        "cfnn": train_swivel_model(
            "cfnn", small, make_config("cfnn", base="none", max_epochs=1, hidden=4)
        ),
    }
    X = small[1].features(True)[:8]
    folder = tmp_path_factory.mktemp("models")
    out = {}
    for kind, m in models.items():
        p = m.save(folder / f"{kind}.safetensors")
        with safe_open(str(p), framework="pt") as fh:
            meta = json.loads(fh.metadata()["humanlike"])
            tensors = {k: fh.get_tensor(k) for k in fh.keys()}
        out[kind] = (p.read_bytes(), meta, tensors, _predictions(load_swivel(p), X))
    return out, X


def _places(obj, path=()):
    """Every place of a JSON tree (a key path), the root's children down."""
    if isinstance(obj, dict):
        items = list(obj.items())
    elif isinstance(obj, list):
        items = list(enumerate(obj))
    else:
        return
    for k, v in items:
        yield (*path, k)
        yield from _places(v, (*path, k))


def _get(obj, path):
    for k in path:
        obj = obj[k]
    return obj


JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=5,
)
_DELETE = object()


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check(path: Path, content: bytes, original, X, same: bool) -> None:
    """Refused, or loaded with the original's predictions (``same``) or agreeing finite ones."""
    path.write_bytes(content)
    try:
        model = load_swivel(path)
    except ModelFileError:
        event("refused")
        return
    batch, one = _predictions(model, X)
    if same:
        event("loaded, same predictions")
        assert np.array_equal(batch, original[0]) and np.array_equal(one, original[1]), (
            batch[:3],
            original[0][:3],
        )
    else:
        event("loaded, another valid model")
        assert np.all(np.isfinite(batch)) and np.all(np.isfinite(one)), (batch, one)
        assert np.allclose(batch, one, atol=1e-5), (batch[:3], one[:3])


def _file(meta: object, tensors: dict[str, torch.Tensor], tmp: Path) -> bytes:
    save_file(tensors, str(tmp), metadata={"humanlike": json.dumps(meta)})
    return tmp.read_bytes()


@SETTINGS
@given(kind=st.sampled_from(KINDS), data=st.data())
def test_any_json_value_anywhere_in_the_metadata(originals, tmp_path, kind, data):
    (_, meta, tensors, expected), X = originals[0][kind], originals[1]
    places = sorted(_places(meta), key=repr)
    where = data.draw(st.sampled_from(places), label="where")
    value = data.draw(st.just(_DELETE) | JSON_VALUES, label="value")
    mutated = copy.deepcopy(meta)
    parent = _get(mutated, where[:-1])
    old = parent[where[-1]]
    if value is _DELETE:
        del parent[where[-1]]
    else:
        parent[where[-1]] = value
    # a number for a number may be another valid model (a prior weight, psi_center)
    same = not (_is_number(old) and _is_number(value) and value != old)
    _check(tmp_path / "m.safetensors", _file(mutated, tensors, tmp_path / "w"), expected, X, same)


@pytest.mark.filterwarnings("ignore:overflow encountered in exp:RuntimeWarning")  # 3e38 weights
@SETTINGS
@given(
    kind=st.sampled_from(KINDS),
    data=st.data(),
    how=st.sampled_from(["value", "cast", "cut", "axis", "delete", "extra"]),
)
def test_any_tensor_changed(originals, tmp_path, kind, data, how):
    (_, meta, tensors, expected), X = originals[0][kind], originals[1]
    key = data.draw(st.sampled_from(sorted(tensors)), label="key")
    t = tensors[key]
    ts = dict(tensors)
    same = True
    if how == "value":
        value = data.draw(st.floats(allow_nan=True, allow_infinity=True, width=32), label="v")
        j = data.draw(st.integers(0, t.numel() - 1), label="j")
        bad = t.clone()
        if bad.is_floating_point():
            bad.view(-1)[j] = value
        same = not math.isfinite(value) or float(t.view(-1)[j]) == value
        ts[key] = bad
    elif how == "cast":
        ts[key] = t.to(data.draw(st.sampled_from([torch.float16, torch.float64, torch.int32])))
        same = ts[key].dtype == t.dtype
    elif how == "cut":
        ts[key] = t.reshape(-1)[: data.draw(st.integers(0, max(t.numel() - 1, 0)))].clone()
    elif how == "axis":
        ts[key] = t.unsqueeze(data.draw(st.integers(0, t.dim()))).clone()
    elif how == "delete":
        del ts[key]
    else:
        ts[f"{key}.extra"] = torch.zeros(2)
    _check(tmp_path / "m.safetensors", _file(meta, ts, tmp_path / "w"), expected, X, same)


@SETTINGS
@given(kind=st.sampled_from(KINDS), data=st.data(), cut=st.booleans())
def test_any_byte_changed_or_the_file_cut(originals, tmp_path, kind, data, cut):
    (content, _, _, expected), X = originals[0][kind], originals[1]
    header = 8 + int.from_bytes(content[:8], "little")
    b = bytearray(content)
    if cut:
        b = b[: data.draw(st.integers(0, len(b) - 1), label="at")]
        same = True
    else:
        # in the header (the JSON) or in the weights, as often
        lo, hi = data.draw(st.sampled_from([(0, header), (header, len(b))]), label="part")
        i = data.draw(st.integers(lo, hi - 1), label="i")
        b[i] = data.draw(st.integers(0, 255).filter(lambda v: v != content[i]), label="byte")
        # a digit of the JSON or a weight's byte may make another valid model
        same = False
    _check(tmp_path / "m.safetensors", bytes(b), expected, X, same)
