"""The fast, honest "no": no proof for any of 1000 planned targets, a time limit that
stops the search, and the answer says why."""

import math
import time

import numpy as np
import pytest

import throwplan as tp
from throwplan.collision import collision_model
from throwplan.plan import optimize
from throwplan.throw.reach import provably_unreachable


def test_no_proof_for_any_of_a_thousand_planned_targets(monkeypatch):
    # Planned with the proofs switched off, so that a plan is evidence of its own; then
    # the proofs (speed bound, inside or below an obstacle) asked about each target.
    robot, scene = tp.load_robot("powercube6"), tp.load_scene("floor")
    collisions = collision_model(robot, scene)
    proof = optimize.no_throw_proof
    monkeypatch.setattr(optimize, "no_throw_proof", lambda problem, collisions: None)
    rng = np.random.default_rng(1000)
    # Without collision checks (faster); every target is above the floor, the scene's
    # only obstacle, so no obstacle proof could rightly refuse one.
    options = tp.PlannerOptions(global_samples=300, local_starts=1, restart_samples=0,
                                check_collisions=False)
    planned = 0
    while planned < 1000:
        target = rng.uniform([0.5, -1.3, -1.0], [1.5, 1.3, 0.2])
        plan = tp.plan_throw(robot, target, options=options, scene=scene)
        if not plan.found:
            continue
        planned += 1
        problem = tp.ThrowProblem(robot, target)
        assert proof(problem, collisions) is None, target


def test_a_no_without_proof_gives_the_closest_partial_solution_and_its_failures():
    plan = tp.plan_throw("powercube6", [0.59, 0.25, 1.15])
    assert not plan.found and plan.infeasibility_proof is None
    assert plan.failing and "no feasible" in plan.reason


def test_the_time_limit_stops_the_search_between_starts():
    start = time.perf_counter()
    # A limit shorter than any local run (a "no" takes tens of ms here, and faster
    # machines or planners must not make the test pass by finishing first): the first
    # start always runs, the limit stops the next.
    plan = tp.plan_throw("powercube6", [0.59, 0.25, 1.15], options={"time_limit_s": 1e-6})
    assert time.perf_counter() - start < 1.0
    assert plan.solver.time_limit_reached and plan.solver.starts == 1
    assert "time limit of 1e-06 s" in plan.reason
    # A target with a plan within the limit is planned as without one.
    free = tp.plan_throw("powercube6", [1.0, 1.0, -1.0])
    limited = tp.plan_throw("powercube6", [1.0, 1.0, -1.0], options={"time_limit_s": 60.0})
    assert limited.objective.total == free.objective.total
    assert not limited.solver.time_limit_reached
    for bad in (0.0, -1.0, float("nan"), 1e9, True):
        with pytest.raises(tp.InputError) as info:
            tp.PlannerOptions(time_limit_s=bad)
        assert info.value.field == "time_limit_s"


def test_the_papers_best_known_throw_is_found_by_screening_or_mirroring_the_branches():
    # Issue 17: on the paper's target a search of its starts alone gives J = 28.704 while
    # 28.570 exists, on another IK branch. (Without the azimuth table, which starts the
    # plan at 28.570: the branches' screening and mirroring are what is tested.)
    bare = {"azimuth_table": False}
    alone = tp.plan_throw("powercube6", options={**bare, "screened_branches": 0})
    default = tp.plan_throw("powercube6", options=bare)
    mirrored = tp.plan_throw("powercube6", options={**bare, "mirror_branches": True})
    assert default.objective.total < 28.571 < alone.objective.total
    assert mirrored.objective.total < 28.571
    assert default.release.ik_candidate != alone.release.ik_candidate
    rng = np.random.default_rng(171)
    for seed in range(6):
        target = rng.uniform([0.6, -1.2, -1.0], [1.4, 1.2, 0.0])
        a = tp.plan_throw("powercube6", target, options={"seed": seed})
        b = tp.plan_throw("powercube6", target, options={"seed": seed, "mirror_branches": True})
        if a.found:
            assert b.found and b.objective.total <= a.objective.total + 1e-12
    with pytest.raises(tp.InputError) as info:
        tp.PlannerOptions(mirror_branches=1)
    assert info.value.field == "mirror_branches"


