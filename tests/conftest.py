from pathlib import Path

import numpy as np
import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def arm():
    """The LWR4 model (the control tests' robot)."""
    import humanlike

    return humanlike.load_robot("kuka_lwr4")


@pytest.fixture
def q0(arm):
    """A nominal LWR4 configuration: flange z forward at (0.55, 0, 0.5) m, psi = 1.25 rad."""
    import pinocchio as pin

    R = pin.utils.rpyToMatrix(0, np.pi / 2, 0)
    return arm.ik(pin.SE3(R, np.array([0.55, 0.0, 0.5])), 1.25)
