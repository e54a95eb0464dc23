"""The human-like joystick operator and the five classes of its log (humanlike.nav.operator)."""

import numpy as np
import pytest

from humanlike.exceptions import InvalidInputError
from humanlike.nav import NavEnv, World, generate_world
from humanlike.nav.operator import (
    CLASS_NAMES,
    OMEGA_PRESETS,
    HumanOperator,
    OperatorConfig,
    discretise,
    joy_log_value,
    route_between,
)


@pytest.fixture(scope="module")
def world():
    return generate_world(1)


def test_joy_log_quantises_and_applies_the_dead_zone():
    assert joy_log_value(0.04) == 0.0
    assert joy_log_value(-1.0) == -1.0
    assert joy_log_value(0.5) == pytest.approx((round(0.5 * 32767) / 32767 - 0.05) / 0.95)
    assert joy_log_value(2.0) == 1.0  # a stick cannot go past its end


def test_five_classes_in_the_paper_order_and_sign():
    # positive axis is a left turn; class 0 full right ... 4 full left
    assert discretise([-1.0, -0.5, 0.0, 0.5, 1.0]).tolist() == [0, 1, 2, 3, 4]
    assert CLASS_NAMES[0] == "full right" and CLASS_NAMES[4] == "full left"
    assert OMEGA_PRESETS[2] == 0.0 and OMEGA_PRESETS[4] > 0 > OMEGA_PRESETS[0]
    # thresholds at logged values 0.25 and 0.75 (ties to the smaller turn)
    a = np.linspace(-1, 1, 2001)
    v = joy_log_value(a)
    k = discretise(a)
    assert np.all(k[np.abs(v) <= 0.25] == 2)
    assert np.all(k[(v > 0.25) & (v <= 0.75)] == 3) and np.all(k[v > 0.75] == 4)
    assert np.all(k[(v < -0.25) & (v >= -0.75)] == 1) and np.all(k[v < -0.75] == 0)
    # the nearest preset of the logged value
    nearest = np.argmin(np.abs(v[:, None] - OMEGA_PRESETS[None, :] / OMEGA_PRESETS[4]), axis=1)
    off_tie = np.min(np.abs(np.abs(v)[:, None] - np.array([0.25, 0.75])), axis=1) > 1e-9
    assert np.array_equal(k[off_tie], nearest[off_tie])


def test_discretise_refuses_nan():
    with pytest.raises(InvalidInputError, match="finite stick values"):
        discretise([0.1, np.nan])


def _scripted(intents, **cfg):
    """An operator whose intent follows a script [rad/s], to watch the stick dynamics."""
    op = HumanOperator(generate_world(0, nx=2, ny=2), config=OperatorConfig(**cfg), seed=3)
    seq = iter(intents)
    op.intent = lambda pose: next(seq)  # type: ignore[method-assign]
    return op, [op.act(np.zeros(3)).axis for _ in intents]


def test_plain_intent_without_the_human_part():
    w = 0.6 * OMEGA_PRESETS[4]
    _, axes = _scripted([0.0] * 3 + [w] * 5, human=False)
    assert axes == [0.0] * 3 + [pytest.approx(0.6)] * 5


def test_reaction_delay_smoothing_and_over_steer():
    w = 0.6 * OMEGA_PRESETS[4]
    op, axes = _scripted([0.0] * 5 + [w] * 60, tremor=0.0, hesitation_rate=0.0)
    n_delay = int(round(op.delay / op.dt))
    assert 2 <= n_delay <= 4
    assert axes[: 5 + n_delay] == [0.0] * (5 + n_delay)  # nothing before the delay
    assert 0.0 < axes[5 + n_delay] < 0.6  # then a lag, not a jump
    assert max(axes) > 0.6 * 1.05  # over-steer beyond the intent
    assert axes[-1] == pytest.approx(0.6, abs=0.01)  # which decays back to it


def test_hesitation_holds_the_stick():
    w = 0.6 * OMEGA_PRESETS[4]
    _, axes = _scripted([w] * 20, tremor=0.0, hesitation_rate=1e6, hesitation_s=(10.0, 10.0))
    assert axes == [0.0] * 20  # frozen at the centre the whole time


def test_operator_is_seeded(world):
    def run(seed):
        env = NavEnv(world, seed=0, render=False)
        op = HumanOperator(world, seed=seed)
        obs = env.reset([*world.nodes[0], 0.0])
        op.reset(obs.pose)
        out = []
        for _ in range(100):
            c = op(obs)
            out.append(c.axis)
            obs = env.step(c.omega)
        return out

    assert run(0) == run(0) and run(0) != run(1)


def test_exploring_operator_drives_the_corridors_and_uses_all_classes(world):
    env = NavEnv(world, seed=0, render=False)
    op = HumanOperator(world, config=OperatorConfig(explore="graph"), seed=0)
    obs = env.reset([*world.nodes[0], 0.0])
    op.reset(obs.pose)
    labels = []
    for _ in range(900):
        c = op(obs)
        labels.append(c.label)
        obs = env.step(c.omega)
    assert obs.collisions == 0 and obs.distance > 25.0
    assert np.count_nonzero(op.visits) >= 5
    assert set(labels) == {0, 1, 2, 3, 4}


