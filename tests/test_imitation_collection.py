"""The collection algorithms' labelling rules on the toy corridor, resume, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from humanlike.nav.imitation.collection import ALGORITHMS, Budget, RuleOptions, collect
from humanlike.nav.imitation.dataset import EXPERT, POLICY, Demonstrations, load_dataset
from humanlike.nav.imitation.exceptions import (
    CollectionStateError,
    ExpertError,
    PolicyOutputError,
    UnknownTaskError,
)
from humanlike.nav.imitation.learner import Learner, TrainConfig
from humanlike.nav.imitation.policies import model_config
from humanlike.nav.imitation.toy import ToyCorridor, toy_expert

torch.set_num_threads(1)


class FixedPolicy:
    """Always the same action; training only counts the calls (rules are tested, not learning)."""

    def __init__(self, action=(0.0, 1.2)):
        self.action = np.asarray(action, dtype=float)
        self.fits = 0

    def reset(self):
        pass

    def act(self, obs, task):
        return self.action

    def fit(self, data, epochs=None):
        self.fits += 1
        return []

    def save(self, path):
        path.write_text(json.dumps({"fits": self.fits}))
        return path

    def restore(self, path):
        self.fits = json.loads(path.read_text())["fits"]


class RecordingExpert:
    def __init__(self):
        self.actions = []

    def __call__(self, env):
        a = toy_expert(env)
        self.actions.append(a)
        return a


class WallSeeking(FixedPolicy):
    """The expert's action, except left of the centre line, where it steers into the left wall."""

    def __init__(self, env):
        super().__init__()
        self.env = env

    def act(self, obs, task):
        e = self.env
        if e.state[1] - e.centres[e.task] > -0.1:
            return np.array([0.0, 1.2])
        return toy_expert(e)


BUDGET = Budget(iterations=2, steps_per_task=60)


def _it(data: Demonstrations, i: int) -> np.ndarray:
    return data.iteration == i


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_iteration_zero_is_the_experts_in_every_algorithm(algo):
    r = collect(FixedPolicy(), toy_expert, ToyCorridor(), BUDGET, algo=algo)
    d, first = r.data, _it(r.data, 0)
    assert first.sum() == 2 * 60
    assert (
        np.all(d.driver[first] == EXPERT)
        and np.all(d.labelled[first])
        and np.all(d.expert_label[first])
    )


def test_behaviour_cloning_labels_every_step_with_the_expert_driving():
    r = collect(FixedPolicy(), toy_expert, ToyCorridor(), BUDGET, algo="bc")
    assert np.all(r.data.driver == EXPERT) and np.all(r.data.labelled)
    np.testing.assert_array_equal(r.data.label, r.data.action)
    assert r.expert_labels == len(r.data) == 240 and r.takeovers == 0


def test_dagger_paper_schedule_policy_drives_and_expert_labels_every_step():
    expert = RecordingExpert()
    policy = FixedPolicy(action=(0.0, 0.3))
    r = collect(policy, expert, ToyCorridor(), BUDGET, algo="dagger")
    d, second = r.data, _it(r.data, 1)
    assert np.all(d.driver[second] == POLICY)
    np.testing.assert_allclose(d.action[second], np.tile([0.0, 0.3], (second.sum(), 1)))
    # the label of every visited step is what the expert said there
    np.testing.assert_allclose(d.label, np.array(expert.actions), rtol=1e-6)
    assert np.all(d.expert_label) and r.expert_labels == len(d)
    assert policy.fits == 2


def test_dagger_beta_schedule_mixes_drivers_by_beta_i():
    b = Budget(iterations=3, steps_per_task=400)
    r = collect(
        FixedPolicy(action=(0.0, 0.0)),
        toy_expert,
        ToyCorridor(),
        b,
        algo="dagger",
        opts=RuleOptions(beta=0.5),
    )
    frac = [np.mean(r.data.driver[_it(r.data, i)] == EXPERT) for i in range(3)]
    assert frac[0] == 1.0
    assert 0.4 < frac[1] < 0.6 and 0.17 < frac[2] < 0.33  # beta_i = 0.5 ** i, 800 draws each


