"""The four tasks in the indoor world, the expert on them, and the evaluation's numbers."""

from __future__ import annotations

import numpy as np
import pytest

from humanlike.exceptions import InvalidInputError
from humanlike.nav.imitation.evaluation import evaluate, summarize, wilson
from humanlike.nav.imitation.exceptions import UnknownTaskError
from humanlike.nav.imitation.expert import NavExpert
from humanlike.nav.imitation.tasks import TASKS, TEST_SEED_OFFSET, TaskEnv, depth_to_input


def test_test_worlds_are_disjoint_from_training_worlds():
    train, test = TaskEnv("train", n_worlds=6), TaskEnv("test", n_worlds=6)
    assert not set(train.world_seeds) & set(test.world_seeds)
    assert min(test.world_seeds) == TEST_SEED_OFFSET
    for task in range(4):
        train.reset(task, 3)
        test.reset(task, 3)
        assert train.spec.world_seed in train.world_seeds
        assert test.spec.world_seed in test.world_seeds


def test_episodes_are_reproducible_from_their_seed():
    a, b = TaskEnv(), TaskEnv()
    np.testing.assert_array_equal(a.reset(2, 7), b.reset(2, 7))
    assert a.spec == b.spec
    assert a.reset(2, 8).shape == (1, 60, 80)


def test_the_image_does_not_show_the_speed_that_the_expert_label_depends_on():
    # why DAgger fell below BC (docs/imitation.md): at the same pose the depth image is the same
    # at any speed, but the expert's acceleration label is not
    env = TaskEnv("train", n_worlds=3)
    images, labels = [], []
    for v in (0.0, 0.35):
        env.reset(1, 4)
        env._v = v  # the same start pose, another speed
        images.append(env.observation())
        labels.append(NavExpert().label(env)[0])
    np.testing.assert_array_equal(images[0], images[1])
    assert labels[0] > labels[1] + 0.5  # stopped: speed up; at cruise speed: about hold


def test_the_speed_channel_holds_the_speed_and_only_then():
    env = TaskEnv("train", n_worlds=3, speed_input=True)
    plain = TaskEnv("train", n_worlds=3)
    obs = env.reset(0, 7)
    assert obs.shape == env.obs_shape == (2, 60, 80)
    np.testing.assert_array_equal(obs[:1], plain.reset(0, 7))
    np.testing.assert_allclose(obs[1], 0.2 / env.v_max)  # the start speed 0.2 m/s
    for _ in range(3):
        obs, _ = env.step(np.array([1.0, 0.0]))
    np.testing.assert_allclose(obs[1], env.speed / env.v_max)
    assert env.speed == pytest.approx(0.5)  # 0.2 + 3 x 0.2 s x 1 m/s^2, clipped at v_max
    assert env.describe()["speed_input"] is True and "speed_input" not in plain.describe()


class _ExpertPolicy:
    """The noise-free expert as a 'policy' (it reads the env it is bound to)."""

    def __init__(self, env):
        self.env, self.expert = env, NavExpert(human=False)

    def reset(self):
        pass

    def act(self, obs, task):
        return self.expert(self.env)


def test_the_expert_completes_every_task_in_test_worlds():
    env = TaskEnv("test", n_worlds=4)
    s = summarize(evaluate(_ExpertPolicy(env), env, episodes=2, seed=5), TASKS)
    for name in TASKS:
        assert s["tasks"][name]["successes"] == 2, (name, s["tasks"][name])
        assert s["tasks"][name]["collisions"] == 0


def test_driving_straight_into_a_wall_collides_and_danger_sees_it_coming():
    env = TaskEnv("train", n_worlds=3)
    env.reset(2, 0)
    seen = False
    for _ in range(400):
        seen |= env.danger(np.array([0.5, 0.0]), 1.0)
        _, info = env.step(np.array([0.5, 0.0]))
        if info.done:
            break
    assert info.collided and seen


def test_unknown_task_and_split_are_refused():
    env = TaskEnv(n_worlds=2)
    with pytest.raises(
        UnknownTaskError, match=r"expected a task index in 0..3 or one of .*got 'fly'"
    ):
        env.reset("fly", 0)
    assert env.reset("to-room", 0).shape == (1, 60, 80)
    with pytest.raises(InvalidInputError, match="expected split 'train' or 'test', got 'val'"):
        TaskEnv("val")


def test_a_bad_action_is_refused_before_the_state_changes():
    from humanlike.nav.imitation.exceptions import PolicyOutputError

    env = TaskEnv(n_worlds=2)
    env.reset(0, 0)
    for bad in (np.zeros(3), [float("nan"), 0.0], "go"):
        with pytest.raises(PolicyOutputError, match="expected"):
            env.step(bad)
        with pytest.raises(PolicyOutputError):
            env.danger(bad, 1.0)
    with pytest.raises(InvalidInputError, match="Expected horizon a finite time >= 0"):
        env.danger([0.0, 0.0], float("nan"))
    _, info = env.step([0.5, 0.0])  # the episode goes on (a NaN speed was kept before)
    assert np.isfinite(info.clearance) and info.time > 0


def test_depth_mapping_near_bright_missing_black():
    d = np.array([[0.0, 0.8, 4.0, 2.4]], dtype=np.float32)
    np.testing.assert_allclose(depth_to_input(d, 0.8, 4.0)[0], [[0.0, 1.0, 0.0, 0.5]])


def test_wilson_interval_values():
    # the paper's 10 attempts at 60 %: 31-83 %; 50 attempts: 46-72 %
    p, lo, hi = wilson(6, 10)
    assert (p, round(lo, 3), round(hi, 3)) == (0.6, 0.313, 0.832)
    assert [round(v, 3) for v in wilson(30, 50)] == [0.6, 0.462, 0.724]
    assert wilson(0, 50)[1] == 0.0 and wilson(50, 50)[2] == 1.0
    with pytest.raises(InvalidInputError, match="expected 0 <= k <= n and n >= 1, got k=3, n=2"):
        wilson(3, 2)
