"""The comfort prior: the generator's law on a recording, its compiled pose path, its inverse
optimisation, its files and its inputs; on the real ue_adl recordings where they are present."""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from humanlike.datasets import (
    REFERENCE_ARM_LENGTH,
    ComfortPrior,
    Demonstration,
    SubjectParams,
    generate_demonstration,
    group_folds,
    load_demonstrations,
    load_prior,
)
from humanlike.datasets.features import MIRROR, rotation_to_quat, rotvec_to_rotation
from humanlike.datasets.prior import (
    HAND_CHOSEN,
    PRIOR_FORMAT,
    REFERENCE_LENGTHS,
    WEIGHT_NAMES,
    _pose_psi,
)
from humanlike.datasets.synthetic import elbow_law
from humanlike.exceptions import DegenerateGeometryError, InvalidInputError, ModelFileError

UE_ADL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"

# a law unlike the start of the fits (HAND_CHOSEN) and unlike the calibrated defaults
TRUTH = SubjectParams(
    w_wrist=0.8, w_pronation=0.3, w_torso=1.0, w_back=0.5, phi0=-0.6, psi_offset=-0.2, w_smooth=0.0
)


def _wrapped(a):
    return np.abs(np.angle(np.exp(1j * np.asarray(a))))


def _elbow_at(P, psi, L1, L2):
    """Elbow centres at swivel angle psi on the circle of wrist P (shoulder frame, down -z)."""
    d = np.linalg.norm(P, axis=1)
    u = P / d[:, None]
    al = (L1**2 - L2**2 + d**2) / (2 * d)
    r = np.sqrt(L1**2 - al**2)
    e1 = np.array([0.0, 0.0, -1.0]) + u[:, 2:3] * u
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(u, e1)
    return al[:, None] * u + r[:, None] * (np.cos(psi)[:, None] * e1 + np.sin(psi)[:, None] * e2)


def _law_demo(task, sp, n=300, seed=3):
    """A noise-free recording whose elbow is exactly where ``elbow_law(sp)`` puts it (no IK)."""
    d = generate_demonstration(task, seed, n_samples=n, subject=sp, noise=False)
    P, R = d.hand_pose_in_shoulder_frame()
    psi, _ = elbow_law(P, -R[:, :, 1], R[:, :, 0], sp)
    E = _elbow_at(P, psi, sp.upper_arm, sp.forearm)
    out = replace(d, elbow=d.shoulder + E @ d.shoulder_frame().T)
    assert _wrapped(out.psi() - psi).max() < 1e-9  # the test's circle is the library's psi
    return out


def _mirrored(d: Demonstration) -> Demonstration:
    """The same motion by a left arm: the world mirrored through the shoulder's x-z plane."""
    s = d.shoulder[0]
    R = MIRROR @ d.hand_rotations() @ np.diag([1.0, 1.0, -1.0])
    return replace(
        d,
        shoulder=(d.shoulder - s) @ MIRROR + s,
        elbow=(d.elbow - s) @ MIRROR + s,
        wrist=(d.wrist - s) @ MIRROR + s,
        hand_quat=rotation_to_quat(R),
        side="left",
        left=np.array([0.0, 1.0, 0.0]),
    )


@pytest.fixture(scope="module")
def law_demos():
    return [_law_demo(t, TRUTH) for t in ("reach", "pick_place", "pour")]


# ---------------------------------------------------------------- the law
def test_argmin_equals_elbow_law_without_smoothing():
    sp = replace(TRUTH, psi_offset=0.35)
    d = generate_demonstration("wipe", 1, n_samples=300, subject=sp, noise=True)
    P, R = d.hand_pose_in_shoulder_frame()
    sp_d = replace(sp, upper_arm=d.arm_lengths()[0], forearm=d.arm_lengths()[1])
    law, _ = elbow_law(P, -R[:, :, 1], R[:, :, 0], sp_d)
    prior = ComfortPrior.from_subject(sp)
    assert _wrapped(prior.predict_demo(d) - law).max() < 1e-5
    # a left arm: the mirrored motion gets the mirrored (negated) geometric psi
    left = _mirrored(d)
    np.testing.assert_allclose(left.psi(), -d.psi(), atol=1e-9)
    assert _wrapped(prior.predict_demo(left) + law).max() < 1e-5
    np.testing.assert_array_equal(prior.predict_target(left), -prior.predict_demo(left))
    np.testing.assert_array_equal(prior.predict_target(d), prior.predict_demo(d))
    # model features: with the subject's lengths, predict(X) is predict_demo of the right arm
    X = d.features()
    np.testing.assert_allclose(prior.predict(X, lengths=d.arm_lengths()), law, atol=1e-5)
    np.testing.assert_allclose(
        prior.predict(left.features(), lengths=d.arm_lengths()), law, atol=1e-5
    )
    one = prior.predict(X[7], lengths=d.arm_lengths())
    assert isinstance(one, float) and abs(one - law[7]) < 1e-5


