"""Shared fixtures of the twin's tests: the robot and small phantoms (short runs)."""

import pytest
from simtest_util import modified

from palpate.config import load_robot
from palpate.sim.phantom import load_phantom


@pytest.fixture(scope="session")
def robot():
    return load_robot("stiff-flop")


@pytest.fixture(scope="session")
def phantom():
    return load_phantom()


@pytest.fixture(scope="session")
def short_phantom(phantom):
    """3 s runs on flat tissue (no nodule, no bump): approach, contact and settling."""
    return modified(phantom, setup__duration=3.0, nodule__enabled=False, surface__bumps=[])
