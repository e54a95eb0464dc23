"""Demonstrations of human arm motion: the ``Demonstration`` type, readers, synthetic default data.

* :class:`Demonstration` - one recording (time, shoulder/elbow/wrist centres, optional hand
  orientation), with :meth:`~Demonstration.psi` and :meth:`~Demonstration.features`;
* readers - :func:`read_arm_csv` (our format), :func:`read_kinect_csv` (Kinect v2 skeleton),
  :func:`read_human_assembly` (RealSense + OpenPose recordings), :func:`load_demonstrations`
  (any of them, detected);
* :func:`default_demonstrations` - the embedded SYNTHETIC data of five everyday tasks;
* :func:`split_segments` - K contiguous segments of one recording (leave-one-segment-out).
"""

from humanlike.datasets.demonstration import Demonstration, split_segments
from humanlike.datasets.features import (
    NEUTRAL_HAND,
    REFERENCE_ARM_LENGTH,
    mirror_pose,
    pose_features,
    shoulder_frame,
)
from humanlike.datasets.readers import (
    ARM_CSV_COLUMNS,
    ARM_CSV_QUAT_COLUMNS,
    DroppedRowsWarning,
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
    "NEUTRAL_HAND",
    "REFERENCE_ARM_LENGTH",
    "TASKS",
    "Demonstration",
    "DroppedRowsWarning",
    "SubjectParams",
    "default_demonstrations",
    "generate_demonstration",
    "load_demonstrations",
    "mirror_pose",
    "parse_vector",
    "pose_features",
    "read_arm_csv",
    "read_human_assembly",
    "read_kinect_csv",
    "shoulder_frame",
    "split_segments",
    "write_arm_csv",
]
