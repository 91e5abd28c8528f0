"""The planner end to end: seeded random targets, independent dense re-checks, landing."""

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from tests import fixtures
from throwplan.errors import InputError
from throwplan.plan import PlannerOptions, plan_throw
from throwplan.plan.optimize import only_collides
from throwplan.plan.io import plan_to_dict
from throwplan.robot.pinocchio_model import BALL_FRAME
from throwplan.throw import ReleaseBounds

# A region in front of and beside the arm, down to the paper's floor height (z = -1 m).
REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])
N_TARGETS = 200
# Quantities taken by finite differences of the 1 kHz samples may exceed a limit by this
# fraction of it (their truncation error); quantities sampled directly get no tolerance.
FD_TOLERANCE = 1e-3
LANDING_TOLERANCE_M = 1e-3


def _independent_check(data, model, pin_data):
    """Re-check a plan file's samples without throwplan: limits, currents, landing."""
    limits = data["robot"]["limits"]
    lower = np.array(limits["position_lower_rad"])
    upper = np.array(limits["position_upper_rad"])
    t = np.array(data["trajectory"]["t"])
    q = np.array(data["trajectory"]["q"])
    qd = np.array(data["trajectory"]["qd"])
    qdd = np.array(data["trajectory"]["qdd"])
    jerk = np.array(data["trajectory"]["jerk"])
    assert np.all(np.diff(t) <= 1e-3 + 1e-12) and t[0] == 0.0
    assert t[-1] == pytest.approx(data["h"]["duration_s"], abs=1e-12)
    assert np.all(q >= lower) and np.all(q <= upper)
    vel = np.array(limits["velocity_rad_s"])
    acc = np.array(limits["acceleration_rad_s2"])
    assert np.all(np.abs(qd) <= vel)
    assert np.all(np.abs(qdd) <= acc)
    assert np.all(np.abs(jerk) <= np.array(limits["jerk_rad_s3"]))
    dt = np.diff(t)
    fd_velocity = (q[2:] - q[:-2]) / (dt[1:] + dt[:-1])[:, None]
    fd_acceleration = (qd[2:] - qd[:-2]) / (dt[1:] + dt[:-1])[:, None]
    assert np.all(np.abs(fd_velocity) <= vel * (1 + FD_TOLERANCE))
    assert np.all(np.abs(fd_acceleration) <= acc * (1 + FD_TOLERANCE))
    np.testing.assert_allclose(fd_velocity, qd[1:-1], atol=FD_TOLERANCE * vel.min())
    tau = np.array([pin.rnea(model, pin_data, q[k], qd[k], qdd[k]) for k in range(len(t))])
    description = data["robot"]["description"]
    k_b = np.array([j["motor"]["k_b_a_s_per_rad"] for j in description["joints"]])
    k_m = np.array([j["motor"]["k_m_a_per_nm"] for j in description["joints"]])
    current = k_b * np.abs(qd) + k_m * np.abs(tau)
    assert np.all(current <= np.array(limits["motor_current_a"]))
    for supply in description["power_supplies"]:
        total = current[:, [m - 1 for m in supply["motors"]]].sum(axis=1)
        assert np.all(total <= supply["current_limit_a"])
    # The ball: release state recomputed by FK from q(h_a), qd(h_a) of the spline.
    q_r, qd_r = np.array(data["release"]["q"]), np.array(data["release"]["qd"])
    ball_id = model.getFrameId(BALL_FRAME)
    pin.framesForwardKinematics(model, pin_data, q_r)
    p0 = pin_data.oMf[ball_id].translation.copy()
    v0 = (pin.computeFrameJacobian(model, pin_data, q_r, ball_id, pin.LOCAL_WORLD_ALIGNED) @ qd_r)[:3]
    target = np.array(data["target"])
    g = np.array(data["gravity"])
    times = np.linspace(0.0, 2.0 * data["h"]["flight_time_s"], 20001)
    path = p0 + v0 * times[:, None] + 0.5 * g * times[:, None] ** 2
    closest = np.argmin(np.linalg.norm(path - target, axis=1))
    # Refine the closest approach on a fine local grid.
    fine = np.linspace(times[max(closest - 1, 0)], times[min(closest + 1, len(times) - 1)], 2001)
    fine_path = p0 + v0 * fine[:, None] + 0.5 * g * fine[:, None] ** 2
    return float(np.linalg.norm(fine_path - target, axis=1).min())


