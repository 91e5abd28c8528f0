"""The UR arms as the paper's arm is tested: 200 seeded random targets each; every plan
reported found passes the dense re-check of its exported file (1 kHz, finite differences of
the samples, torques recomputed by Pinocchio from the URDF) and lands within 1 mm."""

from importlib import metadata

import numpy as np
import pytest

from throwplan.plan import PlannerOptions, plan_throw
from throwplan.plan.io import plan_to_dict
from throwplan.plan.verify import check_plan
from throwplan.robot import load_robot
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m

pin = pytest.importorskip("pinocchio")

TARGETS = 200
REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])
LANDING_TOL_M = 1e-3
MARGIN_TOL = 1e-9
TORQUE_MATCH_NM = 1e-8
# Finite differences of 1 kHz samples against the exported derivatives: central
# differences err by h^2/6 times the next derivative (jerk <= 500 rad/s^3 here: 1e-4).
FD_VELOCITY_TOL = 1e-4
FD_ACCELERATION_TOL = 0.05  # across the jerk's jumps at t = 0, h_a and H_s


def _urdf_model(name):
    path = metadata.distribution("example-robot-data").locate_file(
        f"cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/{name}_robot.urdf")
    model = pin.buildModelFromUrdf(str(path))
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    return model, model.createData()


@pytest.mark.parametrize("name", ["ur5", "ur10"])
def test_200_random_targets_every_found_plan_passes_the_dense_recheck(name):
    robot = load_robot(name)
    model, data = _urdf_model(name)
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    targets = np.random.default_rng(15).uniform(REGION_LOW * scale, REGION_HIGH * scale,
                                                size=(TARGETS, 3))
    found = 0
    for i, target in enumerate(targets):
        plan = plan_throw(robot, target, options=PlannerOptions(seed=i))
        if not plan.found:
            continue
        found += 1
        data_file = plan_to_dict(plan)
        check = check_plan(data_file, rate_hz=1000.0)
        assert check.passed, (i, target, check.worst_margins, check.inconsistencies)
        assert check.landing_error_m < LANDING_TOL_M
        assert min(v for v, _ in check.worst_margins.values()) >= -MARGIN_TOL
        assert check.collision is not None and check.collision.collision_free
        # The exported samples: differences of q and qd against qd and qdd.
        t = np.array(data_file["trajectory"]["t"])
        q, qd, qdd = (np.array(data_file["trajectory"][k]) for k in ("q", "qd", "qdd"))
        dt = np.diff(t)
        central = lambda x: (x[2:] - x[:-2]) / (dt[1:] + dt[:-1])[:, None]  # noqa: E731
        assert np.abs(central(q) - qd[1:-1]).max() < FD_VELOCITY_TOL
        interior = (np.abs(t[1:-1] - plan.release.t_s) > 2e-3)[:, None]
        assert np.abs(np.where(interior, central(qd) - qdd[1:-1], 0.0)).max() < (
            FD_ACCELERATION_TOL * max(1.0, np.abs(qdd).max()))
        # Torques from Pinocchio's model of the URDF, at every exported sample.
        tau = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(len(t))])
        np.testing.assert_allclose(tau, plan.trajectory.joint_torque_nm, rtol=0,
                                   atol=TORQUE_MATCH_NM * max(1.0, np.abs(tau).max()))
        assert np.all(np.abs(tau) <= model.effortLimit * (1.0 + 1e-9))
        assert np.all(np.abs(qd) <= model.velocityLimit * (1.0 + 1e-9))
    # The arm throws to most of this region (the rest is out of its reach or blocked by
    # its column): a planner that silently stopped finding plans fails here.
    assert found >= 0.6 * TARGETS
