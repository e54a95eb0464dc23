"""Learning to steer like a person from depth images (seeds/002, SPEC.md section 3).

A TurtleBot-like robot explores procedurally generated indoor floors with a Kinect-like depth
camera. The layers, one concept per module, lowest first:

* :mod:`~humanlike.nav.world`: :class:`World` (planar floor, vertical box and cylinder solids,
  corridor graph), :func:`generate_world` (seeded corridors, junctions, furnished rooms), the
  JSON world file (:meth:`World.save`, :func:`load_world`);
* :mod:`~humanlike.nav.collision`: the robot disc against the solids (compiled);
* :mod:`~humanlike.nav.camera`: :class:`DepthCamera` (57 x 43 deg, 0.8-4 m, Kinect noise and
  missing pixels) with the compiled 2.5-D column ray caster and its NumPy reference;
* :mod:`~humanlike.nav.base`: :class:`DiffDriveBase` (unicycle, wheel limits, constant speed);
* :mod:`~humanlike.nav.env`: :class:`NavEnv`, the step API (``reset``, ``step(omega)``);
* :mod:`~humanlike.nav.operator`: :class:`HumanOperator`, the human-like joystick expert
  (exploring by what it sees, or the corridor graph, or following a route;
  ``op(obs) -> JoystickCommand(axis, omega, label)``, ``op.intent(pose)``), and
  :func:`discretise`, the five classes of a joystick log;
* :mod:`~humanlike.nav.dataset`: operator-labelled frames, the paper's balanced sampling;
* :mod:`~humanlike.nav.tainet`: TaiNet, the paper's CNN, and its model file;
* :mod:`~humanlike.nav.decision`: winner-take-all, ``<Omega*, c>``, the local confidence rule,
  temperature, the class prior, speed,
  :class:`~humanlike.nav.decision.TaiNetPolicy`;
* :mod:`~humanlike.nav.train`: presets (``paper``, ``large``, ``quick``) and training;
* :mod:`~humanlike.nav.evaluate` and :mod:`~humanlike.nav.scene`: evaluation in unseen worlds,
  the report, the meshcat animation.

Torch is imported by :mod:`~.tainet`, :mod:`~.decision`, :mod:`~.train` and :mod:`~.evaluate`
only; this package and the modules above them load without it (tested).
"""

from humanlike.nav.base import BaseStep, DiffDriveBase
from humanlike.nav.camera import DepthCamera
from humanlike.nav.env import NavEnv, Observation
from humanlike.nav.exceptions import CollisionError, DepthImageError, WorldFileError
from humanlike.nav.operator import (
    CLASS_NAMES,
    OMEGA_PRESETS,
    HumanOperator,
    JoystickCommand,
    OperatorConfig,
    discretise,
    route_between,
)
from humanlike.nav.world import World, generate_world, load_world

__all__ = [
    "World",
    "generate_world",
    "load_world",
    "DepthCamera",
    "DiffDriveBase",
    "BaseStep",
    "NavEnv",
    "Observation",
    "HumanOperator",
    "OperatorConfig",
    "JoystickCommand",
    "discretise",
    "route_between",
    "OMEGA_PRESETS",
    "CLASS_NAMES",
    "WorldFileError",
    "CollisionError",
    "DepthImageError",
]