@pytest.fixture(scope="module")
def random_plans(robot):
    rng = np.random.default_rng(80)
    targets = rng.uniform(REGION_LOW, REGION_HIGH, size=(N_TARGETS, 3))
    return [plan_throw(robot, target, options=PlannerOptions(seed=i))
            for i, target in enumerate(targets)]


def test_random_targets_are_solved_and_pass_independent_checks(random_plans, pin_robot):
    model, pin_data = pin_robot
    found = [plan for plan in random_plans if plan.found]
    assert len(found) >= 0.95 * N_TARGETS
    for plan in found:
        data = json.loads(json.dumps(plan_to_dict(plan)))
        assert _independent_check(data, model, pin_data) < LANDING_TOLERANCE_M
        assert not plan.failing


def test_paper_setting(robot):
    plan = plan_throw(robot)
    assert plan.status == "optimal"
    np.testing.assert_array_equal(plan.target_m, fixtures.PAPER_TARGET_M)
    assert tuple(np.asarray(plan.weights)) == fixtures.PAPER_WEIGHTS
    # The optimum improves on the paper's reported h, which violates the limits (55.7).
    assert plan.objective.total < 40.0
    assert sum(getattr(plan.objective, k) for k in ("time", "deceleration", "jerk")) == pytest.approx(
        plan.objective.total)


def test_deterministic_for_a_seed(robot):
    first = plan_throw(robot, [1.0, 0.5, -0.5], options=PlannerOptions(seed=3))
    second = plan_throw(robot, [1.0, 0.5, -0.5], options=PlannerOptions(seed=3))
    np.testing.assert_array_equal(first.h.as_array(), second.h.as_array())
    assert first.objective == second.objective


def test_warm_start_from_a_solution_is_never_worse(robot):
    cold = plan_throw(robot, [1.1, -0.4, -0.6])
    warm = plan_throw(robot, [1.1, -0.4, -0.6], options=PlannerOptions(global_samples=1,
                                                                        local_starts=1),
                      warm_starts=cold.h.as_array()[None])
    assert warm.found and warm.solver.warm_starts == 1
    assert warm.objective.total <= cold.objective.total + 1e-6


def test_unreachable_target_is_infeasible_with_partial_solution(robot):
    plan = plan_throw(robot, [4.0, 0.0, 0.0], options=PlannerOptions(local_starts=1))
    assert plan.status == "infeasible" and not plan.found
    assert plan.failing
    assert np.all(np.isfinite(plan.h.as_array()))


# A powercube6 target (bench_optimality.py's region, seed 6060, its 53rd reachable one) whose
# first round ends at colliding optima only, while seeds 1 and 2 plan it (J 34.236).
COLLIDING_FIRST_ROUND_M = [0.3867327423653405, -1.4365120594806235, -0.715244130604896]


def test_a_second_round_plans_a_target_whose_first_round_only_collides(robot, pin_robot):
    first = plan_throw(robot, COLLIDING_FIRST_ROUND_M, options=PlannerOptions(second_rounds=0))
    assert not first.found and only_collides(first) and first.solver.rounds == 1
    plan = plan_throw(robot, COLLIDING_FIRST_ROUND_M)
    assert plan.found and plan.solver.rounds == 2 and plan.solver.seed == 0
    assert plan.solver.starts > first.solver.starts  # the statistics add both rounds
    assert plan.collision.collision_free and not plan.failing
    data = json.loads(json.dumps(plan_to_dict(plan)))
    assert data["solver"]["rounds"] == 2
    assert _independent_check(data, *pin_robot) < LANDING_TOLERANCE_M
    again = plan_throw(robot, COLLIDING_FIRST_ROUND_M)  # deterministic for a seed
    np.testing.assert_array_equal(again.h.as_array(), plan.h.as_array())


