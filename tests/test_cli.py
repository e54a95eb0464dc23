import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from humanlike.cli import main


def test_robots_lists_the_known_robots():
    result = CliRunner().invoke(main, ["robots"])
    assert result.exit_code == 0, result.output
    for name in ("kuka_lwr4", "human_right_arm", "human_left_arm"):
        assert name in result.output


def test_robots_json():
    result = CliRunner().invoke(main, ["robots", "--json"])
    infos = json.loads(result.output)
    by_name = {i["name"]: i for i in infos}
    assert by_name["kuka_lwr4"]["dof"] == 7
    assert by_name["human_left_arm"]["dof"] == 7


def test_console_script_entry_point_runs():
    out = subprocess.run(
        [sys.executable, "-m", "humanlike.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "robots" in out.stdout


# ------------------------------------------------------------------ recording options
# Two copies of one short position-only recording: in its world frame (z up) and in a frame
# turned +90 deg about x, where gravity points along +y. x (the subject's forward) is the same.
N_ROWS = 300
ROT_X = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@pytest.fixture(scope="module")
def arm_csvs(tmp_path_factory):
    from humanlike.datasets import Demonstration, generate_demonstration, write_arm_csv

    d = generate_demonstration("pour", seed=3, n_samples=N_ROWS)
    folder = tmp_path_factory.mktemp("arm_csv")

    def copy(R, name):
        demo = Demonstration(
            t=d.t, shoulder=d.shoulder @ R.T, elbow=d.elbow @ R.T, wrist=d.wrist @ R.T, name=name
        )
        return write_arm_csv(demo, folder / f"{name}.csv")

    np.testing.assert_allclose(ROT_X @ [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], atol=1e-15)
    return {"world": copy(np.eye(3), "world"), "turned": copy(ROT_X, "turned")}


def _fit(tmp_path, name, *args):
    import humanlike

    out = tmp_path / f"{name}.safetensors"
    # every frame (no 5 Hz thinning), so that sample counts are the file's rows
    result = CliRunner().invoke(
        main, ["fit", "--epochs", "2", "--set", "train_rate_hz=none", "--out", str(out), *args]
    )
    assert result.exit_code == 0, result.output
    return humanlike.load_swivel(out), result.output


def test_fit_data_trains_on_the_given_file(tmp_path, arm_csvs):
    model, output = _fit(tmp_path, "world", "--data", str(arm_csvs["world"]))
    # the embedded synthetic default is 5 recordings of 2000-2400 samples with orientations
    assert model.train_info_["n_train"] == N_ROWS
    assert f"{N_ROWS} samples" in output
    assert model.n_features_ == 3  # the file has no hand orientation: position-only inputs


def test_fit_down_is_the_gravity_of_the_files_frame(tmp_path, arm_csvs):
    """The turned file with its own gravity gives the world file's inputs and labels; read with
    the world's gravity, it does not.
    """
    world, _ = _fit(tmp_path, "world", "--data", str(arm_csvs["world"]), "--down", "0,0,-1")
    turned = str(arm_csvs["turned"])
    right, _ = _fit(tmp_path, "right", "--data", turned, "--down", "0,1,0")
    wrong, _ = _fit(tmp_path, "wrong", "--data", turned, "--down", "0,0,-1")
    # the inputs (Eq. 1, gravity-aligned shoulder frame) and the psi labels match
    np.testing.assert_allclose(right.x_mean_, world.x_mean_, atol=1e-6)
    np.testing.assert_allclose(right.x_std_, world.x_std_, atol=1e-6)
    assert right.psi_center_ == pytest.approx(world.psi_center_, abs=1e-6)
    # gravity along -z of the turned frame is the world's -y: other inputs, other psi
    assert np.max(np.abs(wrong.x_mean_ - world.x_mean_)) > 0.05
    assert abs(wrong.psi_center_ - world.psi_center_) > 0.5


def _compare(tmp_path, name, *args):
    out = tmp_path / name
    result = CliRunner().invoke(
        main,
        ["compare", "--quick", "--models", "ffnn", "--runs", "1", "--folds", "2", "--jobs", "1"]
        + ["--no-progress", "--out", str(out), *args],
    )
    assert result.exit_code == 0, result.output
    return json.loads((out / "results.json").read_text())


def test_compare_data_and_down(tmp_path, arm_csvs):
    world = _compare(tmp_path, "world", "--data", str(arm_csvs["world"]))
    turned = _compare(tmp_path, "turned", "--data", str(arm_csvs["turned"]), "--down", "0,1,0")
    for res, stem in ((world, "world"), (turned, "turned")):
        assert res["synthetic"] is False and res["n_samples"] == N_ROWS
        assert res["fold_names"] == [f"{stem}[1/2]", f"{stem}[2/2]"]
    # the training-mean floor depends on the psi labels only: the same psi in both frames
    np.testing.assert_allclose(
        turned["baseline_mean"]["folds"], world["baseline_mean"]["folds"], atol=1e-9
    )


# ------------------------------------------------------------------ simulate
def _simulate(tmp_path, name, *args) -> tuple[dict, Path]:
    out = tmp_path / name
    result = CliRunner().invoke(main, ["simulate", "--out", str(out), *args])
    assert result.exit_code == 0, result.output
    return json.loads((out / "metrics.json").read_text()), out


def test_simulate_html_writes_the_animation(tmp_path, monkeypatch):
    monkeypatch.delenv("HUMANLIKE_NO_VIEWER", raising=False)
    metrics, out = _simulate(tmp_path, "html", "--scenario", "nullspace", "--duration", "0.3")
    assert not (out / "animation.html").exists() and "animation_html" not in metrics
    metrics, out = _simulate(
        tmp_path, "html", "--scenario", "nullspace", "--duration", "0.3", "--html"
    )
    page = out / "animation.html"
    assert metrics["animation_html"] == str(page)
    html = page.read_text()
    assert html.lstrip().lower().startswith("<!doctype html")
    assert "animation" in html


@pytest.fixture(scope="module")
def short_recording(tmp_path_factory):
    """20 samples (0.63 s at 30 Hz) of the embedded 'reach' demonstration, with orientations."""
    from humanlike.datasets import generate_demonstration, write_arm_csv

    d = generate_demonstration("reach", seed=0, n_samples=20)
    return write_arm_csv(d, tmp_path_factory.mktemp("teleop") / "reach20.csv"), d


def test_simulate_teleop_data_plays_the_file(tmp_path, short_recording):
    path, demo = short_recording
    metrics, _ = _simulate(
        tmp_path, "teleop", "--scenario", "teleop", "--duration", "2", "--teleop-data", str(path)
    )
    assert metrics["demonstration"] == str(path)
    # the run needs 1.05 s of recording (0.7 x (2 s - half the 1 s ramp)); this one lasts 0.63 s,
    # the embedded 'pour' minutes
    assert metrics["recording_played_s"] == pytest.approx(float(demo.t[-1] - demo.t[0]))
    assert metrics["nan_count"] == 0


HUMAN_ASSEMBLY = (
    Path(__file__).resolve().parents[2]
    / "shared"
    / "data"
    / "human_assembly"
    / "Task1_Human1_trial1.txt"
)


@pytest.mark.skipif(not HUMAN_ASSEMBLY.is_file(), reason=f"{HUMAN_ASSEMBLY} not present")
def test_simulate_refuses_the_6d_human_model_on_a_position_only_recording(tmp_path):
    res = CliRunner().invoke(
        main,
        ["simulate", "--scenario", "teleop", "--duration", "0.5", "--teleop-data",
         str(HUMAN_ASSEMBLY), "--out", str(tmp_path / "r")],
    )  # fmt: skip
    assert res.exit_code != 0
    assert "Expected a recording with hand orientations for the 6-D swivel model 'human'" in (
        res.output
    )
    assert "--swivel-model recorded" in res.output


@pytest.mark.skipif(not HUMAN_ASSEMBLY.is_file(), reason=f"{HUMAN_ASSEMBLY} not present")
def test_simulate_teleop_data_plays_a_human_assembly_recording(tmp_path):
    common = ["--scenario", "teleop", "--teleop-mount", "shoulder", "--duration", "1"]
    embedded, _ = _simulate(tmp_path, "embedded", *common)
    # position only: the recording's own psi as psi_hat (the 6-D human model is refused, below)
    played, _ = _simulate(
        tmp_path,
        "played",
        *common,
        "--swivel-model",
        "recorded",
        "--teleop-data",
        str(HUMAN_ASSEMBLY),
    )
    assert embedded["demonstration"] == "pour"
    assert played["demonstration"] == str(HUMAN_ASSEMBLY)
    # a recording is centred where the embedded demonstration is on average: another shift
    shift = np.subtract(played["workspace_offset_m"], embedded["workspace_offset_m"])
    assert np.linalg.norm(shift) > 0.01
    assert played["nan_count"] == 0 and played["joint_limit_violations"] == 0
    # on the shoulder mount the elbow follows the recorded human swivel angle
    assert played["swivel_vs_recorded_rmse_rad"] < 0.05
    assert (
        played["swivel_vs_recorded_rmse_rad"] < played["without_swivel_swivel_vs_recorded_rmse_rad"]
    )
