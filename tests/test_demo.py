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