def test_safe_imitation_labels_the_policys_own_actions_and_the_expert_only_near_a_collision():
    env = ToyCorridor()
    r = collect(
        WallSeeking(env), toy_expert, env, BUDGET, algo="safe", opts=RuleOptions(safe_horizon=1.2)
    )
    d, second = r.data, _it(r.data, 1)
    own = second & (d.driver == POLICY)
    took = second & (d.driver == EXPERT)
    assert own.any() and took.any()
    # the flaw: the policy's own (here: wall-seeking) action is the label
    np.testing.assert_array_equal(d.label[own], d.action[own])
    assert not d.expert_label[own].any() and d.labelled[second].all()
    assert d.expert_label[took].all()
    assert r.stats[1]["takeovers"] > 0 and r.stats[1]["collisions"] == 0
    assert r.stats[1]["expert_labels"] == took.sum() < second.sum()


def test_hg_dagger_labels_only_the_experts_takeovers():
    env = ToyCorridor()
    r = collect(WallSeeking(env), toy_expert, env, BUDGET, algo="hg-dagger")
    d, second = r.data, _it(r.data, 1)
    own = second & (d.driver == POLICY)
    took = second & (d.driver == EXPERT)
    assert own.any() and took.any()
    assert not d.labelled[own].any()
    assert d.labelled[took].all() and d.expert_label[took].all()
    np.testing.assert_array_equal(d.label[took], d.action[took])
    assert r.stats[1]["takeovers"] > 0 and r.stats[1]["collisions"] == 0
    assert r.stats[1]["labels"] == took.sum()


def test_hg_dagger_leaves_a_policy_that_agrees_with_the_expert_alone():
    env = ToyCorridor()

    class ExpertAsPolicy(FixedPolicy):
        def act(self, obs, task):
            return toy_expert(env)

    r = collect(ExpertAsPolicy(), toy_expert, env, BUDGET, algo="hg-dagger")
    assert r.stats[1]["takeovers"] == 0 and r.stats[1]["labels"] == 0


def test_doubt_gated_asks_the_expert_when_the_doubt_is_high():
    class Doubtful(FixedPolicy):
        def doubt(self, obs, task):
            return 1.0 if task == 1 else 0.0

    r = collect(
        Doubtful(action=(0.0, 0.0)),
        toy_expert,
        ToyCorridor(),
        BUDGET,
        algo="doubt",
        opts=RuleOptions(hg_horizon=0.2),
    )
    d, second = r.data, _it(r.data, 1)
    assert np.all(d.driver[second & (d.task == 1)] == EXPERT)
    assert d.labelled[second & (d.task == 1)].all()


def test_expert_returning_nan_is_refused():
    with pytest.raises(
        ExpertError, match=r"expected the expert to return 2 finite numbers .*got \[nan, 0.0\]"
    ):
        collect(
            FixedPolicy(), lambda env: np.array([np.nan, 0.0]), ToyCorridor(), BUDGET, algo="bc"
        )


def test_policy_output_of_the_wrong_size_is_refused():
    with pytest.raises(
        PolicyOutputError,
        match=r"expected the policy to return 2 numbers .*got an output of shape \(3,\)",
    ):
        collect(
            FixedPolicy(action=(0.0, 0.1, 0.2)), toy_expert, ToyCorridor(), BUDGET, algo="dagger"
        )


def test_unknown_task_is_refused_by_the_world():
    with pytest.raises(
        UnknownTaskError, match=r"expected a task index in 0..1 or one of \['toy0', 'toy1'\], got 5"
    ):
        ToyCorridor().reset(5, seed=0)


def _learner():
    return Learner(
        model_config("smil-lstm", n_tasks=2, lstm_hidden=32),
        TrainConfig(epochs=1, batch=16, seq_len=8),
        seed=3,
    )


