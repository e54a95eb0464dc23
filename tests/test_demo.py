import json

import pytest
from click.testing import CliRunner

from humanlike.cli import main


@pytest.mark.slow
def test_demo_writes_the_report(tmp_path):
    out = tmp_path / "report"
    result = CliRunner().invoke(main, ["demo", "--out", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    text = (out / "README.md").read_text()
    for heading in ("Swivel-angle models", "Control on the LWR4"):
        assert heading in text
    results = json.loads((out / "swivel" / "results.json").read_text())
    for name in results["models"]:
        assert f"| {name} | {results[name]['rmse_mean']:.4f}" in text
    for scenario in ("nullspace", "impedance", "teleop", "teleop_shoulder"):
        metrics = json.loads((out / "control" / scenario / "metrics.json").read_text())
        assert metrics["nan_count"] == 0
    assert (out / "swivel_dcnn.safetensors").is_file()


def test_the_report_names_the_fitted_dcnn(tmp_path):
    # the demo saved swivel_dcnn.safetensors without a word about it in its report
    from humanlike.demo import _report
    from humanlike.learning.swivel_model import load_swivel

    model = load_swivel("human")
    text = _report({"models": []}, {}, tmp_path, False, False, 1.0, model)
    assert (
        f"A {model.kind.upper()} ({model.n_features_}-D input) fitted on all five default "
        "trajectories is saved as [swivel_dcnn.safetensors](swivel_dcnn.safetensors). Nothing "
        "in this report uses it (the control runs below take the shipped human model); to "
        "drive teleop with it: `humanlike simulate --scenario teleop --swivel-model "
        f"{tmp_path / 'swivel_dcnn.safetensors'} --out DIR`."
    ) in text
