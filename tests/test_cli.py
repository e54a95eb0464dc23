import json
import subprocess
import sys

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
