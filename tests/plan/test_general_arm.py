"""Planning arms without a closed-form IK (the seeded Newton IK in the throw kernel):
every plan found for the powercube6 with its wrist moved 5 cm off its axis passes the
dense re-check and lands within 1 mm; on the UR5, the seeded IK plans most of what its
closed form plans, each plan checked, at a comparable objective."""

import numpy as np
import throwplan.throw.model as throw_model
from tests.helpers import default_description_mapping
from throwplan.kinematics.ik import SeededIK
from throwplan.plan import PlannerOptions, plan_throw
from throwplan.plan.io import plan_to_dict
from throwplan.plan.verify import check_plan
from throwplan.robot import load_robot, robot_from_mapping
from throwplan.throw.model import ThrowProblem
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])
LANDING_TOL_M = 1e-3


def _targets(robot, n, seed):
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    return np.random.default_rng(seed).uniform(REGION_LOW * scale, REGION_HIGH * scale,
                                               size=(n, 3))


def _checked(plan):
    check = check_plan(plan_to_dict(plan), rate_hz=1000.0)
    assert check.passed, (plan.target_m, check.worst_margins, check.inconsistencies)
    assert check.landing_error_m < LANDING_TOL_M
    assert check.collision is not None and check.collision.collision_free
    return check


def test_every_plan_found_for_an_arm_without_a_closed_form_passes_the_dense_recheck():
    data = default_description_mapping()
    data["name"] = "powercube6_wrist_offset"
    data["joints"][4]["mdh"]["d_m"] = 0.05
    robot = robot_from_mapping(data)
    assert isinstance(ThrowProblem(robot, [1.0, 1.0, -1.0]).ik, SeededIK)
    found = 0
    for i, target in enumerate(_targets(robot, 24, 21)):
        plan = plan_throw(robot, target, options=PlannerOptions(seed=i))
        if plan.found:
            found += 1
            _checked(plan)
    assert found >= 12


def test_the_seeded_ik_plans_most_of_what_the_closed_form_plans(monkeypatch):
    robot = load_robot("ur5")
    targets = _targets(robot, 16, 22)
    closed = [plan_throw(robot, t, options=PlannerOptions(seed=i)) for i, t in enumerate(targets)]
    monkeypatch.setattr(throw_model, "planning_ik", SeededIK)
    assert isinstance(ThrowProblem(robot, targets[0]).ik, SeededIK)
    seeded = [plan_throw(robot, t, options=PlannerOptions(seed=i)) for i, t in enumerate(targets)]
    gaps = []
    for plan_c, plan_s in zip(closed, seeded):
        if plan_s.found:
            _checked(plan_s)
            if plan_c.found:
                gaps.append(plan_s.objective.total / plan_c.objective.total - 1.0)
    n_closed = sum(p.found for p in closed)
    assert n_closed >= 8
    assert sum(p.found for p in seeded) >= 0.75 * n_closed
    assert np.median(gaps) < 0.05