# A powercube6 target (bench_optimality.py's region, seed 1357, its 2nd reachable one)
# whose every optimum collides (the forearm with the support plate): the clearance run from
# the cheapest stalled at its start after a first step out of the evaluable set, and the
# second round's ended 1e-6 beyond a velocity limit; seed 2 plans it (J 39.457).
STALLED_CLEARANCE_RUN_M = [0.8163883337160859, 1.2227692781529504, 0.25158310675067996]


def test_a_second_clearance_run_plans_a_target_whose_first_one_stalls(robot, pin_robot):
    plan = plan_throw(robot, STALLED_CLEARANCE_RUN_M)
    assert plan.found and plan.solver.rounds == 1  # the first round has the throw now
    assert plan.objective.total == pytest.approx(39.457, rel=2e-3)
    assert plan.collision.collision_free and not plan.failing
    data = json.loads(json.dumps(plan_to_dict(plan)))
    assert _independent_check(data, *pin_robot) < LANDING_TOLERANCE_M


def test_a_scaled_objective_reaches_the_same_optimum(robot):
    """SLSQP's J scaled (the second clearance run's) changes its first steps, not its
    optimum: from a perturbed start both runs end at the plan's J."""
    from dataclasses import replace

    from throwplan.collision import collision_model
    from throwplan.plan.optimize import _local_solve
    from throwplan.throw import ThrowProblem

    target = [1.0, 0.5, -0.5]
    plan = plan_throw(robot, target)
    problem = ThrowProblem(robot, target)
    coarse = collision_model(robot, plan.scene, pad_m=0.02)
    span = problem.bounds.upper - problem.bounds.lower
    start = np.clip(plan.h.as_array() + 0.03 * span * np.random.default_rng(0).uniform(-1, 1, 8),
                    problem.bounds.lower, problem.bounds.upper)
    options = replace(PlannerOptions(), max_iterations=40)
    for scale in (1.0, 1e-3):
        end = _local_solve(problem, start, options, coarse, branch=plan.release.ik_candidate,
                           objective_scale=scale)
        evaluation = problem.evaluate(end.h, end.branch)
        assert end.converged and evaluation.feasible[0]
        assert evaluation.objective[0] == pytest.approx(plan.objective.total, rel=1e-6)


def test_no_second_round_for_a_throw_or_a_far_no(robot):
    assert plan_throw(robot, [1.0, 0.5, -0.5]).solver.rounds == 1
    far = plan_throw(robot, [4.0, 0.0, 0.0])
    assert not far.found and not only_collides(far) and far.solver.rounds == 1


def test_bad_options_and_targets(robot):
    for value in (-1, 101, 1.5, True):
        with pytest.raises(InputError, match="second_rounds") as error:
            PlannerOptions(second_rounds=value)
        assert error.value.field == "second_rounds"
    with pytest.raises(InputError, match="global_samples"):
        PlannerOptions(global_samples=0)
    with pytest.raises(InputError, match="target_m must be finite"):
        plan_throw(robot, [1.0, np.inf, 0.0])
    with pytest.raises(InputError, match="warm_starts"):
        plan_throw(robot, [1.0, 0.0, 0.0], warm_starts=np.zeros((1, 7)))


@pytest.mark.parametrize("name, value", [
    *(("slsqp_fallback_violation", v) for v in (-0.1, float("nan"), True, "0.1")),
    *(("slsqp_iterations", v) for v in (0, -3, 1.5, True, 100_001))])
def test_the_slsqp_options_are_checked_by_name(name, value):
    with pytest.raises(InputError, match=name) as error:
        PlannerOptions(**{name: value})
    assert error.value.field == name


