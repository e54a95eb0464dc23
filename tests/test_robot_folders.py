from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import humanlike

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
FOLDERS = sorted(p for p in ROBOTS.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")))


def test_there_are_robot_folders():
    assert "kuka_lwr4" in [p.name for p in FOLDERS]


@pytest.mark.parametrize("folder", FOLDERS, ids=[p.name for p in FOLDERS])
def test_folder_has_urdf_readme_licence_and_loads(folder):
    assert (folder / "README.md").is_file(), f"{folder.name}: no README.md"
    assert (folder / "LICENSE").is_file(), f"{folder.name}: no LICENSE"
    urdfs = list(folder.glob("*.urdf"))
    if not urdfs:
        # a robot whose URDF ships in an installed package (never copied here): the loader
        # reads it from outside the repository, and the README names the package
        path = humanlike.load_robot(folder.name).urdf_path
        assert path is not None and path.is_file(), f"{folder.name}: no URDF and no source"
        assert "site-packages" in path.parts, f"{folder.name}: {path} is not an installed file"
        assert "example-robot-data" in (folder / "README.md").read_text()
        urdfs = [path]
    # package:// mesh paths of an installed package resolve from the folder above its share
    package_dirs = [str(p.parent) for p in urdfs[0].parents if p.name == "example-robot-data"]
    for urdf in urdfs:
        model, collision, visual = pin.buildModelsFromUrdf(str(urdf), package_dirs)
        data = model.createData()
        q = pin.neutral(model)
        v = np.zeros(model.nv)
        # one forward-dynamics step must work and give finite accelerations
        a = pin.aba(model, data, q, v, np.zeros(model.nv))
        assert np.all(np.isfinite(a))
        assert len(visual.geometryObjects) > 0
    robot = humanlike.load_robot(folder.name)
    assert robot.model.nq > 0


def test_lwr4_urdf_is_up_to_date_with_its_generator(tmp_path):
    import runpy
    import shutil

    gen = tmp_path / "generate_urdf.py"
    shutil.copy(ROBOTS / "kuka_lwr4" / "generate_urdf.py", gen)
    runpy.run_path(str(gen), run_name="__main__")
    assert (tmp_path / "kuka_lwr4.urdf").read_text() == (
        ROBOTS / "kuka_lwr4" / "kuka_lwr4.urdf"
    ).read_text()


def test_corrupt_urdf_raises_clear_error(tmp_path):
    from humanlike.exceptions import RobotModelError
    from humanlike.kinematics import load_urdf

    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'><joint")
    with pytest.raises(RobotModelError, match="cannot parse URDF"):
        load_urdf(bad)
    with pytest.raises(RobotModelError, match="not found"):
        load_urdf(tmp_path / "missing.urdf")
