"""Helpers shared by the tests (imported as ``from helpers import ...``; pytest puts tests/ on
the path)."""

from __future__ import annotations

import numpy as np

from humanlike.datasets import Demonstration


def rotate_elbow(d: Demonstration, delta: np.ndarray | float, name: str) -> Demonstration:
    """The demonstration with the elbow turned by ``delta`` [rad] about S -> W (psi + delta).

    ``delta`` is one angle or one per sample, shape ``(n,)``; Rodrigues' formula about the unit
    shoulder-wrist axis keeps the segment lengths and the wrist.
    """
    u = d.wrist - d.shoulder
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = d.elbow - d.shoulder
    c = np.cos(delta)[:, None] if np.ndim(delta) else np.cos(delta)
    s = np.sin(delta)[:, None] if np.ndim(delta) else np.sin(delta)
    rot = r * c + np.cross(u, r) * s + u * np.sum(u * r, axis=1, keepdims=True) * (1 - c)
    out = d.select(slice(None), name=name)
    out.elbow = d.shoulder + rot
    return out
