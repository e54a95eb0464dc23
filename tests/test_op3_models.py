import json

import pytest
import torch
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.exceptions import InvalidInputError
from humanlike.op3.exceptions import CheckpointError, ImageShapeError
from humanlike.op3.models import (
    build_model,
    load_model,
    model_config,
    save_model,
    summarize,
)
from humanlike.op3.paper import PAPER_PARAMS, PAPER_TABLES

# SPEC.md section 2: feature map after pool 2, then flatten width or (steps, features).
SPEC = {
    1: ([48, 4, 8], "flatten", [1536]),
    2: ([48, 5, 9], "flatten", [2160]),
    3: ([48, 4, 9], "flatten", [1728]),
    4: ([48, 4, 8], "time_distributed_flatten", [4, 384]),
    5: ([48, 5, 9], "time_distributed_flatten", [5, 432]),
    6: ([48, 4, 9], "time_distributed_flatten", [4, 432]),
}


@pytest.fixture(scope="module")
def summaries():
    torch.manual_seed(0)
    return {m: summarize(build_model(m)) for m in range(1, 7)}


@pytest.mark.parametrize("m", range(1, 7))
def test_paper_parameter_counts(summaries, m):
    assert summaries[m]["n_params"] == PAPER_PARAMS[m]
    assert sum(r["params"] for r in summaries[m]["layers"]) == PAPER_PARAMS[m]


@pytest.mark.parametrize("joint", ["roll", "pitch"])
def test_paper_tables_print_the_same_parameter_counts(joint):
    assert {m: row[2] for m, row in PAPER_TABLES[joint].items()} == PAPER_PARAMS


@pytest.mark.parametrize("m", range(1, 7))
def test_intermediate_shapes(summaries, m):
    layers = {r["name"]: r["output"] for r in summaries[m]["layers"]}
    pool2, flat_name, flat = SPEC[m]
    assert layers["pool2"] == pool2
    assert layers["dropout"] == pool2
    assert layers[flat_name] == flat
    assert [layers[f"dense{i}"] for i in range(1, 5)] == [[100], [50], [30], [1]]
    if m >= 4:
        assert layers["lstm"] == [36]


def test_model1_table1_shapes(summaries):
    layers = {r["name"]: r["output"] for r in summaries[1]["layers"]}
    assert layers["conv1"] == [12, 178, 318]
    assert layers["conv2"] == [24, 87, 157]
    assert layers["pool1"] == [24, 43, 78]
    assert layers["conv3"] == [36, 20, 37]
    assert layers["conv4"] == [48, 8, 17]


@pytest.mark.parametrize("m", [1, 5])
def test_forward_at_small_input(m):
    net = build_model(m, (3, 160, 288))
    y = net(torch.rand(2, 3, 160, 288))
    assert y.shape == (2,)


def test_wrong_image_size_fails_clearly():
    net = build_model(4, (3, 160, 288))
    with pytest.raises(ImageShapeError, match=r"expected image batch of shape \(N, 3, 160, 288\)"):
        net(torch.rand(1, 3, 360, 640))
    with pytest.raises(ImageShapeError):
        net(torch.rand(3, 160, 288))


def test_bad_configs():
    with pytest.raises(InvalidInputError, match="model number in 1..6"):
        model_config(7)
    with pytest.raises(InvalidInputError, match="too small"):
        model_config(1, (3, 100, 100))
    with pytest.raises(InvalidInputError, match=r"\(3, height, width\)"):
        model_config(1, (1, 360, 640))


def test_save_load_round_trip(tmp_path):
    torch.manual_seed(1)
    net = build_model(6, (3, 160, 288)).eval()
    p = save_model(net, tmp_path / "m.safetensors", {"joint": "roll"})
    net2, meta = load_model(p)
    x = torch.rand(2, 3, 160, 288)
    assert torch.equal(net(x), net2(x))
    assert meta == {"joint": "roll"}
    assert net2.cfg == net.cfg


def test_corrupt_model_file(tmp_path):
    p = tmp_path / "bad.safetensors"
    p.write_bytes(b"not a model at all")
    with pytest.raises(CheckpointError, match="cannot read OP3 model file"):
        load_model(p)
    with pytest.raises(CheckpointError, match="not found"):
        load_model(tmp_path / "missing.safetensors")


def test_summary_cli_json():
    res = CliRunner().invoke(main, ["op3", "summary", "--json"])
    assert res.exit_code == 0, res.output
    infos = json.loads(res.output)
    assert [i["n_params"] for i in infos] == [PAPER_PARAMS[m] for m in range(1, 7)]


def test_summary_cli_text_and_bad_size():
    res = CliRunner().invoke(main, ["op3", "summary", "--models", "2"])
    assert res.exit_code == 0 and "231,579" in res.output and "pool2" in res.output
    res = CliRunner().invoke(main, ["op3", "summary", "--height", "90"])
    assert res.exit_code != 0 and "too small" in res.output