@pytest.fixture(scope="module")
def quick_problem(robot):
    """A target's quick-model problem, as the local stage runs on it."""
    from throwplan.throw import ThrowModelOptions, ThrowProblem

    return ThrowProblem(robot, [1.0, 0.5, -0.5], options=ThrowModelOptions(current_check="quick"))


def test_an_iteration_limited_run_far_from_feasible_skips_slsqp_only_when_capped(quick_problem):
    from throwplan.plan.optimize import _local_solve, _violation

    problem = quick_problem
    rng = np.random.default_rng(3)
    runs = 0
    for h0 in rng.uniform(problem.bounds.lower, problem.bounds.upper, (40, 8)):
        limited = PlannerOptions(max_iterations=1, slsqp_fallback_violation=0.05)
        capped = _local_solve(problem, h0, limited)
        if capped.converged or _violation(problem, capped) <= 0.05:
            continue
        runs += 1
        # Capped: the compiled run's one iteration is the whole run, not handed on.
        assert capped.iterations == 1
        # Uncapped, SLSQP continues from the same iterate.
        rescued = _local_solve(problem, h0, PlannerOptions(max_iterations=1,
                                                           slsqp_fallback_violation=math.inf))
        assert rescued.iterations > 1
    assert runs >= 5


def test_slsqp_hand_over_runs_at_most_slsqp_iterations(quick_problem):
    from throwplan.plan.optimize import _local_solve

    problem = quick_problem
    rng = np.random.default_rng(5)
    longer = 0
    for h0 in rng.uniform(problem.bounds.lower, problem.bounds.upper, (30, 8)):
        # One compiled iteration, then SLSQP from wherever it stopped.
        base = dict(max_iterations=1, slsqp_fallback_violation=math.inf)
        short = _local_solve(problem, h0, PlannerOptions(**base, slsqp_iterations=3))
        long = _local_solve(problem, h0, PlannerOptions(**base, slsqp_iterations=100))
        assert short.iterations <= 1 + 3
        longer += long.iterations > 1 + 3
    assert longer >= 5  # the cap is what bounded the short runs


def test_a_local_solve_keeps_a_feasible_compiled_end_over_a_worse_slsqp_end(robot, monkeypatch):
    import scipy.optimize
    from scipy.optimize import OptimizeResult

    from throwplan.plan.optimize import _local_solve, _ScaledProblem
    from throwplan.plan.sqp import SqpStatus, solve_sqp
    from throwplan.throw import ThrowModelOptions, ThrowProblem

    plan = plan_throw(robot, [1.0, 0.5, -0.5])
    problem = ThrowProblem(robot, plan.target_m, options=ThrowModelOptions(current_check="quick"))
    branch = plan.release.ik_candidate
    options = PlannerOptions(max_iterations=1)
    # From just inside the optimum, one compiled iteration ends feasible, at the limit.
    scaled = _ScaledProblem(problem, options, branch=branch)
    x0 = np.clip((np.asarray(plan.h) - scaled.lower) / scaled.scale, 0.01, 0.99)
    compiled = solve_sqp(problem, x0, scaled.required, branch, options.finite_difference_step,
                         1, options.tolerance)
    assert compiled.status is SqpStatus.ITERATION_LIMIT
    end = scaled.h_of(compiled.x)
    _, c = problem.objective_and_constraints(end[None], branch)
    assert np.all(c[0] >= scaled.required)

    def worse(fun, x, **kwargs):  # an SLSQP that ends at an infeasible corner of the box
        return OptimizeResult(x=np.zeros_like(x), success=True, nit=3)

    monkeypatch.setattr(scipy.optimize, "minimize", worse)
    kept = _local_solve(problem, scaled.h_of(x0), options, branch=branch)
    np.testing.assert_array_equal(kept.h, end)
    assert not kept.converged


