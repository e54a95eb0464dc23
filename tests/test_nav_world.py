"""The indoor world, its file, the depth camera, the base and the step API (humanlike.nav)."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from humanlike.exceptions import HumanlikeError
from humanlike.nav import (
    CollisionError,
    DepthCamera,
    DiffDriveBase,
    NavEnv,
    World,
    WorldFileError,
    generate_world,
    load_world,
)
from humanlike.nav.base import integrate_unicycle
from humanlike.nav.camera import check_depth_image, exact_depth_reference
from humanlike.nav.collision import clearance, first_hit
from humanlike.nav.exceptions import DepthImageError
from humanlike.nav.world import BOX, CYLINDER


@pytest.fixture(scope="module")
def world():
    return generate_world(3)


def _hand_world():
    """A 6 x 4 m room: four walls, a rotated box, a bin, a table (legs + top), a low seat."""
    rows, tags = [], []
    for cx, cy, hx, hy in ((3, 0.1, 3, 0.1), (3, 3.9, 3, 0.1), (0.1, 2, 0.1, 2), (5.9, 2, 0.1, 2)):
        rows.append([BOX, cx, cy, hx, hy, 0.0, 0.0, 2.6])
        tags.append("wall")
    rows += [
        [BOX, 4.0, 1.0, 0.3, 0.2, 0.6, 0.0, 1.0],
        [CYLINDER, 4.5, 2.8, 0.2, 0.0, 0.0, 0.0, 1.5],
        [BOX, 2.5, 2.5, 0.5, 0.35, 0.2, 0.70, 0.74],
        [CYLINDER, 2.1, 2.2, 0.025, 0.0, 0.0, 0.0, 0.70],
        [BOX, 1.5, 1.0, 0.2, 0.2, 0.0, 0.43, 0.46],
    ]
    tags += ["crate", "bin", "table_top", "table_leg", "chair_seat"]
    return World(np.array(rows, dtype=float), tags, size=(6.0, 4.0))


# ---------------------------------------------------------------------- world
def test_generation_is_seeded(world):
    again = generate_world(3)
    assert np.array_equal(world.obstacles, again.obstacles) and world.tags == again.tags
    assert not np.array_equal(
        world.obstacles.shape, generate_world(4).obstacles.shape
    ) or not np.allclose(world.obstacles, generate_world(4).obstacles)


def test_world_has_corridors_junctions_rooms_and_furniture(world):
    degree = np.bincount(world.edges.ravel(), minlength=len(world.nodes))
    assert degree.max() >= 3  # a junction
    assert len(world.rooms) >= 1
    tags = set(world.tags).union(*(generate_world(s).tags for s in (2, 4)))
    assert {"wall", "table_leg", "table_top", "chair_leg", "chair_seat", "bin"} <= tags
    # every graph node is free space for the robot
    base = DiffDriveBase()
    for n in world.nodes:
        assert clearance(world.obstacles, n[0], n[1], base.height) > base.radius


def test_world_file_round_trip(tmp_path, world):
    p = world.save(tmp_path / "w.json")
    back = load_world(p)
    assert np.allclose(back.obstacles, world.obstacles) and back.tags == world.tags
    assert np.array_equal(back.edges, world.edges) and back.seed == 3
    assert json.loads(p.read_text())["format"] == "humanlike.nav.world"


@pytest.mark.parametrize(
    "text, words",
    [
        ("{not json", "does not parse"),
        ('{"format": "other"}', "expected format 'humanlike.nav.world'"),
        ('{"format": "humanlike.nav.world", "version": 1, "size": [1, 1]}', "'obstacles'"),
        (
            '{"format": "humanlike.nav.world", "version": 1, "size": [1, 1], "obstacles": '
            '[{"type": "cone", "center": [0, 0], "z": [0, 1]}]}',
            "'box' or 'cylinder'",
        ),
        (
            '{"format": "humanlike.nav.world", "version": 1, "size": [1, 1], "obstacles": '
            '[{"type": "cylinder", "center": [0, 0], "radius": -1, "z": [0, 1]}]}',
            "positive half sizes",
        ),
    ],
)
def test_bad_world_file_names_the_file(tmp_path, text, words):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(WorldFileError) as e:
        load_world(p)
    assert str(p) in str(e.value) and words in str(e.value)
    assert isinstance(e.value, HumanlikeError)


@pytest.mark.parametrize(
    "change, words",
    [
        ({"graph": "x"}, "'graph' as an object with nodes and edges, got str"),
        ({"graph": []}, "'graph' as an object with nodes and edges, got list"),
        ({"size": [-5, -5]}, "Expected size (x, y) of finite positive extents"),
        ({"size": [1e999, 10]}, "Expected size (x, y) of finite positive extents"),
        ({"ceiling": -1}, "Expected a finite positive ceiling [m], got -1.0"),
        ({"graph": {"nodes": [[0, 0, 0]], "edges": []}}, "nodes to have shape (m, 2), got (1, 3)"),
        ({"graph": {"nodes": [[float("nan"), 0]], "edges": []}}, "finite nodes, got NaN/inf"),
        ({"rooms": [[0, 0, float("nan"), 1]]}, "finite rooms, got NaN/inf"),
    ],
)
def test_a_world_file_with_bad_extents_or_graph_is_refused(tmp_path, world, change, words):
    # each of these loaded before and failed later (NavEnv.reset) or ran on NaN junctions
    d = {**world.to_dict(), **change}
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d).replace("Infinity", "1e999"))
    with pytest.raises(WorldFileError) as e:
        load_world(p)
    assert str(e.value).startswith(f"{p}: expected") and words in str(e.value)


def test_missing_world_file(tmp_path):
    with pytest.raises(WorldFileError, match="world file not found"):
        load_world(tmp_path / "none.json")


# ---------------------------------------------------------------------- collision
def _brute_hit(obs, x, y, r, height):
    """Sample the disc densely; a sample inside a footprint below ``height`` is a hit."""
    rr, aa = np.meshgrid(np.linspace(0, r * 0.999, 25), np.linspace(0, 2 * np.pi, 90))
    px, py = x + (rr * np.cos(aa)).ravel(), y + (rr * np.sin(aa)).ravel()
    for kind, cx, cy, a, b, yaw, z0, _z1 in obs:
        if z0 >= height:
            continue
        if kind == BOX:
            c, s = math.cos(yaw), math.sin(yaw)
            lx, ly = c * (px - cx) + s * (py - cy), -s * (px - cx) + c * (py - cy)
            inside = (np.abs(lx) <= a) & (np.abs(ly) <= b)
        else:
            inside = np.hypot(px - cx, py - cy) <= a
        if inside.any():
            return True
    return False


def test_collision_matches_point_sampling():
    w = _hand_world()
    rng = np.random.default_rng(0)
    n_hit = 0
    for x, y in rng.uniform([0, 0], [6, 4], size=(400, 2)):
        hit = first_hit(w.obstacles, x, y, 0.177, 0.5) >= 0
        n_hit += hit
        d = clearance(w.obstacles, x, y, 0.5)
        if abs(d - 0.177) > 0.01:  # away from the grazing band the sampling resolves
            assert hit == _brute_hit(w.obstacles, x, y, 0.177, 0.5), (x, y)
    assert 50 < n_hit < 350


def test_table_top_passes_over_the_robot_but_seat_and_legs_do_not():
    w = _hand_world()
    assert first_hit(w.obstacles, 2.6, 2.6, 0.177, 0.5) == -1  # under the table top
    assert w.tags[first_hit(w.obstacles, 2.1, 2.2, 0.177, 0.5)] == "table_leg"
    assert w.tags[first_hit(w.obstacles, 1.5, 1.0, 0.177, 0.5)] == "chair_seat"
    assert first_hit(w.obstacles, 1.5, 1.0, 0.177, 0.40) == -1  # a lower robot passes under


def test_start_inside_an_obstacle_is_refused():
    env = NavEnv(_hand_world(), seed=0)
    with pytest.raises(CollisionError) as e:
        env.reset([4.5, 2.8, 0.0])
    assert "inside obstacle 5 (bin)" in str(e.value)
    with pytest.raises(CollisionError, match="on the floor"):
        env.reset([-1.0, 2.0, 0.0])


# ---------------------------------------------------------------------- camera
@pytest.mark.parametrize("seed", [0, 1])
def test_renderer_matches_the_3d_reference(world, seed):
    cam = DepthCamera(width=40, height=30)
    env = NavEnv(world, camera=cam, seed=seed)
    for _ in range(6):
        p = env.free_start(margin=0.0)
        a, b = cam.exact_depth(world, p), exact_depth_reference(cam, world, p)
        both = np.isfinite(a) & np.isfinite(b)
        differ = np.isfinite(a) != np.isfinite(b)
        # only a pixel at the range limit (4 m) may fall either way by rounding
        assert np.all(np.abs(np.where(np.isfinite(a), a, b)[differ] - cam.max_range) < 1e-9)
        np.testing.assert_allclose(a[both], b[both], atol=1e-9)


def test_renderer_sees_under_the_table_and_the_thin_leg():
    w = _hand_world()
    cam = DepthCamera(width=160, height=120)
    p = np.array([1.0, 2.2, 0.0])  # looking along +x at the table leg at x 2.1
    a, b = cam.exact_depth(w, p), exact_depth_reference(cam, w, p)
    both = np.isfinite(a) & np.isfinite(b)
    np.testing.assert_allclose(a[both], b[both], atol=1e-9)
    # the middle row band (camera height 0.4 m) sees the leg at 1.1 m - leg radius
    mid = a[60, 75:85]
    assert np.any(np.abs(mid - (1.1 - 0.025)) < 0.01)


def test_sensing_range_noise_and_dropout(world):
    cam = DepthCamera()
    p = NavEnv(world, seed=0).free_start()
    exact = cam.exact_depth(world, p)
    img = cam.render(world, p, np.random.default_rng(0))
    assert img.shape == (120, 160) and img.dtype == np.float32
    valid = img > 0
    assert np.all((img[valid] > 0.7) & (img[valid] < 4.2))
    in_range = (exact >= 0.8) & (exact <= 4.0)
    assert not np.any(valid & ~in_range)  # beyond range or too near: missing
    frac_dropped = 1 - valid[in_range].mean()
    assert 0.003 < frac_dropped < 0.03
    err = (img - exact)[valid]
    assert 0.0005 < np.std(err) < 0.03
    again = cam.render(world, p, np.random.default_rng(0))
    assert np.array_equal(img, again)
    clean = cam.render(world, p, None)
    assert np.array_equal(clean > 0, in_range)


_JIT_SCRIPT = """
import json, warnings, numpy as np
warnings.simplefilter("ignore")  # numpy warns of the generator's intended uint64 wrap-around
from humanlike.nav import DepthCamera, generate_world
from humanlike.nav.collision import clearance
w = generate_world(5, nx=2, ny=2)
cam = DepthCamera(width=20, height=15)
d = cam.exact_depth(w, [2.4, 2.4, 0.3])
img = cam.render(w, [2.4, 2.4, 0.3], np.random.default_rng(3))  # noise and dropout too
print(json.dumps([np.where(np.isfinite(d), d, -1).tolist(), clearance(w.obstacles, 2.4, 2.4, 0.5),
                  img.tolist()]))