def test_route_following_reaches_the_goal(world):
    route = route_between(world, 0, len(world.nodes) - 1)
    assert route[0] == 0 and route[-1] == len(world.nodes) - 1
    assert all(b in world.neighbours(a) for a, b in zip(route[:-1], route[1:], strict=True))
    env = NavEnv(world, seed=0, render=False)
    op = HumanOperator(world, route=route, seed=0)
    obs = env.reset([*world.nodes[0], 0.0])
    while not op.done and obs.t < 200.0:
        obs = env.step(op(obs).omega)
    assert op.done and not obs.collisions
    assert np.linalg.norm(obs.pose[:2] - world.nodes[route[-1]]) < 1.0


def test_bad_route_is_refused(world):
    with pytest.raises(InvalidInputError, match="route of node indices"):
        HumanOperator(world, route=[0, 999])


# ------------------------------------------------------------- exploring by what it sees
def _box(x0, y0, x1, y1):
    return [0.0, (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2, 0.0, 0.0, 2.6]


def _t_junction(closed=False):
    """A corridor 1.6 m wide along x (y in 4.2..5.8) into a crossing one (x in 6.4..8.0)
    that runs across the whole floor; ``closed``: a dead end at x = 6.4 instead."""
    rows = [_box(0.0, 3.9, 6.4, 4.2), _box(0.0, 5.8, 6.4, 6.1), _box(8.0, 0.0, 8.3, 10.0)]
    if closed:
        rows.append(_box(6.4, 3.9, 6.7, 6.1))
    return World(
        np.array(rows), ["wall"] * len(rows), size=(9.0, 10.0), nodes=[[1.0, 5.0], [7.2, 5.0]]
    )


def _viewer(world, **cfg):
    return HumanOperator(world, config=OperatorConfig(human=False, **cfg), seed=0)


def test_view_operator_keeps_the_middle_of_a_corridor():
    w = _t_junction()
    op = _viewer(w, side_bias=0.0)
    assert op.by_view
    bearings, d = op.view_free([2.0, 5.0, 0.0])
    assert bearings.shape == d.shape == (33,)
    assert np.allclose(d, d[::-1], atol=1e-6) and d.max() == pytest.approx(4.0)
    assert op.view_heading([2.0, 5.0, 0.0]) == pytest.approx(0.0, abs=1e-9)
    # off the centre line toward the left wall it heads right, and back
    assert op.view_heading([2.0, 5.4, 0.0]) < -0.01
    assert op.view_heading([2.0, 4.6, 0.0]) > 0.01


def test_view_operator_turns_to_its_habitual_side_at_a_t():
    w = _t_junction()
    pose = [5.0, 5.0, 0.0]
    left, right = _viewer(w).view_heading(pose), _viewer(w, habit=-1.0).view_heading(pose)
    assert left > 0.05 and right == pytest.approx(-left)
    # the nearer the wall ahead, the harder it turns
    assert _viewer(w).view_heading([5.6, 5.0, 0.0]) > left
    assert _viewer(w).intent(pose) > 0.0 and _viewer(w, habit=-1.0).intent(pose) < 0.0


def test_view_operator_turns_full_at_a_dead_end():
    op = _viewer(_t_junction(closed=True))
    pose = [5.7, 5.0, 0.0]
    assert op.view_free(pose)[1].max() < 1.0
    assert op.view_heading(pose) == pytest.approx(0.8 * 1.6)  # beyond the fullest arc
    assert discretise(op.intent(pose) / 0.8) == 4  # full left (the look-around may trim it)
    op = _viewer(_t_junction(closed=True), habit=-1.0)
    assert discretise(op.intent(pose) / 0.8) == 0


def test_view_operator_explores_without_collisions(world):
    env = NavEnv(world, seed=0, render=False)
    op = HumanOperator(world, seed=0)
    obs = env.reset([*world.nodes[0], 0.0])
    op.reset(obs.pose)
    labels = []
    for _ in range(900):
        c = op(obs)
        labels.append(c.label)
        obs = env.step(c.omega)
    assert obs.collisions == 0 and obs.distance > 25.0
    assert not np.any(op.visits)  # no map, no memory of visits
    assert {1, 2, 3} <= set(labels)


@pytest.mark.parametrize(
    ("cfg", "text"),
    [
        ({"explore": "map"}, "Expected explore in ('view', 'graph'), got 'map'"),
        ({"habit": 0.5}, "Expected habit +1 (left) or -1 (right), got 0.5"),
        ({"view_rays": 1}, "Expected view_rays >= 2 and side_bias in [0, 1), got 1, 0.5"),
    ],
)
def test_bad_view_config_is_refused(cfg, text):
    with pytest.raises(InvalidInputError) as e:
        OperatorConfig(**cfg)
    assert str(e.value) == text
