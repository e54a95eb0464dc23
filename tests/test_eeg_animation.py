"""The viewer's hook for extra geometry (``Viewer.add_geometry`` and ``animate(geometry=...)``),
which the EEG grasp animation draws its fingers, object and table with.
"""

from __future__ import annotations

import numpy as np
import pytest

import humanlike
from humanlike.exceptions import InvalidInputError
from humanlike.viz import Viewer


def _moving_box(n: int = 4) -> np.ndarray:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3] = 0.1 * np.arange(n)
    return T


def test_added_geometry_moves_in_the_robots_animation(monkeypatch):
    pytest.importorskip("meshcat")
    arm = humanlike.load_robot("kuka_lwr4")
    import meshcat.geometry as g

    with Viewer(arm) as v:
        if not v.enabled:
            pytest.skip("viewer disabled (HUMANLIKE_NO_VIEWER=1)")
        sent = []
        cls = type(v.vis)
        real = cls.set_animation
        monkeypatch.setattr(
            cls, "set_animation", lambda vis, anim, **kw: (sent.append(anim), real(vis, anim, **kw))
        )
        v.add_geometry("tool/box", g.Box([0.1, 0.1, 0.1]), pose=np.eye(4))
        T = _moving_box(4)
        v.animate(np.zeros((4, 7)), 0.1, swivel=False, geometry={"tool/box": T})
    (anim,) = sent
    clips = {p.lower(): c for p, c in anim.clips.items()}
    key = next(k for k in clips if k.endswith("/geometry/tool/box"))
    track = clips[key].tracks["position"]
    assert track.frames == [0, 1, 2, 3]
    assert [x[0] for x in track.values] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert any("/robot/" in k for k in clips)  # the robot is in the same animation


def test_geometry_hook_checks_its_input():
    arm = humanlike.load_robot("kuka_lwr4")
    v = Viewer(arm, enabled=False)
    v.add_geometry("object", geometry=None)  # disabled: nothing drawn, the name is known
    v.animate(np.zeros((2, 7)), 0.1, geometry={"object": _moving_box(1)})
    with pytest.raises(
        InvalidInputError,
        match=r"Expected a geometry name like 'object' or 'gripper/left', got '/x'",
    ):
        v.add_geometry("/x", None)
    with pytest.raises(
        InvalidInputError, match=r"Expected the pose of 'a' of shape \(4, 4\), got \(3, 3\)"
    ):
        v.add_geometry("a", None, pose=np.eye(3))
    with pytest.raises(
        InvalidInputError,
        match=r"Expected the transforms of 'object' of shape \(n > 0, 4, 4\), got \(4, 4\)",
    ):
        v.animate(np.zeros((2, 7)), 0.1, geometry={"object": np.eye(4)})
    with pytest.raises(
        InvalidInputError,
        match=r"Expected geometry added with add_geometry \(\['object'\]\), got \['table'\]",
    ):
        v.animate(np.zeros((2, 7)), 0.1, geometry={"table": _moving_box(2)})
    bad = _moving_box(2)
    bad[1, 0, 3] = np.nan
    with pytest.raises(
        InvalidInputError, match=r"Expected the transforms of 'object' to be finite, got NaN/inf"
    ):
        v.animate(np.zeros((2, 7)), 0.1, geometry={"object": bad})