"""


def test_kernels_give_the_same_depth_as_plain_python():
    outs = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        r = subprocess.run(
            [sys.executable, "-c", _JIT_SCRIPT],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert r.returncode == 0, r.stderr[-2000:]
        outs.append(json.loads(r.stdout.strip().splitlines()[-1]))
    np.testing.assert_allclose(outs[0][0], outs[1][0], atol=1e-12)
    assert outs[0][1] == pytest.approx(outs[1][1], abs=1e-12)
    assert outs[0][2] == outs[1][2]


@pytest.mark.parametrize(
    "img, words",
    [
        (np.zeros((100, 160)), "shape (120, 160) [m], got shape (100, 160)"),
        (np.full((120, 160), np.nan), "got NaN/inf at 19200 pixel(s)"),
        (np.zeros((120, 160), dtype=object), "numeric depth image"),
    ],
)
def test_bad_depth_image(img, words):
    with pytest.raises(DepthImageError) as e:
        check_depth_image(img)
    assert words in str(e.value)


# ---------------------------------------------------------------------- base and env
def test_unicycle_arc_is_exact():
    p = integrate_unicycle(np.zeros(3), 0.3, 0.5, math.pi / 0.5)  # half a circle of radius 0.6
    np.testing.assert_allclose(p, [0.0, 1.2, math.pi], atol=1e-12)
    half = integrate_unicycle(integrate_unicycle(np.zeros(3), 0.3, 0.5, 1.0), 0.3, 0.5, 1.0)
    np.testing.assert_allclose(half, integrate_unicycle(np.zeros(3), 0.3, 0.5, 2.0), atol=1e-12)


def test_wheel_limits_and_constant_speed():
    base = DiffDriveBase()
    v, w = base.clip(0.3, 10.0)
    assert v == 0.3 and w == pytest.approx(2 * (0.7 - 0.3) / 0.23)
    with pytest.raises(HumanlikeError, match="no constant_speed"):
        DiffDriveBase(constant_speed=None).step(_hand_world(), np.array([3.0, 2.0, 0.0]), 0.0, 0.1)


def test_env_stops_at_the_wall_and_counts_the_collision():
    env = NavEnv(_hand_world(), seed=0)
    obs = env.reset([3.0, 1.6, math.pi])  # heading -x toward the wall at x = 0.2
    n = 0
    while not obs.collided and n < 200:
        obs = env.step(0.0)
        n += 1
    assert obs.collided and obs.collisions == 1
    assert 0.2 + 0.177 <= obs.pose[0] < 0.2 + 0.177 + 0.03
    assert obs.distance == pytest.approx(3.0 - obs.pose[0], abs=1e-9)
    assert obs.depth.shape == (120, 160)


def test_env_runs_are_reproducible(world):
    def run():
        env = NavEnv(world, seed=7)
        obs = env.reset()
        for _ in range(5):
            obs = env.step(0.2)
        return obs

    a, b = run(), run()
    assert np.array_equal(a.pose, b.pose) and np.array_equal(a.depth, b.depth)


def test_the_world_layer_loads_without_torch():
    code = (
        "import sys, humanlike.nav, humanlike.nav.operator, humanlike.nav.dataset\n"
        "assert 'torch' not in sys.modules, 'torch loaded'\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]


def test_env_copy_replays_the_same_steps_and_leaves_the_original_as_it_was(world):
    env = NavEnv(world, camera=DepthCamera(width=40, height=30), seed=3)
    env.reset()
    for _ in range(3):
        env.step(0.2)
    twin = env.copy()
    a = [env.step(w) for w in (0.5, -0.3, 0.0)]
    b = [twin.step(w) for w in (0.5, -0.3, 0.0)]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.pose, y.pose)
        np.testing.assert_array_equal(x.depth, y.depth)  # the same camera noise
    before = env.obs
    twin.step(0.8)
    assert env.obs is before
    np.testing.assert_array_equal(env.reset().pose, twin.reset().pose)  # same start draws
    twin.reset()
    assert not np.array_equal(env.obs.pose, twin.obs.pose)  # its own generator, advanced
