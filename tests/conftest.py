"""Shared fixtures: the default robot and its Pinocchio twin (the test oracle)."""

import pytest

from throwplan.robot import load_robot
from throwplan.robot.pinocchio_model import to_pinocchio


@pytest.fixture(scope="session")
def robot():
    return load_robot("powercube6")


@pytest.fixture(scope="session")
def pin_robot(robot):
    return to_pinocchio(robot)
