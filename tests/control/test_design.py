"""Designing the tracking feedback of a whole plan."""

import dataclasses

import numpy as np
import pytest

from throwplan.control import UntrackablePlanError, design_tracking
from throwplan.plan import plan_throw


@pytest.fixture(scope="module")
def plan(robot):
    return plan_throw(robot)


@pytest.mark.parametrize("kind", ["continuous", "discrete"])
def test_every_joint_of_the_default_plan_is_designed(plan, kind):
    design = design_tracking(plan, kind=kind)
    assert design.gains.shape == (6, 2) and np.all(design.gains < 0)
    a_min, a_max = design.acceleration_range_rad_s2.T
    v_max = plan.robot.acceleration_command_limit_rad_s2
    for j, joint in enumerate(design.joints):
        assert joint.u_max == pytest.approx(min(v_max[j] - a_max[j], v_max[j] + a_min[j]))
        assert joint.peak_input <= joint.u_max
        assert joint.rate > 0 if kind == "continuous" else 0 < joint.rate < 1


def test_plan_using_the_whole_command_range_is_untrackable(plan):
    # Half of every joint's peak acceleration: each joint is untrackable, the first named.
    limits = np.abs(plan.trajectory.qdd_rad_s2).max(axis=0) * 0.5
    robot = dataclasses.replace(plan.robot, acceleration_command_limit_rad_s2=limits)
    with pytest.raises(UntrackablePlanError, match="joint 1: .*no feedback is left"):
        design_tracking(dataclasses.replace(plan, robot=robot))
