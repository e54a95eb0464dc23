"""The run protocol of the PhysioNet EEG Motor Movement/Imagery Dataset (EEGMMIDB, BCI2000).

Every subject has 14 runs of about 125 s. Runs 1 and 2 are one-minute baselines (eyes open,
eyes closed); runs 3-14 repeat four tasks three times each. In every task run the annotation
``T0`` marks rest and ``T1``/``T2`` the two classes of that run's task:

======================  ==========  ==========  ==========
task                     runs        T1          T2
======================  ==========  ==========  ==========
executed left/right      3, 7, 11    left fist   right fist
imagined left/right      4, 8, 12    left fist   right fist
executed fists/feet      5, 9, 13    both fists  both feet
imagined fists/feet      6, 10, 14   both fists  both feet
======================  ==========  ==========  ==========

(physionet.org/content/eegmmidb/1.0.0, "Experimental Protocol".) The recordings were made with
the BCI2000 system at the Wadsworth Center, New York (USA): the mains frequency is 60 Hz.
"""

from __future__ import annotations

from typing import NamedTuple

from humanlike.exceptions import InvalidInputError

__all__ = [
    "RunTask",
    "RUN_TASKS",
    "EXECUTED_LEFT_RIGHT",
    "IMAGINED_LEFT_RIGHT",
    "SFREQ",
    "MAINS_HZ",
    "SUBJECT_RANGE",
    "CHANNELS",
    "run_task",
]

SFREQ = 160.0
"""Sampling rate of every EEGMMIDB recording [Hz]."""

MAINS_HZ = 60.0
"""Mains frequency where the data were recorded (New York, USA) [Hz]: the notch goes here."""

SUBJECT_RANGE = (0, 999)
"""Subject numbers the file names ``S###R##.edf`` can hold (EEGMMIDB has 1-109)."""

CHANNELS = (
    "Fc5.", "Fc3.", "Fc1.", "Fcz.", "Fc2.", "Fc4.", "Fc6.", "C5..", "C3..", "C1..", "Cz..",
    "C2..", "C4..", "C6..", "Cp5.", "Cp3.", "Cp1.", "Cpz.", "Cp2.", "Cp4.", "Cp6.", "Fp1.",
    "Fpz.", "Fp2.", "Af7.", "Af3.", "Afz.", "Af4.", "Af8.", "F7..", "F5..", "F3..", "F1..",
    "Fz..", "F2..", "F4..", "F6..", "F8..", "Ft7.", "Ft8.", "T7..", "T8..", "T9..", "T10.",
    "Tp7.", "Tp8.", "P7..", "P5..", "P3..", "P1..", "Pz..", "P2..", "P4..", "P6..", "P8..",
    "Po7.", "Po3.", "Poz.", "Po4.", "Po8.", "O1..", "Oz..", "O2..", "Iz..",
)  # fmt: skip
"""The 64 EEG channels of EEGMMIDB in file order (10-10 names, padded with dots to 4 chars)."""


class RunTask(NamedTuple):
    """The task of one run: its name, whether it was imagined, and the classes of T1 and T2."""

    name: str
    imagined: bool
    classes: tuple[str, str]  # (class of T1, class of T2)


EXECUTED_LEFT_RIGHT = (3, 7, 11)
"""Runs of executed left/right fist movement."""

IMAGINED_LEFT_RIGHT = (4, 8, 12)
"""Runs of imagined left/right fist movement (the task of the paper, seeds/003)."""

RUN_TASKS: dict[int, RunTask] = {}
for _runs, _task in (
    (EXECUTED_LEFT_RIGHT, RunTask("executed_left_right", False, ("left", "right"))),
    (IMAGINED_LEFT_RIGHT, RunTask("imagined_left_right", True, ("left", "right"))),
    ((5, 9, 13), RunTask("executed_fists_feet", False, ("fists", "feet"))),
    ((6, 10, 14), RunTask("imagined_fists_feet", True, ("fists", "feet"))),
):
    for _r in _runs:
        RUN_TASKS[_r] = _task


def run_task(run: int) -> RunTask:
    """The task of run ``run`` (3-14).

    Raises:
        InvalidInputError: ``run`` is not a task run (1 and 2 are baselines without classes).
    """
    if isinstance(run, bool) or not isinstance(run, int) or run not in RUN_TASKS:
        raise InvalidInputError(
            f"Expected an EEGMMIDB task run 3-14 (1 and 2 are baselines without classes), "
            f"got {run!r}"
        )
    return RUN_TASKS[run]
