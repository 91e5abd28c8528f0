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


def _assert_rechecked(plan, name):
    """One plan through the dense re-check (limits, landing, collisions) and its torques
    through Pinocchio's model of the arm's URDF."""
    data_file = plan_to_dict(plan)
    check = check_plan(data_file, rate_hz=1000.0)
    assert check.passed and check.landing_error_m < LANDING_TOL_M
    assert check.collision is not None and check.collision.collision_free
    model, data = _urdf_model(name)
    q, qd, qdd = (np.array(data_file["trajectory"][k]) for k in ("q", "qd", "qdd"))
    tau = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(len(q))])
    assert np.all(np.abs(tau) <= model.effortLimit * (1.0 + 1e-9))


# A ur5 target (bench_optimality.py's region, seed 8642, its 63rd seeded one) whose one
# table start, in the basin of the exhaustive run's throw (J 35.265), lies where its
# cell's IK slot does not reach the pose: run there it stayed "not evaluated" and the plan
# was a colliding "no".
UNREACHED_TABLE_START_M = [0.6372419183631219, -1.2616129551371582, -0.4897347223878309]


def test_a_table_start_its_slot_does_not_reach_moves_to_a_point_it_reaches():
    from throwplan.plan.continuation import builtin_table
    from throwplan.plan.optimize import TABLE_NEARBY_RADIUS, _reach_table_starts
    from throwplan.throw import ThrowModelOptions, ThrowProblem

    robot = load_robot("ur5")
    problem = ThrowProblem(robot, UNREACHED_TABLE_START_M,
                           options=ThrowModelOptions(current_check="quick"))
    plan = plan_throw(robot, UNREACHED_TABLE_START_M)
    table = builtin_table(robot, plan.scene, problem.weights, problem.bounds)
    turned = table.candidates_for(problem.target_m,
                                  floor_objective=problem.weights.floor(problem.bounds))
    starts, slots = turned.h.copy(), turned.ik_candidate.copy()
    before = problem.evaluate(starts, slots).status
    assert np.any(before != 0)  # the case this is about
    _reach_table_starts(problem, starts, slots)
    after = problem.evaluate(starts, slots).status
    span = problem.bounds.upper - problem.bounds.lower
    for k in range(len(starts)):
        if before[k] == 0:
            np.testing.assert_array_equal(starts[k], turned.h[k])  # reached starts stay
        else:  # moved onto the slot's reach, within the neighbourhood
            assert after[k] == 0
            assert np.all(np.abs(starts[k] - turned.h[k]) <= TABLE_NEARBY_RADIUS * span + 1e-12)
    assert plan.found and plan.objective.total == pytest.approx(35.265, rel=2e-3)
    _assert_rechecked(plan, "ur5")


# A ur10 target (bench_optimality.py's region, seed 4321) whose cheapest optimum without
# collisions puts the arm into the floor: the best throw lies on the clearance's boundary
# (J 35.4337 by the exhaustive run), the runs without the clearance ended 0.15 % above it.
BOUNDARY_THROW_M = [0.8463449307459578, 1.3796484105107125, 0.4732479834374934]


def test_a_throw_whose_cheaper_optimum_collides_is_refined_along_the_clearance_boundary():
    robot = load_robot("ur10")
    plan = plan_throw(robot, BOUNDARY_THROW_M)
    assert plan.found and plan.objective.total <= 35.4337 * (1 + 1e-3)
    assert plan.collision.collision_free and plan.collision.min_clearance_m < 0.02
    _assert_rechecked(plan, "ur10")