# Targets of bench_optimality.py's seeded sequence (rng 1717, its 13th and 40th with a
# plan) whose best throw, without the screening, ends with the elbow straight.
REACH_BOUNDARY_TARGETS_M = ([1.4641, -0.3084, -0.8063], [1.7433, -0.3129, -0.9638])
BARE = {"azimuth_table": False, "second_rounds": 0}
"""The search without the built-in azimuth table's starts or a second round: what the
screening tests test."""


@pytest.mark.parametrize("target", REACH_BOUNDARY_TARGETS_M)
def test_a_throw_stopped_on_the_reach_boundary_goes_on_on_another_branch(robot, target):
    from throwplan.throw import ThrowProblem

    # The search itself, without the azimuth table's starts (which begin elsewhere).
    stopped = plan_throw(robot, target, options={"screened_branches": 0, **BARE})
    assert stopped.found and "reach" in stopped.active
    # There two branches meet: another slot's joint angles at the same h nearly agree.
    problem = ThrowProblem(robot, target)
    slots = problem.ik.n_candidates
    at_stop = problem.evaluate(np.repeat(np.asarray(stopped.h)[None], slots, axis=0),
                               np.arange(slots))
    distance = np.linalg.norm(at_stop.q_release_rad - stopped.release.q_rad, axis=1)
    distance[stopped.release.ik_candidate] = np.inf
    distance[at_stop.status != 0] = np.inf
    assert distance.min() < 0.2
    screened = plan_throw(robot, target, options=BARE)
    assert screened.found and screened.release.ik_candidate != stopped.release.ik_candidate
    assert screened.objective.total < (1.0 - 5e-3) * stopped.objective.total
    # Oracle: an exhaustive search (60 starts, 40 000 samples) finds nothing better.
    exhaustive = plan_throw(robot, target, options={"local_starts": 60, "global_samples": 40_000})
    assert screened.objective.total <= (1.0 + 1e-3) * exhaustive.objective.total


# Targets of bench_optimality.py's seeded sequence for ur5 (its 24th and 2nd with a plan)
# whose best throw has a cheaper optimum nearby on another IK slot.
SCREENED_TARGETS_M = ([1.1842, -0.0364, 0.088], [1.2653, 0.5747, -0.6026])


@pytest.mark.parametrize("target", SCREENED_TARGETS_M)
def test_screening_the_other_branches_finds_the_cheaper_optimum_nearby(target):
    unscreened = plan_throw("ur5", target, options={"screened_branches": 0, **BARE})
    screened = plan_throw("ur5", target, options=BARE)
    assert unscreened.found and screened.found
    assert screened.objective.total < 0.99 * unscreened.objective.total
    assert screened.release.ik_candidate != unscreened.release.ik_candidate
    assert screened.solver.screened_slots >= 1 and unscreened.solver.screened_slots == 0
    # Oracle: an exhaustive search (60 starts, 40 000 samples) finds nothing better.
    exhaustive = plan_throw("ur5", target, options={"local_starts": 60, "global_samples": 40_000})
    assert screened.objective.total <= (1.0 + 1e-3) * exhaustive.objective.total


@pytest.mark.parametrize("arm", ["powercube6", "ur5"])
def test_screening_never_makes_a_plan_worse(arm):
    rng = np.random.default_rng(1717)
    compared = changed = 0
    while compared < 12:
        target = rng.uniform([0.3, -1.6, -1.0], [1.8, 1.6, 0.5])
        without = plan_throw(arm, target, options={"screened_branches": 0, **BARE})
        if not without.found:
            continue
        compared += 1
        with_it = plan_throw(arm, target, options=BARE)
        assert with_it.found
        assert with_it.objective.total <= without.objective.total * (1.0 + 1e-12)
        changed += with_it.objective.total < without.objective.total
    assert changed >= 1
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(InputError) as info:
            PlannerOptions(screened_branches=bad)
        assert info.value.field == "screened_branches"


