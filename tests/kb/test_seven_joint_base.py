"""Knowledge bases of 7R arms (iiwa: joint 3 held, Panda: joint 7 held): each row stores
its held angle as h's ninth component and is reproduced by the 6R model of the arm held
there; repaired answers pass the dense independent re-check (the held joint's torque by
the 7R arm's dynamics) and land within 1 mm; what a 7R base cannot hold is refused by
name."""

import json
import math
import sqlite3

import numpy as np
import pytest

import throwplan as tp
from throwplan.cli import main
from throwplan.errors import InputError, KnowledgeBaseError, UnsupportedKinematicsError
from throwplan.kb import KnowledgeBase, build, grid_targets, problem_of, warm_plan
from throwplan.kb.query import HELD_ARMS_KEPT
from throwplan.plan.io import plan_to_dict
from throwplan.plan.redundant import held_joint_of
from throwplan.robot import lock_joint
from throwplan.throw import ReleaseBounds, ThrowProblem
from throwplan.throw.release import H_NAMES

# A 0.2 m cube in front of and below the shoulder, where both arms throw (targets of
# tests/plan/test_redundant.py's range); 2 x 2 x 2 grid targets keep the build short.
LOW, HIGH, SPACING = [0.8, 0.2, -0.6], [1.0, 0.4, -0.4], 0.2
QUERIES = 8
LANDING_TOL_M = 1e-3


@pytest.fixture(scope="module", params=["iiwa14", "panda"])
def base(request, tmp_path_factory):
    robot = tp.load_robot(request.param)
    problem = problem_of(robot, tp.load_scene(), tp.ObjectiveWeights(),
                         ReleaseBounds.for_robot(robot))
    path = tmp_path_factory.mktemp("kb7") / f"{robot.name}.sqlite"
    with KnowledgeBase(path, problem) as kb:
        build(kb, problem, grid_targets(LOW, HIGH, SPACING), seed=0, progress=None)
    return robot, problem, path


def test_each_row_holds_its_angle_and_is_reproduced_by_the_arm_held_there(base):
    robot, problem, path = base
    joint = held_joint_of(robot)
    with KnowledgeBase(path, problem, create=False) as kb:
        rows = kb.solutions(complete_only=True)
    assert len(rows) >= 6  # of 8: the cube's far corners may be out of the arms' reach
    for row in rows:
        assert len(row.h) == len(H_NAMES) + 1
        position = float(row.h[-1])
        assert (robot.position_lower_rad[joint - 1] <= position
                <= robot.position_upper_rad[joint - 1])
        arm = lock_joint(robot, joint, position)
        evaluation = ThrowProblem(arm, row.target_m).evaluate(row.h[None, :-1],
                                                               np.array([row.ik_candidate]))
        assert evaluation.feasible[0]
        assert math.isclose(evaluation.objective[0], row.objective, rel_tol=1e-9)


def test_repaired_answers_pass_the_dense_recheck_and_land_within_1_mm(base):
    robot, problem, path = base
    with KnowledgeBase(path, problem, create=False) as kb:
        planner = tp.KnowledgePlanner(kb)
    assert planner.held_joint == held_joint_of(robot)
    rng = np.random.default_rng(3)
    repaired = 0
    for target in rng.uniform(np.add(LOW, 0.02), np.subtract(HIGH, 0.02), size=(QUERIES, 3)):
        plan = planner.plan(target)
        if not plan.found:
            continue
        repaired += plan.reason.startswith("repaired")
        held = plan.held_joint
        assert held.robot.name == robot.name and held.position_rad in held.tried_rad
        np.testing.assert_array_equal(
            plan.robot.mdh_d_m, lock_joint(robot, held.joint, held.position_rad).mdh_d_m)
        if plan.reason.startswith("repaired") or plan.solver.method == "kb-solve":
            # A repair, or one SQP run from a stored throw, holds the joint where a stored
            # neighbour's throw held it.
            assert np.any(planner.held_rad == held.position_rad)
        check = tp.check_plan(plan_to_dict(plan))
        assert check.passed, check.worst_margins
        assert check.landing_error_m < LANDING_TOL_M
        assert check.worst_margins["held_joint_torque"][0] >= 0.0
    # The Panda's tight joint limits leave a third of the queries unrepaired on average
    # (bench/bench_kb.py); a sparse base under load, fewer. Both paths are exercised.
    assert repaired >= 2