def test_defaults_are_the_generators_calibrated_subject():
    assert ComfortPrior() == ComfortPrior.from_subject(SubjectParams())
    assert ComfortPrior.hand_chosen().weights() == HAND_CHOSEN
    assert ComfortPrior().psi_offset < -0.3  # real people turn the elbow out
    assert math.isclose(sum(REFERENCE_LENGTHS), REFERENCE_ARM_LENGTH)
    from humanlike.kinematics.human_arm import DEFAULT_FOREARM, DEFAULT_UPPER_ARM

    assert REFERENCE_LENGTHS == (DEFAULT_UPPER_ARM, DEFAULT_FOREARM)


def test_pose_kernel_matches_numpy_batch_and_its_plain_python_source():
    rng = np.random.default_rng(4)
    n = 300
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    # reachable, and a few beyond reach or inside |L1 - L2| (clamped by both paths)
    P = dirs * rng.uniform(0.0, 0.62, n)[:, None]
    P[:3] = [[0.0, 0.0, -0.4], [0.0, 0.0, 0.3], [0.1, 0.0, 0.0]]  # vertical arms: other reference
    R = rotvec_to_rotation(rng.normal(scale=1.5, size=(n, 3)))
    L = (0.29, 0.26)
    prior = ComfortPrior(
        w_wrist=0.9, w_pronation=0.4, w_torso=2.0, w_back=1.5, phi0=-0.4, psi_offset=0.3
    )
    batch = prior._predict_batch(P, R, np.full(n, L[0]), np.full(n, L[1]))
    one = np.array([prior.predict_pose(P[i], R[i], lengths=L) for i in range(n)])
    np.testing.assert_allclose(one, batch, atol=1e-9)
    py = np.array([_pose_psi.py_func(P[i], R[i], L[0], L[1], prior.as_array()) for i in range(n)])
    np.testing.assert_allclose(py, one, atol=1e-12)
    # a left pose: mirrored in, negated out
    Rl = MIRROR @ R[5] @ np.diag([1.0, 1.0, -1.0])
    assert prior.predict_pose(P[5] @ MIRROR, Rl, side="left", lengths=L) == pytest.approx(-one[5])


# ---------------------------------------------------------------- inverse optimisation
def test_fit_recovers_the_weights_that_generated_the_data(law_demos):
    start = ComfortPrior.hand_chosen()
    fit = start.fit(law_demos, max_frames=500)
    again = start.fit(law_demos, max_frames=500)
    assert fit == again and fit.fit_info["rmse_train"] == again.fit_info["rmse_train"]
    truth = ComfortPrior.from_subject(TRUTH)
    for name in ("w_wrist", "w_pronation", "w_torso"):
        assert getattr(fit, name) == pytest.approx(getattr(truth, name), rel=0.02), name
    assert abs(fit.phi0 - truth.phi0) < 0.01 and abs(fit.psi_offset - truth.psi_offset) < 0.002
    assert fit.rmse(law_demos) < 0.002 and fit.fit_info["rmse_train"] < 0.002
    # the elbow is hardly ever behind the back in these tasks: w_back is barely identified
    # (the weight decay leaves it where it matters least), and the truth's value would move no
    # prediction by more than 1e-3 rad
    for d in law_demos:
        moved = replace(fit, w_back=truth.w_back).predict_demo(d) - fit.predict_demo(d)
        assert _wrapped(moved).max() < 1e-3
    info = fit.fit_info
    assert info["n_recordings"] == 3 and info["n_frames"] <= 500 and info["frames_step"] >= 1
    assert len(info["starts"]) == 2 and info["evaluations"] > 50
    json.dumps(info)


