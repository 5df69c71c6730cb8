"""Shared pieces of the controller tests: the robot and a linear spring surface."""

from __future__ import annotations

import pytest

from palpate.config import load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot("stiff-flop")
