"""Demonstrations of human arm motion: the ``Demonstration`` type, readers, checks, folds.

* :class:`Demonstration` - one recording (time, shoulder/elbow/wrist centres, optional hand
  orientation; subject, task, repetition, side), with :meth:`~Demonstration.psi`,
  :meth:`~Demonstration.features` and :meth:`~Demonstration.well_conditioned`;
* readers - :func:`read_arm_csv` (our format), :func:`read_kinect_csv` (Kinect v2 skeleton),
  :func:`read_human_assembly` (RealSense + OpenPose recordings), :func:`load_demonstrations`
  (files, folders with subfolders, any of the formats, detected);
* names (:mod:`~humanlike.datasets.naming`) - subject, task, repetition and side parsed from the
  file names: built-in :data:`NAME_PATTERNS` for the ue_adl (``ADL001_FR1_R``), cmu_mocap
  (``01_02_R``) and human_assembly (``Task1_Human1_trial1``) recordings, or ``name_pattern=``;
* checks - :func:`well_conditioned_frames` (the frames on which psi is worth scoring: elbow
  >= 3 cm off the shoulder-wrist line, that line >= 18 deg from vertical) and
  :func:`check_consistent` (one frame and one length unit per set, called by
  :func:`load_demonstrations`);
* folds - :func:`group_folds`, leave-one-group-out by trajectory, subject or task;
* :func:`default_demonstrations` - the embedded SYNTHETIC data of five everyday tasks;
* :class:`ComfortPrior` (:mod:`~humanlike.datasets.prior`) - the generator's comfort law as a
  prior of the swivel angle, fitted to recordings by inverse optimisation; :func:`load_prior`;
* :func:`split_segments` - K contiguous segments of one recording (leave-one-segment-out).

The real recordings (ue_adl, cmu_mocap, human_assembly) are not shipped; see the data README of
the project's ``shared/data`` folder.
"""

from humanlike.datasets.checks import (
    ARM_LENGTH_RANGE,
    MAX_DOWN_ANGLE,
    MAX_LENGTH_RATIO,
    check_consistent,
)
from humanlike.datasets.conditioning import (
    MIN_AXIS_ANGLE,
    MIN_ELBOW_OFFSET,
    well_conditioned_frames,
)
from humanlike.datasets.demonstration import Demonstration, split_segments
from humanlike.datasets.exceptions import InconsistentRecordingsError, MissingGroupKeyError
from humanlike.datasets.features import (
    NEUTRAL_HAND,
    REFERENCE_ARM_LENGTH,
    mirror_pose,
    pose_features,
    shoulder_frame,
)
from humanlike.datasets.folds import GROUP_KEYS, Fold, group_folds
from humanlike.datasets.naming import NAME_PATTERNS, NamePattern, ParsedName, parse_name
from humanlike.datasets.prior import ComfortPrior, load_prior
from humanlike.datasets.readers import (
    ARM_CSV_COLUMNS,
    ARM_CSV_QUAT_COLUMNS,
    ArmCsvHeaderWarning,
    DroppedRowsWarning,
    TooManyDropoutsError,
    load_demonstrations,
    parse_vector,
    read_arm_csv,
    read_human_assembly,
    read_kinect_csv,
    write_arm_csv,
)
from humanlike.datasets.synthetic import (
    TASKS,
    SubjectParams,
    default_demonstrations,
    generate_demonstration,
)

__all__ = [
    "ARM_CSV_COLUMNS",
    "ARM_CSV_QUAT_COLUMNS",
    "ARM_LENGTH_RANGE",
    "GROUP_KEYS",
    "MAX_DOWN_ANGLE",
    "MAX_LENGTH_RATIO",
    "MIN_AXIS_ANGLE",
    "MIN_ELBOW_OFFSET",
    "NAME_PATTERNS",
    "NEUTRAL_HAND",
    "REFERENCE_ARM_LENGTH",
    "TASKS",
    "ArmCsvHeaderWarning",
    "ComfortPrior",
    "Demonstration",
    "DroppedRowsWarning",
    "Fold",
    "InconsistentRecordingsError",
    "MissingGroupKeyError",
    "NamePattern",
    "ParsedName",
    "SubjectParams",
    "TooManyDropoutsError",
    "check_consistent",
    "default_demonstrations",
    "generate_demonstration",
    "group_folds",
    "load_demonstrations",
    "load_prior",
    "mirror_pose",
    "parse_name",
    "parse_vector",
    "pose_features",
    "read_arm_csv",
    "read_human_assembly",
    "read_kinect_csv",
    "shoulder_frame",
    "split_segments",
    "well_conditioned_frames",
    "write_arm_csv",
]