def test_fit_options_and_progress(law_demos, capsys):
    fit = ComfortPrior.hand_chosen().fit(
        law_demos[:1], frames_step=7, n_random_starts=0, maxiter=20, progress=True
    )
    assert fit.fit_info["frames_step"] == 7 and len(fit.fit_info["starts"]) == 1
    assert fit.fit_info["starts"][0]["iterations"] <= 20
    assert "fit prior" in capsys.readouterr().err


# ---------------------------------------------------------------- files
def test_dict_and_file_round_trip(tmp_path, law_demos):
    fit = ComfortPrior.hand_chosen().fit(law_demos[:1], maxiter=30, n_random_starts=0)
    d = fit.to_dict()
    assert d["format"] == PRIOR_FORMAT and set(d["weights"]) == set(WEIGHT_NAMES)
    back = ComfortPrior.from_dict(json.loads(json.dumps(d)))
    assert back == fit and back.fit_info == fit.fit_info
    p = fit.save(tmp_path / "prior.json")
    loaded = load_prior(p)
    assert loaded == fit and loaded.fit_info == fit.fit_info
    np.testing.assert_array_equal(loaded.predict_demo(law_demos[0]), fit.predict_demo(law_demos[0]))
    assert [f.name for f in tmp_path.iterdir()] == ["prior.json"]  # no temporary left


def test_corrupt_prior_files_are_refused(tmp_path):
    good = ComfortPrior().to_dict()
    p = tmp_path / "p.json"
    with pytest.raises(ModelFileError, match=r"p\.json: no such prior file$"):
        load_prior(p)
    p.write_text(json.dumps(good)[:40])
    with pytest.raises(ModelFileError, match=r"p\.json: corrupt prior file, not JSON \("):
        load_prior(p)
    p.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ModelFileError, match="corrupt prior file, not JSON"):
        load_prior(p)
    cases = [
        ([1, 2], r"expected a JSON object \(dict\), got list$"),
        (
            {**good, "format": "humanlike.swivel"},
            r"expected format 'humanlike.comfort_prior', got 'humanlike.swivel'$",
        ),
        ({**good, "format_version": 9}, r"format version 9, this humanlike reads version 1 \("),
        (
            {**good, "weights": {k: v for k, v in good["weights"].items() if k != "phi0"}},
            r"expected weights \['w_wrist', .*'psi_offset'\], got \['psi_offset', 'w_back'",
        ),
        (
            {**good, "weights": {**good["weights"], "w_torso": -1.0}},
            r"bad weights: Expected w_torso >= 0, got -1\.0$",
        ),
        (
            {**good, "weights": {**good["weights"], "phi0": "x"}},
            r"bad weights: Expected phi0 as a finite number, got 'x'$",
        ),
        ({**good, "fit_info": [1]}, r"expected fit_info as an object, got \[1\]$"),
    ]
    for content, msg in cases:
        p.write_text(json.dumps(content))
        with pytest.raises(ModelFileError, match=msg):
            load_prior(p)
    with pytest.raises(ModelFileError, match=r"^prior: expected a JSON object"):
        ComfortPrior.from_dict("nope")


