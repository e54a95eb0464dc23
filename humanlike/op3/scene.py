"""The manipulation scene: a table in front of the OP3 and the five objects of the paper.

All positions are in the OP3 body frame (x forward, y left, z up) [m]. Sizes are ours, scaled to
the 0.5 m tall robot (SPEC.md names the objects, not their sizes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from humanlike.exceptions import InvalidInputError

__all__ = [
    "ObjectSpec",
    "OBJECTS",
    "TRAIN_OBJECTS",
    "TEST_OBJECT",
    "TABLE_TOP_Z",
    "TABLE_CENTER",
    "TABLE_SIZE",
    "PlacedObject",
    "place_object",
]

TABLE_TOP_Z = 0.0  # height of the table top in the body frame [m]
TABLE_SIZE = (0.40, 0.70, 0.02)  # x, y, thickness [m]
TABLE_CENTER = (0.07 + TABLE_SIZE[0] / 2, 0.0, TABLE_TOP_Z - TABLE_SIZE[2] / 2)


@dataclass(frozen=True)
class ObjectSpec:
    """One graspable object.

    Attributes:
        name: Identifier, e.g. ``"storage_box"``.
        shape: ``"box"``, ``"cylinder"`` (upright) or ``"sphere"``.
        size: Box: ``(sx, sy, sz)`` [m]; cylinder: ``(radius, height)`` [m]; sphere: ``(radius,)``.
        color: RGB in [0, 1].
    """

    name: str
    shape: str
    size: tuple[float, ...]
    color: tuple[float, float, float]

    @property
    def height(self) -> float:
        """Height of the object [m]."""
        if self.shape == "box":
            return self.size[2]
        if self.shape == "cylinder":
            return self.size[1]
        return 2 * self.size[0]

    @property
    def half_width(self) -> float:
        """Half the extent along y, where the hands grasp it [m]."""
        return self.size[1] / 2 if self.shape == "box" else self.size[0]


OBJECTS: dict[str, ObjectSpec] = {
    "storage_box": ObjectSpec("storage_box", "box", (0.07, 0.09, 0.05), (0.15, 0.35, 0.80)),
    "sponge": ObjectSpec("sponge", "box", (0.06, 0.07, 0.03), (0.95, 0.85, 0.15)),
    "glass": ObjectSpec("glass", "cylinder", (0.025, 0.07), (0.70, 0.85, 0.90)),
    "ball": ObjectSpec("ball", "sphere", (0.03,), (0.20, 0.70, 0.25)),
    "box": ObjectSpec("box", "box", (0.06, 0.06, 0.06), (0.65, 0.45, 0.25)),
    # Held out: the test manipulation of the paper (an orange ball), never in training data.
    "orange_ball": ObjectSpec("orange_ball", "sphere", (0.032,), (1.00, 0.50, 0.05)),
}
TRAIN_OBJECTS = ("storage_box", "sponge", "glass", "ball", "box")
TEST_OBJECT = "orange_ball"


@dataclass
class PlacedObject:
    """An object with its pose in the body frame.

    Attributes:
        spec: The object.
        center: Centre of the object [m], shape ``(3,)``.
        yaw: Rotation about z [rad] (boxes only; 0 for round objects).
    """

    spec: ObjectSpec
    center: NDArray[np.float64]
    yaw: float = 0.0

    @property
    def rotation(self) -> NDArray[np.float64]:
        """Rotation matrix body <- object, shape ``(3, 3)``."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def place_object(name: str, rng: np.random.Generator) -> PlacedObject:
    """Put object ``name`` on the table at a random position in reach.

    Args:
        name: A key of :data:`OBJECTS`.
        rng: Random generator (the only source of randomness).

    Raises:
        InvalidInputError: Unknown object name, or ``rng`` not a numpy Generator.
    """
    if name not in OBJECTS:
        raise InvalidInputError(f"unknown object {name!r}; expected one of {sorted(OBJECTS)}")
    if not isinstance(rng, np.random.Generator):
        raise InvalidInputError(
            f"Expected rng as a numpy.random.Generator (np.random.default_rng(seed)), got "
            f"{type(rng).__name__}"
        )
    spec = OBJECTS[name]
    x = rng.uniform(0.16, 0.21)
    y = rng.uniform(-0.02, 0.02)
    yaw = rng.uniform(-0.2, 0.2) if spec.shape == "box" else 0.0
    return PlacedObject(spec, np.array([x, y, TABLE_TOP_Z + spec.height / 2]), yaw)
