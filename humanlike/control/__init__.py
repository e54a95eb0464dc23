"""Human-like control of a 7-DoF S-R-S arm (Figs. 5-6 of the paper).

Outer layer: a strict-priority velocity QP (hand pose > swivel angle > posture) under joint
position and velocity limits. Inner layer: joint impedance with gravity/Coriolis compensation
and an adaptive fuzzy term for unknown forces. A 1 kHz Pinocchio simulator, scenarios, metrics
and plots; ``humanlike simulate`` on the command line. See ``docs/control.md``.
"""

from humanlike.control.adaptive import AdaptiveConfig, AdaptiveFuzzyCompensator
from humanlike.control.controller import (
    ControllerConfig,
    ControlOutput,
    HumanlikeController,
    StepInfo,
    SwivelSource,
)
from humanlike.control.exceptions import QPSolverError, UnknownSolverError
from humanlike.control.hierarchy import HierarchyResult, TaskHierarchy
from humanlike.control.impedance import ImpedanceConfig, ImpedanceController
from humanlike.control.kinematics import ArmKinematics, ArmState
from humanlike.control.limits import LimitConfig
from humanlike.control.simulation import (
    ConstantWrench,
    SimulationConfig,
    SimulationResult,
    SinusoidWrench,
    StepWrench,
    simulate,
)
from humanlike.control.solvers import DEFAULT_SOLVER, QPBackend, available_solvers, make_backend
from humanlike.control.swivel_range import SwivelRange
from humanlike.control.tasks import HandPoseTask, PostureTask, SwivelTask, Task

__all__ = [
    "AdaptiveConfig",
    "AdaptiveFuzzyCompensator",
    "ArmKinematics",
    "ArmState",
    "ConstantWrench",
    "ControlOutput",
    "ControllerConfig",
    "DEFAULT_SOLVER",
    "HandPoseTask",
    "HierarchyResult",
    "HumanlikeController",
    "ImpedanceConfig",
    "ImpedanceController",
    "LimitConfig",
    "PostureTask",
    "QPBackend",
    "QPSolverError",
    "SimulationConfig",
    "SimulationResult",
    "SinusoidWrench",
    "StepInfo",
    "StepWrench",
    "SwivelRange",
    "SwivelSource",
    "SwivelTask",
    "Task",
    "TaskHierarchy",
    "UnknownSolverError",
    "available_solvers",
    "make_backend",
    "simulate",
]