# ---------------------------------------------------------------- bad input
def test_bad_inputs_say_what_was_expected(law_demos):
    prior = ComfortPrior()
    with pytest.raises(InvalidInputError, match=r"^Expected w_wrist >= 0, got -0\.5$"):
        ComfortPrior(w_wrist=-0.5)
    with pytest.raises(
        InvalidInputError, match=r"^Expected psi_offset as a finite number, got nan$"
    ):
        ComfortPrior(psi_offset=float("nan"))
    with pytest.raises(InvalidInputError, match=r"^Expected a JSON-able fit_info, got one that"):
        ComfortPrior(fit_info={"x": np.zeros(2)})
    with pytest.raises(InvalidInputError, match=r"needs the hand orientation\), got \(4, 3\)$"):
        prior.predict(np.zeros((4, 3)))
    with pytest.raises(InvalidInputError, match=r"^Expected finite inputs x, got NaN/inf$"):
        prior.predict(np.full(6, np.nan))
    with pytest.raises(InvalidInputError, match=r"^Expected position to have shape \(3,\) \[m\]"):
        prior.predict_pose(np.zeros(2), np.eye(3))
    with pytest.raises(InvalidInputError, match=r"^Expected rotation to have shape \(3, 3\)"):
        prior.predict_pose(np.ones(3) * 0.2, np.eye(4))
    with pytest.raises(InvalidInputError, match=r"^Expected side 'right' or 'left', got 'up'$"):
        prior.predict_pose(np.ones(3) * 0.2, np.eye(3), side="up")
    with pytest.raises(InvalidInputError, match=r"^Expected a finite hand pose, got NaN/inf$"):
        prior.predict_pose(np.array([0.2, np.inf, 0.0]), np.eye(3))
    with pytest.raises(DegenerateGeometryError, match=r"^Expected the wrist off the shoulder"):
        prior.predict_pose(np.zeros(3), np.eye(3))
    with pytest.raises(InvalidInputError, match=r"lengths \(upper_arm, forearm\) > 0 and finite"):
        prior.predict_pose(np.ones(3) * 0.2, np.eye(3), lengths=(0.3, -0.2))
    with pytest.raises(InvalidInputError, match=r"^Expected lengths as \(upper_arm, forearm\)"):
        prior.predict(np.zeros(6) + 0.1, lengths=0.5)
    d = law_demos[0]
    pos_only = replace(d, hand_quat=None)
    with pytest.raises(InvalidInputError, match=r"'reach' is position-only$"):
        prior.predict_demo(pos_only)
    with pytest.raises(InvalidInputError, match=r"^Expected at least one Demonstration, got none$"):
        prior.fit([])
    with pytest.raises(InvalidInputError, match=r"^Expected Demonstration items, got ndarray$"):
        prior.fit([np.zeros(3)])
    with pytest.raises(InvalidInputError, match=r"^Expected frames_step as an int >= 1, got 0$"):
        prior.fit([d], frames_step=0)
    with pytest.raises(InvalidInputError, match=r"^Expected weight_decay >= 0 \[rad\], got -1$"):
        prior.fit([d], weight_decay=-1)
    with pytest.raises(
        InvalidInputError, match=r"^Expected well-conditioned frames to fit on, got"
    ):
        prior.fit([_ill_conditioned(d)])


def _ill_conditioned(d: Demonstration) -> Demonstration:
    """The recording with the arm hanging straight down (no frame is well conditioned)."""
    n = len(d)
    S = np.zeros((n, 3))
    W = np.tile([0.0, 0.0, -0.5], (n, 1))
    E = np.tile([0.01, 0.0, -0.28], (n, 1))
    return replace(d, shoulder=S, elbow=E, wrist=W, left=np.array([0.0, 1.0, 0.0]))


# ---------------------------------------------------------------- real people
@pytest.mark.skipif(not UE_ADL.is_dir(), reason=f"real ue_adl recordings not found at {UE_ADL}")
def test_fitted_prior_beats_the_training_mean_on_held_out_people():
    """Leave-one-subject-out over 4 subjects (right arm, repetitions 1 and 3): small fits."""
    files = sorted(
        f for s in (1, 2, 3, 4) for f in (UE_ADL / "right").glob(f"ADL{s:03d}_*[13]_R.csv")
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        demos = load_demonstrations(files)
    assert len(demos) == 32
    sq = {"prior": 0.0, "mean": 0.0}
    n = 0
    for fold in group_folds(demos, "subject"):
        train = [demos[i] for i in fold.train]
        prior = ComfortPrior.hand_chosen().fit(
            train, max_frames=1200, maxiter=150, n_random_starts=0
        )
        ytr = np.concatenate([d.psi()[d.well_conditioned()] for d in train])
        c = float(np.angle(np.mean(np.exp(1j * ytr))))
        for i in fold.test:
            d = demos[i]
            m = d.well_conditioned()
            y = d.psi()[m]
            sq["prior"] += float(np.sum(_wrapped(prior.predict_demo(d)[m] - y) ** 2))
            sq["mean"] += float(np.sum(_wrapped(c - y) ** 2))
            n += int(m.sum())
    rmse = {k: math.sqrt(v / n) for k, v in sq.items()}
    assert rmse["prior"] < 0.9 * rmse["mean"], rmse