def test_the_sqp_stall_rule_gives_the_same_answers_in_fewer_iterations():
    # Seeded targets of bench_no_throw.py's box, planned without and with the rule.
    from throwplan.plan.sqp import STALL_VIOLATION

    robot = tp.load_robot("powercube6")
    targets = np.random.default_rng(171).uniform([-2.5, -2.5, -1.0], [2.5, 2.5, 2.0], (12, 3))
    fewer = 0
    for seed, target in enumerate(targets):
        # The stall rule alone (the plateau rule, on by default, off in both).
        free = tp.plan_throw(robot, target, options=tp.PlannerOptions(
            seed=seed, plateau_violation=math.inf))
        ruled = tp.plan_throw(robot, target, options=tp.PlannerOptions(
            seed=seed, stall_violation=STALL_VIOLATION, plateau_violation=math.inf))
        assert ruled.found == free.found
        if free.found:
            assert ruled.objective.total == pytest.approx(free.objective.total, rel=1e-9)
        fewer += ruled.solver.iterations < free.solver.iterations
        assert ruled.solver.iterations <= free.solver.iterations
        # The plan counts the runs the rule ended; without the rule there are none.
        assert free.solver.stalled_runs == 0
        assert (ruled.solver.stalled_runs > 0) == (ruled.solver.iterations
                                                   < free.solver.iterations)
    assert fewer >= 4


def test_the_plateau_rule_gives_the_same_answers_in_fewer_iterations():
    # Seeded targets of bench_no_throw.py's box and of the planner's region, planned with
    # the rule (the default) and without it: the same throws and "no"s.
    robot = tp.load_robot("powercube6")
    rng = np.random.default_rng(172)
    targets = np.vstack([rng.uniform([-2.5, -2.5, -1.0], [2.5, 2.5, 2.0], (10, 3)),
                         rng.uniform([0.6, -1.2, -1.0], [1.4, 1.2, 0.0], (6, 3))])
    free_iterations = ruled_iterations = ended = 0
    for seed, target in enumerate(targets):
        free = tp.plan_throw(robot, target, options=tp.PlannerOptions(
            seed=seed, plateau_violation=math.inf))
        ruled = tp.plan_throw(robot, target, options=tp.PlannerOptions(seed=seed))
        assert ruled.found == free.found
        if free.found:
            assert ruled.objective.total == pytest.approx(free.objective.total, rel=1e-9)
        assert free.solver.plateau_runs == 0
        ended += ruled.solver.plateau_runs
        free_iterations += free.solver.iterations
        ruled_iterations += ruled.solver.iterations
    assert ended > 0 and ruled_iterations < 0.8 * free_iterations


def test_stall_and_plateau_violations_must_be_numbers_at_least_zero():
    for name in ("stall_violation", "plateau_violation"):
        for bad in (-1.0, "2", None, True):
            with pytest.raises(tp.InputError, match=name):
                tp.PlannerOptions(**{name: bad})


def test_a_target_the_splines_acceleration_puts_out_of_reach_is_answered_by_proof():
    # H_s <= 0.5 s: the acceleration limits cap every joint's release rate below its
    # velocity limit, so a target the velocity limits leave in reach is proven out of it.
    robot = tp.load_robot("powercube6")
    wide = tp.ReleaseBounds.for_robot(robot)
    quick = tp.ReleaseBounds(wide.lower, np.where(np.arange(8) == 6, 0.5, wide.upper))
    distance = np.linspace(2.0, 12.0, 201)
    targets = robot.release_centre_m + distance[:, None] * np.array([0.6, 0.8, 0.0])
    tight, loose = (provably_unreachable(robot, targets, b) for b in (quick, wide))
    target = targets[np.argmax(tight & ~loose)]
    plan = tp.plan_throw(robot, target, bounds=quick)
    assert not plan.found and plan.solver.method == "proof"
    assert "acceleration and jerk limits allow" in plan.infeasibility_proof
    assert tp.plan_throw(robot, target).solver.method != "proof"  # the wide bounds: a search
