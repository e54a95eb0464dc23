"""The real recordings of ../shared/data: names, sides, mirroring, well-conditioned frames, folds.

Skipped where the folders are absent (a user's machine). Reading all 481 ue_adl files takes
about 2 s; the module reads them once.
"""

from __future__ import annotations

import re
import shutil
import warnings
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest

from humanlike.datasets import (
    DroppedRowsWarning,
    InconsistentRecordingsError,
    MissingGroupKeyError,
    group_folds,
    load_demonstrations,
    write_arm_csv,
)
from humanlike.exceptions import InvalidInputError

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
UE_ADL = SHARED_DATA / "ue_adl"
CMU = SHARED_DATA / "cmu_mocap"
ASSEMBLY = SHARED_DATA / "human_assembly"
needs_ue_adl = pytest.mark.skipif(
    not UE_ADL.is_dir(), reason=f"real ue_adl recordings not found at {UE_ADL}"
)
needs_cmu = pytest.mark.skipif(
    not CMU.is_dir(), reason=f"real cmu_mocap recordings not found at {CMU}"
)
needs_assembly = pytest.mark.skipif(
    not ASSEMBLY.is_dir(), reason=f"real human_assembly recordings not found at {ASSEMBLY}"
)

TASKS = ["combing_hair", "drinking", "forward_reach", "reach_across"]


@pytest.fixture(scope="module")
def ue():
    if not UE_ADL.is_dir():
        pytest.skip(f"real ue_adl recordings not found at {UE_ADL}")
    return load_demonstrations(UE_ADL)


def _circ_mean(a):
    return float(np.angle(np.mean(np.exp(1j * np.asarray(a)))))


@needs_ue_adl
def test_ue_adl_names_sides_and_repetitions(ue):
    assert len(ue) == 481
    assert Counter(d.side for d in ue) == {"right": 240, "left": 241}
    assert sorted({d.subject for d in ue}) == [f"ADL{i:03d}" for i in range(1, 13)]
    assert sorted({d.task for d in ue}) == TASKS
    for d in ue:
        # the side comes from the file name and matches the folder
        assert d.side == ("left" if d.name.endswith("_L") else "right")
        assert d.source.split("/")[-2] == d.side
        assert d.meta["name_pattern"] == "ue_adl" and d.has_orientation
        assert d.repetition == int(d.meta["name_fields"]["rep"])
    # 5 repetitions of each task by each person and arm; one left drinking task done 6 times
    reps = Counter((d.subject, d.task, d.side) for d in ue)
    assert set(reps.values()) == {5, 6}
    assert [k for k, v in reps.items() if v == 6] == [("ADL008", "drinking", "left")]


@needs_ue_adl
def test_ue_adl_side_selects_the_subfolder():
    one = UE_ADL / "left" / "ADL001_AL1_L.csv"
    assert load_demonstrations(one)[0].side == "left"
    with pytest.raises(InvalidInputError, match=r"whose name says left .*pass side='left'"):
        load_demonstrations(one, side="right")
    with pytest.raises(InvalidInputError, match=r"^Expected right-arm recordings in .*left, got"):
        load_demonstrations(UE_ADL / "left", side="right")


@needs_ue_adl
def test_left_arms_mirror_onto_the_right_arm_of_the_same_person(ue):
    """Per person and task, the mirrored left psi is the right arm's psi, within a few degrees."""
    means: dict[str, dict[tuple[str, str], list[np.ndarray]]] = {
        "right": defaultdict(list),
        "left": defaultdict(list),
    }
    raw_left = []
    for d in ue:
        m = d.well_conditioned()
        means[d.side][(d.subject, d.task)].append(d.target_psi()[m])
        if d.side == "left":
            raw_left.append(_circ_mean(d.psi()[m]))
    diff = {
        k: np.angle(
            np.exp(
                1j
                * (
                    _circ_mean(np.concatenate(means["left"][k]))
                    - _circ_mean(np.concatenate(means["right"][k]))
                )
            )
        )
        for k in means["right"]
    }
    assert len(diff) == 48
    d = np.array(list(diff.values()))
    # measured: median |left - right| 7.0 deg, largest 21 deg, mean -0.6 deg
    assert np.median(np.abs(d)) < np.deg2rad(12)
    assert np.max(np.abs(d)) < np.deg2rad(30)
    assert abs(np.mean(d)) < np.deg2rad(3)
    # without the mirroring the left elbow would be on the other side (raw psi about +31 deg)
    assert np.mean(raw_left) > np.deg2rad(20)
    right_all = _circ_mean(np.concatenate([np.concatenate(v) for v in means["right"].values()]))
    assert np.deg2rad(-40) < right_all < np.deg2rad(-20)


