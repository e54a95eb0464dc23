import numpy as np
import pytest

from humanlike.exceptions import DataFormatError, InvalidInputError
from humanlike.op3.dataset import (
    FORMAT,
    generate_dataset,
    load_dataset,
    save_dataset,
)
from humanlike.op3.exceptions import DatasetFileError, ImageShapeError


@pytest.fixture(scope="module")
def ds():
    return generate_dataset(30, 36, 64, objects=("ball", "box"), seed=5)


def test_generated_shapes(ds):
    assert len(ds) == 30 and ds.resolution == (36, 64)
    assert ds.images.dtype == np.uint8 and ds.q.shape == (30, 8)
    assert ds.labels("roll").shape == (30,)
    assert np.all(ds.step[ds.episode == 0] == np.arange((ds.episode == 0).sum()))


def test_deterministic_generation(ds):
    again = generate_dataset(30, 36, 64, objects=("ball", "box"), seed=5)
    assert np.array_equal(ds.images, again.images) and np.array_equal(ds.q, again.q)


def test_round_trip(ds, tmp_path):
    p = save_dataset(ds, tmp_path / "d.npz")
    back = load_dataset(p, expect_resolution=(36, 64))
    for name in ("images", "q", "episode", "step", "phase", "key", "object", "object_center"):
        assert np.array_equal(getattr(ds, name), getattr(back, name)), name
    assert back.joint_names == ds.joint_names and back.object_names == ds.object_names
    assert back.meta == ds.meta


def test_corrupt_and_truncated_files(ds, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"\x00garbage" * 10)
    with pytest.raises(DatasetFileError, match="cannot read OP3 demonstration file"):
        load_dataset(bad)
    good = save_dataset(ds, tmp_path / "good.npz")
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(DataFormatError):
        load_dataset(cut)
    with pytest.raises(DatasetFileError, match="not found"):
        load_dataset(tmp_path / "nope.npz")


def test_other_npz_and_wrong_format(tmp_path):
    p = tmp_path / "other.npz"
    np.savez(p, x=np.zeros(3))
    with pytest.raises(DatasetFileError, match="missing"):
        load_dataset(p)


def test_wrong_resolution_and_bad_arrays(ds, tmp_path):
    p = save_dataset(ds, tmp_path / "d.npz")
    with pytest.raises(ImageShapeError, match="expected images of 360 x 640 px, got 36 x 64"):
        load_dataset(p, expect_resolution=(360, 640))
    broken = ds.subset(np.arange(5))
    broken.q = broken.q[:, :3]
    with pytest.raises(DatasetFileError, match=r"expected q of shape \(5, 8\)"):
        save_dataset(broken, tmp_path / "x.npz")


def test_bad_arguments(ds):
    with pytest.raises(InvalidInputError):
        generate_dataset(0, 10, 10)
    with pytest.raises(InvalidInputError, match="unknown object"):
        generate_dataset(3, 10, 10, objects=("teapot",))
    with pytest.raises(InvalidInputError, match="'roll' or 'pitch'"):
        ds.labels("yaw")


def test_format_string():
    assert FORMAT == "humanlike.op3.demos/1"


def test_lookahead_labels_stay_in_their_episode(ds):
    y0 = ds.labels("pitch")
    y3 = ds.labels("pitch", lookahead=3)
    for e in np.unique(ds.episode):
        idx = np.nonzero(ds.episode == e)[0]
        k = min(3, len(idx) - 1)
        np.testing.assert_array_equal(y3[idx[: len(idx) - k]], y0[idx[k:]])
        assert y3[idx[-1]] == y0[idx[-1]]
    with pytest.raises(InvalidInputError, match="lookahead"):
        ds.labels("roll", lookahead=-1)