# Targets below the release region: bench_optimality.py's 30th target with a plan (rounded;
# its default plan was a 24.4 throw, the exhaustive run's a drop at 3.8) and two more.
DROP_TARGETS_M = ([0.726, 0.494, 0.275], [0.8, -0.4, -0.3], [0.3, 0.6, -0.5])


@pytest.mark.parametrize("target", DROP_TARGETS_M)
def test_a_target_below_the_release_region_gets_a_drop_at_the_floor(robot, pin_robot, target):
    plan = plan_throw(robot, target)
    assert plan.found and plan.reason.startswith("a drop") and plan.solver.starts == 0
    assert plan.solver.method == "drop" and plan.status == "optimal"
    # The certificate: J = k_T H_s + k_B d_r + k_J (jerk integral >= 0) is at least its
    # value at the bounds' least H_s and d_r for every throw; the drop is within 1e-4 of it.
    bounds = ReleaseBounds.for_robot(robot)
    least = (plan.weights.k_time * bounds.lower[6]
             + plan.weights.k_deceleration * bounds.lower[7])
    assert least <= plan.objective.total <= least * (1.0 + 1e-4)
    assert np.abs(plan.release.qd_rad_s).max() < 1e-5  # the arm still
    # Oracle: Pinocchio's re-check of the plan file (limits, currents, the landing).
    model, pin_data = pin_robot
    data = json.loads(json.dumps(plan_to_dict(plan)))
    assert _independent_check(data, model, pin_data) < LANDING_TOLERANCE_M


@pytest.mark.parametrize("ball", ["tennis", "pingpong"])
def test_a_drop_with_drag_lands_on_the_target_by_an_independent_flight(robot, ball):
    from scipy.integrate import solve_ivp

    from throwplan.throw import BUILTIN_BALLS, Air

    target = np.array(DROP_TARGETS_M[1])
    plan = plan_throw(robot, target, ball=ball)
    assert plan.found and plan.solver.method == "drop" and plan.status == "optimal"
    assert np.linalg.norm(plan.release.ball_velocity_m_s) < 1e-5  # let go at rest
    # Oracle: the flight integrated by SciPy with the ball's drag from the release state.
    c_q = BUILTIN_BALLS[ball].quadratic_drag_per_m(Air())
    c_l = BUILTIN_BALLS[ball].linear_drag_per_s(Air())
    g = np.asarray(plan.gravity_m_s2)

    def motion(_t, y):
        v = y[3:]
        return np.concatenate((v, g - (c_q * np.linalg.norm(v) + c_l) * v))

    flight = plan.h.flight_time_s
    end = solve_ivp(motion, (0.0, flight), np.concatenate((plan.release.ball_position_m,
                                                            plan.release.ball_velocity_m_s)),
                    rtol=1e-11, atol=1e-12).y[:3, -1]
    assert np.linalg.norm(end - target) < 1e-4


def test_a_moving_target_gets_a_drop_onto_its_catch_point(robot):
    start, velocity = np.array(DROP_TARGETS_M[1]), np.array([0.2, 0.0, 0.0])
    plan = plan_throw(robot, start, target_velocity_m_s=velocity)
    assert plan.found and plan.solver.method == "drop" and plan.status == "optimal"
    # The catch point is where the target is when the ball gets there...
    catch_time = plan.release.t_s + plan.h.flight_time_s
    np.testing.assert_allclose(plan.target_m, start + velocity * catch_time, atol=1e-12)
    # ...and the ball, let go at rest from the forward kinematics' release point, falls
    # onto it.
    flight = plan.h.flight_time_s
    assert np.linalg.norm(plan.release.ball_velocity_m_s) < 1e-5
    landing = (plan.release.ball_position_m + plan.release.ball_velocity_m_s * flight
               + np.asarray(plan.gravity_m_s2) * flight ** 2 / 2.0)
    np.testing.assert_allclose(landing, plan.target_m, atol=1e-9)