@needs_ue_adl
def test_ue_adl_well_conditioned_frames_per_task(ue):
    scored: Counter[tuple[str, str]] = Counter()
    total: Counter[tuple[str, str]] = Counter()
    for d in ue:
        scored[(d.side, d.task)] += int(d.well_conditioned().sum())
        total[(d.side, d.task)] += len(d)
    frac = {k: scored[k] / total[k] for k in total}
    # reaching keeps the elbow off the line and the line off vertical; combing does not
    assert frac[("right", "forward_reach")] == 1.0 and frac[("right", "reach_across")] == 1.0
    for side in ("right", "left"):
        assert 0.7 < frac[(side, "combing_hair")] < 0.9
        assert min(frac[(side, t)] for t in TASKS if t != "combing_hair") > 0.95
    assert sum(total.values()) == 262696


@needs_ue_adl
def test_ue_adl_leave_one_subject_and_task_out(ue):
    folds = group_folds(ue, "subject")
    assert [f.name for f in folds] == [f"ADL{i:03d}" for i in range(1, 13)]
    for f in folds:
        assert {ue[i].subject for i in f.test} == {f.name}
        assert f.name not in {ue[i].subject for i in f.train}
        assert sorted(f.train + f.test) == list(range(len(ue)))
    assert [len(f.test) for f in folds] == [40] * 7 + [41] + [40] * 4
    folds = group_folds(ue, "subject", k=4)
    assert folds[0].name == "ADL001+ADL005+ADL009" and len(folds[0].test) == 120
    folds = group_folds(ue, "task")
    assert [f.name for f in folds] == TASKS
    assert sum(len(f.test) for f in folds) == 481


@needs_ue_adl
def test_ue_adl_file_in_millimetres_is_named(tmp_path, ue):
    for d in ue[:3]:
        shutil.copy(d.source, tmp_path)
    mm = ue[3]
    write_arm_csv(
        type(mm)(
            t=mm.t,
            shoulder=1000 * mm.shoulder,
            elbow=1000 * mm.elbow,
            wrist=1000 * mm.wrist,
            hand_quat=mm.hand_quat,
            side=mm.side,
        ),
        tmp_path / mm.source_name,
    )
    with pytest.raises(
        InconsistentRecordingsError,
        match=rf"got {re.escape(mm.source_name)} \([\d.]+ m, x1e\+03\) \(about x1000: "
        r"millimetres\?\)$",
    ):
        load_demonstrations(tmp_path)


@needs_cmu
def test_cmu_mocap_subjects_without_tasks():
    demos = load_demonstrations(CMU)
    assert len(demos) == 28 and sum(len(d) for d in demos) == 77754
    assert sorted({d.subject for d in demos}) == ["01", "02", "03"]
    assert all(d.side == "right" and d.task == "" for d in demos)
    assert demos[0].meta["name_fields"]["trial"] == "01"
    assert [f.name for f in group_folds(demos, "subject")] == ["01", "02", "03"]
    with pytest.raises(MissingGroupKeyError, match=r"got none on 28 of 28: 01_01_R.csv, 01_02_R"):
        group_folds(demos, "task")
    # walking hangs the arm along gravity: many frames are ill-conditioned
    frac = sum(int(d.well_conditioned().sum()) for d in demos) / 77754
    assert 0.5 < frac < 0.8


@needs_assembly
@needs_ue_adl
def test_human_assembly_names_and_mixing_with_another_frame(ue):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DroppedRowsWarning)
        ha = load_demonstrations(ASSEMBLY)
    assert [(d.task, d.subject, d.repetition) for d in ha[:3]] == [
        ("Task1", "Human1", 1),
        ("Task1", "Human1", 2),
        ("Task1", "Human2", 1),
    ]
    assert [f.name for f in group_folds(ha, "task")] == [f"Task{i}" for i in range(1, 6)]
    # camera frame (down = +y) and z-up files read in one call: refused, both frames named
    with (
        warnings.catch_warnings(),
        pytest.raises(
            InconsistentRecordingsError,
            match=r"got 2: down = \(0, 0, -1\) for 2 \(ADL001_AL1_L.csv, ADL001_AL2_L.csv\); "
            r"down = \(0, 1, 0\) for 1 \(Task1_Human1_trial1.txt\)",
        ),
    ):
        load_demonstrations([ue[0].source, ue[1].source, ASSEMBLY / "Task1_Human1_trial1.txt"])
    # as objects, each with its own frame, they combine
    assert len(load_demonstrations(ue[:2] + ha[:1])) == 3