def test_an_interrupted_collection_resumes_from_its_last_iteration(tmp_path):
    b = Budget(iterations=3, steps_per_task=24)
    env = ToyCorridor()
    whole = collect(_learner(), toy_expert, env, b, algo="hg-dagger", state_dir=tmp_path / "a")

    def stop_at_two(it, policy):
        if it == 2:
            raise KeyboardInterrupt
        return {"it": it}

    with pytest.raises(KeyboardInterrupt):
        collect(
            _learner(),
            toy_expert,
            env,
            b,
            algo="hg-dagger",
            state_dir=tmp_path / "b",
            on_iteration=stop_at_two,
        )
    assert json.loads((tmp_path / "b" / "progress.json").read_text())["iterations_done"] == 2
    resumed_policy = _learner()
    resumed = collect(
        resumed_policy,
        toy_expert,
        env,
        b,
        algo="hg-dagger",
        state_dir=tmp_path / "b",
    )
    assert resumed.resumed_from == 2 and len(resumed.stats) == 3
    np.testing.assert_array_equal(resumed.data.label, whole.data.label)
    np.testing.assert_array_equal(resumed.data.obs, whole.data.obs)
    assert [s["labels"] for s in resumed.stats] == [s["labels"] for s in whole.stats]
    obs = np.asarray(whole.data.obs[5] / 255.0, dtype=np.float32)
    ref = Learner.load(tmp_path / "a" / "policy.safetensors")
    np.testing.assert_allclose(resumed_policy.act(obs, 1), ref.act(obs, 1), rtol=1e-5, atol=1e-6)


def test_resume_refuses_another_configuration_and_a_corrupt_data_set(tmp_path):
    env = ToyCorridor()
    b = Budget(iterations=1, steps_per_task=20)
    collect(FixedPolicy(), toy_expert, env, b, algo="bc", state_dir=tmp_path)
    with pytest.raises(CollectionStateError, match=r"of another \(differs in \['algo'\]\)"):
        collect(FixedPolicy(), toy_expert, env, b, algo="dagger", state_dir=tmp_path)
    assert len(load_dataset(tmp_path / "data.npz")) == 40
    (tmp_path / "data.npz").write_bytes(b"not an archive")
    b2 = Budget(iterations=2, steps_per_task=20)
    prog = json.loads((tmp_path / "progress.json").read_text())
    prog["config"]["budget"]["iterations"] = 2
    (tmp_path / "progress.json").write_text(json.dumps(prog))
    with pytest.raises(
        CollectionStateError, match="expected an npz data set written by save_dataset"
    ):
        collect(FixedPolicy(), toy_expert, env, b2, algo="bc", state_dir=tmp_path)


class TwoVoiceExpert:
    """Drives with the toy expert's action, labels with it plus a marker on the steering."""

    def __call__(self, env):
        return toy_expert(env)

    def label(self, env):
        return toy_expert(env) + np.array([0.0, 0.01])


def test_dagger_labels_policy_steps_with_the_experts_label_and_drives_with_its_call():
    b = Budget(iterations=2, steps_per_task=200)
    r = collect(
        FixedPolicy(action=(0.0, 0.0)),
        TwoVoiceExpert(),
        ToyCorridor(),
        b,
        algo="dagger",
        opts=RuleOptions(beta=0.5),
    )
    d = r.data
    drove = d.driver == EXPERT
    np.testing.assert_array_equal(d.label[drove], d.action[drove])  # its call drove and labelled
    pol = d.driver == POLICY
    assert pol.any()
    # the 0.01 rad/s marker: every policy step's label is the expert's label(), not the action
    assert not np.any(np.all(d.label[pol] == d.action[pol], axis=1))


def test_hg_dagger_judges_with_the_label_and_drives_with_the_call():
    env = ToyCorridor()

    class Copycat(FixedPolicy):
        def act(self, obs, task):
            return toy_expert(env)  # equals the call, 0.01 rad/s from the label

    r = collect(
        Copycat(), TwoVoiceExpert(), env, BUDGET, algo="hg-dagger", opts=RuleOptions(hg_on=0.005)
    )
    assert r.stats[1]["takeovers"] > 0  # judged by the label (0.01 > 0.005)
    took = (d := r.data).iteration == 1
    np.testing.assert_array_equal(d.label[took & d.labelled], d.action[took & d.labelled])