def test_warm_plans_write_back_rows_with_their_held_angle(base, tmp_path):
    robot, problem, path = base
    copy = tmp_path / "copy.sqlite"
    copy.write_bytes(path.read_bytes())
    with KnowledgeBase(copy, problem, create=False) as kb:
        before = len(kb.solutions())
        plan = warm_plan(kb, robot, [0.9, 0.3, -0.5], neighbours=2)
        rows = kb.solutions()
    assert len(rows) == before + 1
    assert rows[-1].h[-1] == plan.held_joint.position_rad


def test_held_arms_are_built_once_and_kept_bounded(base):
    robot, problem, path = base
    with KnowledgeBase(path, problem, create=False) as kb:
        planner = tp.KnowledgePlanner(kb)
    first = planner.held_arm(0.25)
    assert planner.held_arm(0.25) is first
    for k in range(HELD_ARMS_KEPT):
        planner.held_arm(0.5 + 0.01 * k)
    assert len(planner._held_arms) == HELD_ARMS_KEPT
    assert planner.held_arm(0.25) is not first  # the least recently used was dropped


def test_what_a_7r_base_cannot_hold_is_refused_by_name(base, tmp_path):
    robot, problem, path = base
    with pytest.raises(UnsupportedKinematicsError, match="throws from rest"):
        problem_of(robot, tp.load_scene(), tp.ObjectiveWeights(),
                   ReleaseBounds.for_robot(robot), start=tp.JointState(np.zeros(6)))
    copy = tmp_path / "short_row.sqlite"
    copy.write_bytes(path.read_bytes())
    with KnowledgeBase(copy, problem, create=False) as kb:
        assert kb.h_size == len(H_NAMES) + 1
        row = kb.solutions(complete_only=True)[0]
        with pytest.raises(InputError, match=r"h \(9,\)"):  # an 8-component h in a 7R base
            kb.add(row.target_m, row.h[:-1], row.status, row.groups, row.objective,
                   row.margins, "test", row.ik_candidate)
    # A row written by other means is refused when a planner reads the base.
    db = sqlite3.connect(copy)
    with db:
        db.execute("UPDATE solutions SET h = ? WHERE id = ?",
                   (json.dumps(row.h[:-1].tolist()), row.id))
    db.close()
    with KnowledgeBase(copy, problem, create=False) as kb:
        with pytest.raises(KnowledgeBaseError, match="holds a release vector of 8 "
                                                     "components") as error:
            tp.KnowledgePlanner(kb)
    assert error.value.field == "h" and error.value.value == 8


def test_the_cli_builds_and_plans_from_a_7r_base(tmp_path, capsys):
    path, out = tmp_path / "iiwa.sqlite", tmp_path / "plan.json"
    assert main(["kb", "build", str(path), "--robot", "iiwa14", "--region",
                 *map(str, LOW), *map(str, HIGH), "--spacing", str(SPACING)]) == 0
    assert main(["plan", "--robot", "iiwa14", "--kb", str(path), "--target", "0.9", "0.3",
                 "-0.5", "--out", str(out)]) == 0
    assert "Traceback" not in capsys.readouterr().err
    plan = tp.read_plan(out)
    assert plan.held_joint.joint == 3 and plan.found
    assert main(["check", str(out)]) == 0
    capsys.readouterr()
    assert main(["kb", "info", str(path)]) == 0
    assert "joint 3's held angle (rad) as its ninth component" in capsys.readouterr().out
