"""Swivel-angle geometry: psi from shoulder, elbow and wrist centres, and angle helpers."""

from humanlike.swivel.angles import angle_diff, angle_mae, angle_rmse, unwrap_angle, wrap_angle
from humanlike.swivel.geometry import (
    DOWN,
    SwivelGradient,
    elbow_on_circle,
    swivel_angle,
    swivel_gradient,
)

__all__ = [
    "DOWN",
    "SwivelGradient",
    "angle_diff",
    "angle_mae",
    "angle_rmse",
    "elbow_on_circle",
    "swivel_angle",
    "swivel_gradient",
    "unwrap_angle",
    "wrap_angle",
]
