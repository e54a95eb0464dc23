"""SMIL, SMIL-LSTM and the per-task baseline: shapes, the summed second layers, ResNet-18."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from humanlike.exceptions import InvalidInputError
from humanlike.nav.imitation.encoders import ResNet18Encoder, SmallCNNEncoder, build_encoder
from humanlike.nav.imitation.exceptions import UnknownTaskError
from humanlike.nav.imitation.learner import Learner, TrainConfig
from humanlike.nav.imitation.policies import (
    MODELS,
    PerTaskNet,
    SMILNet,
    build_policy_net,
    model_config,
)

torch.set_num_threads(1)


def _n_params(m: torch.nn.Module) -> int:
    return sum(p.numel() for p in m.parameters())


def test_resnet18_has_the_published_layer_sizes():
    # torchvision's resnet18 has 11,689,512 parameters: minus the 1000-way classifier
    # (512 * 1000 + 1000) and minus two of the three input channels of the 7x7 stem (2 * 64 * 49)
    assert _n_params(ResNet18Encoder(in_channels=1)) == 11_689_512 - 513_000 - 2 * 64 * 49
    assert _n_params(ResNet18Encoder(in_channels=3)) == 11_689_512 - 513_000


@pytest.mark.parametrize("enc", [ResNet18Encoder, SmallCNNEncoder])
def test_encoders_share_one_interface(enc):
    e = enc(1).eval()
    assert e(torch.rand(3, 1, 60, 80)).shape == (3, e.out_features) == (3, 512)


def test_unknown_encoder_is_refused():
    with pytest.raises(
        InvalidInputError, match=r"expected an encoder in \['resnet18', 'small'\], got 'vgg'"
    ):
        build_encoder("vgg")


@pytest.mark.parametrize("model", MODELS)
def test_every_model_maps_sequences_to_two_outputs(model):
    net = build_policy_net(model_config(model)).eval()
    out, state = net(torch.rand(3, 5, 1, 48, 64), torch.tensor([0, 3, 1]))
    assert out.shape == (3, 5, 2)
    assert (state is not None) == model.endswith("lstm")
    if state is not None:
        assert state[0].shape == (1, 3, 512)


def test_lstm_memory_carries_over_between_calls():
    net = build_policy_net(model_config("smil-lstm")).eval()
    x, task = torch.rand(2, 6, 1, 48, 64), torch.tensor([1, 2])
    whole, _ = net(x, task)
    first, s = net(x[:, :4], task)
    rest, _ = net(x[:, 4:], task, s)
    torch.testing.assert_close(torch.cat([first, rest], 1), whole, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("model", ["smil-lstm", "pertask-lstm"])
def test_single_steps_at_run_time_equal_the_sequence_forward(model):
    net = build_policy_net(model_config(model)).eval()
    x, task = torch.rand(2, 4, 1, 48, 64), torch.tensor([1, 3])
    whole, _ = net(x, task)
    state, steps = None, []
    with torch.no_grad():
        for k in range(4):
            out, state = net(x[:, k : k + 1], task, state)
            steps.append(out)
    torch.testing.assert_close(torch.cat(steps, 1), whole.detach(), rtol=1e-4, atol=1e-5)


def _head_by_hand(net: SMILNet, z: torch.Tensor, n: int) -> torch.Tensor:
    h = net.head
    s = sum(h.l2[k](torch.relu(h.l1[k](z))) for k in range(len(h.l1)))
    return h.l3[n](torch.relu(s)) * net.scale


def test_second_layer_outputs_are_summed_over_every_sub_policy_before_l3():
    net = build_policy_net(model_config("smil")).eval()
    x = torch.rand(4, 1, 1, 48, 64)
    task = torch.tensor([0, 1, 2, 3])
    out, _ = net(x, task)
    z = net.encoder(x[:, 0])
    for i, n in enumerate(task.tolist()):
        torch.testing.assert_close(out[i, 0], _head_by_hand(net, z[i : i + 1], n)[0])


def test_a_task_gradient_reaches_every_l1_l2_but_only_its_own_l3():
    net = build_policy_net(model_config("smil", dropout=0.0))
    out, _ = net(torch.rand(2, 1, 1, 48, 64), torch.tensor([2, 2]))
    out.square().sum().backward()
    h = net.head
    for k in range(4):
        assert h.l1[k].weight.grad is not None and h.l1[k].weight.grad.abs().sum() > 0
        assert h.l2[k].weight.grad is not None and h.l2[k].weight.grad.abs().sum() > 0
        own = h.l3[k].weight.grad
        if k == 2:
            assert own is not None and own.abs().sum() > 0
        else:
            assert own is None or own.abs().sum() == 0


def test_sharing_versus_per_task_networks():
    """Changing sub-policy 3's second layer moves task 0's action in SMIL, not in the baseline."""
    x, t0 = torch.rand(1, 1, 1, 48, 64), torch.tensor([0])
    smil = build_policy_net(model_config("smil")).eval()
    before, _ = smil(x, t0)
    with torch.no_grad():
        smil.head.l2[3].bias += 1.0
    after, _ = smil(x, t0)
    assert not torch.allclose(before, after)

    base = build_policy_net(model_config("pertask")).eval()
    assert isinstance(base, PerTaskNet)
    before, _ = base(x, t0)
    with torch.no_grad():
        for p in base.nets[3].parameters():
            p += 1.0
    after, _ = base(x, t0)
    torch.testing.assert_close(before, after)


def test_unknown_task_index_is_refused_by_net_and_learner():
    net = build_policy_net(model_config("smil"))
    with pytest.raises(UnknownTaskError, match=r"expected task indices in 0..3, got 4"):
        net(torch.rand(1, 1, 1, 48, 64), torch.tensor([4]))
    learner = Learner(model_config("smil", n_tasks=2))
    with pytest.raises(UnknownTaskError, match=r"expected a task index in 0..1, got 2"):
        learner.act(np.zeros((1, 48, 64), np.float32), 2)


def test_wrong_image_shape_is_refused():
    learner = Learner(model_config("smil"))
    with pytest.raises(
        InvalidInputError, match=r"expected an observation of shape \(1, H, W\), got \(48, 64\)"
    ):
        learner.act(np.zeros((48, 64), np.float32), 0)


def test_unknown_model_name():
    with pytest.raises(
        InvalidInputError,
        match=r"expected a model in \['smil', 'smil-lstm', 'pertask', 'pertask-lstm'\], got 'gru'",
    ):
        model_config("gru")


def test_save_load_round_trip_and_corrupt_file(tmp_path):
    from humanlike.nav.imitation.exceptions import CollectionStateError

    learner = Learner(model_config("smil-lstm", n_tasks=2), TrainConfig(epochs=1))
    obs = np.random.default_rng(0).random((1, 48, 64)).astype(np.float32)
    a = learner.act(obs, 1)
    path = learner.save(tmp_path / "p.safetensors")
    other = Learner.load(path)
    np.testing.assert_allclose(other.act(obs, 1), a, rtol=1e-6)
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(
        CollectionStateError, match="expected a policy file written by Learner.save"
    ):
        Learner.load(path)


@pytest.mark.parametrize("model", ["smil", "smil-lstm", "pertask"])
def test_doubt_is_the_dropout_spread_and_leaves_the_memory_alone(model):
    obs = np.random.default_rng(1).random((1, 48, 64)).astype(np.float32)
    learner = Learner(model_config(model))
    d = learner.doubt(obs, 2, k=8)
    assert d > 0.0
    a = learner.act(obs, 2)
    learner.reset()
    learner.doubt(obs, 2)
    np.testing.assert_allclose(learner.act(obs, 2), a, rtol=1e-6)  # doubt did not step the LSTM
    assert Learner(model_config(model, dropout=0.0)).doubt(obs, 2) == 0.0
