"""The compiled SQP against SciPy's SLSQP from the same starts, on seeded random targets."""

import numpy as np
import pytest
from scipy.optimize import minimize

from throwplan.errors import InputError
from throwplan.plan import PlannerOptions
from throwplan.plan.optimize import _ScaledProblem, rank_candidates
from throwplan.plan.sqp import (
    PLATEAU_PROGRESS,
    PLATEAU_VIOLATION,
    PLATEAU_WINDOWS,
    STALL_PROGRESS,
    STALL_VIOLATION,
    STALL_WINDOW,
    SqpStatus,
    solve_sqp,
)
from throwplan.throw import ThrowModelOptions, ThrowProblem

N_STARTS = 24
OPTIONS = PlannerOptions()


def _best_start(robot, target, rng):
    """The scaled quick problem on the IK slot of target's best of 2000 global samples,
    and that sample on the unit box."""
    problem = ThrowProblem(robot, target, options=ThrowModelOptions(current_check="quick"))
    samples = rng.uniform(problem.bounds.lower, problem.bounds.upper, (2000, 8))
    order, _ = rank_candidates(problem, samples)
    h0 = samples[order[0]]
    scaled = _ScaledProblem(problem, OPTIONS, None, int(problem.evaluate(h0).branch[0]))
    return scaled, (h0 - scaled.lower) / scaled.scale


def _run(scaled, x0, iterations=OPTIONS.max_iterations, stall_violation=np.inf,
         plateau_violation=np.inf, first_step=np.inf):
    return solve_sqp(scaled.problem, x0, scaled.required, scaled.branch,
                     OPTIONS.finite_difference_step, iterations, OPTIONS.tolerance,
                     stall_violation, plateau_violation, first_step)


def _summed_violation(scaled, x):
    return float(np.sum(np.maximum(-scaled._point(x)[1], 0.0)))


@pytest.fixture(scope="module")
def runs(robot):
    """(scaled problem, start x, ours, SciPy's) on N_STARTS targets' best global samples."""
    rng = np.random.default_rng(60)
    targets = rng.uniform([0.6, -1.2, -1.0], [1.4, 1.2, 0.0], size=(N_STARTS, 3))
    out = []
    for target in targets:
        scaled, x0 = _best_start(robot, target, rng)
        ours = _run(scaled, x0)
        theirs = minimize(scaled.objective, x0, jac=scaled.gradient, method="SLSQP",
                          bounds=[(0.0, 1.0)] * 8,
                          constraints=[{"type": "ineq", "fun": scaled.constraints,
                                        "jac": scaled.constraint_jacobian}],
                          options={"maxiter": OPTIONS.max_iterations, "ftol": OPTIONS.tolerance})
        out.append((scaled, x0, ours, theirs))
    return out


def test_a_bounded_first_step_keeps_the_first_iterate_near_a_feasible_start(robot):
    # From a feasible start d = 0 is feasible for the first QP, so its step d has
    # g.d + f |d|^2 / 2 <= 0 with the model f I, f = max(1, |g|_inf / s): |d|_2 <= 2 |g|_2
    # / f <= 2 sqrt(8) s, and the line search and the box only shorten it.
    step = 0.05
    bound = 2.0 * np.sqrt(8.0) * step * (1.0 + 1e-9)
    rng = np.random.default_rng(61)
    starts = [_best_start(robot, target, rng)
              for target in rng.uniform([0.6, -1.2, -1.0], [1.4, 1.2, 0.0], size=(60, 3))]
    feasible = [(scaled, x0) for scaled, x0 in starts if _summed_violation(scaled, x0) == 0.0]
    assert len(feasible) >= 8
    bounded = [np.linalg.norm(_run(scaled, x0, 1, first_step=step).x - x0)
               for scaled, x0 in feasible]
    free = [np.linalg.norm(_run(scaled, x0, 1).x - x0) for scaled, x0 in feasible]
    assert max(bounded) <= bound
    # SLSQP's identity model goes further: the bound binds.
    assert np.median(free) > 3.0 * np.median(bounded)
    # Unbounded is the default, bitwise; a bound that is not positive is refused.
    scaled, x0 = feasible[0]
    np.testing.assert_array_equal(_run(scaled, x0).x, solve_sqp(
        scaled.problem, x0, scaled.required, scaled.branch, OPTIONS.finite_difference_step,
        OPTIONS.max_iterations, OPTIONS.tolerance).x)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match="first_step"):
            _run(scaled, x0, first_step=bad)


def test_converged_results_satisfy_every_constraint(runs):
    converged = [(scaled, ours) for scaled, _, ours, _ in runs if ours.converged]
    assert len(converged) >= 0.75 * N_STARTS
    for scaled, ours in converged:
        _, margins = scaled._point(ours.x)
        assert margins.min() >= -1e-6
        assert np.all((ours.x >= 0.0) & (ours.x <= 1.0))


def test_objectives_match_scipy_where_both_converge(runs):
    differences = []
    for scaled, _, ours, theirs in runs:
        if ours.converged and theirs.success:
            differences.append(scaled._point(ours.x)[0] - scaled._point(theirs.x)[0])
    differences = np.array(differences)
    assert differences.size >= 0.6 * N_STARTS
    # From the same start the two mostly reach the same KKT point; where they part, to
    # different local optima, neither is better on the whole.
    same = np.abs(differences) <= 1e-4 * 30.0
    assert same.mean() >= 0.6
    assert np.median(differences) <= 1e-6


def test_deterministic(runs):
    scaled, x0, ours, _ = runs[0]
    again = _run(scaled, x0)
    assert np.array_equal(again.x, ours.x) and again.status == ours.status
    assert again.evaluations == ours.evaluations


@pytest.fixture(scope="module")
def far_runs(robot):
    """(scaled problem, start x, run with the stall rule) from the best global samples of
    seeded targets far beyond the arm's throws (bench_no_throw.py's box, its far corners)."""
    rng = np.random.default_rng(61)
    targets = rng.uniform([2.0, -2.5, 1.0], [2.5, 2.5, 2.0], size=(12, 3))
    out = []
    for target in targets:
        scaled, x0 = _best_start(robot, target, rng)
        out.append((scaled, x0, _run(scaled, x0, stall_violation=STALL_VIOLATION)))
    return out


def _violation_after(scaled, x0, iterations):
    return _summed_violation(scaled, _run(scaled, x0, iterations, STALL_VIOLATION).x)


def test_a_run_far_from_feasible_that_stops_progressing_ends_as_stalled(far_runs):
    stalled = [(scaled, x0, run) for scaled, x0, run in far_runs
               if run.status is SqpStatus.STALLED]
    assert len(stalled) >= len(far_runs) // 2
    for scaled, x0, run in stalled:
        # A run is a prefix of any longer one (deterministic), so the look that stopped it
        # is reproduced by stopping at the iteration limits of the two looks.
        assert run.iterations % STALL_WINDOW == 0 and run.iterations >= 2 * STALL_WINDOW
        now = _violation_after(scaled, x0, run.iterations)
        before = _violation_after(scaled, x0, run.iterations - STALL_WINDOW)
        assert now == pytest.approx(_summed_violation(scaled, run.x))
        assert now > STALL_VIOLATION and now > (1.0 - STALL_PROGRESS) * before


def test_the_stall_rule_ends_only_runs_that_would_end_infeasible(runs, far_runs):
    # The oracle: the same runs without the rule (the default, stall_violation = inf).
    # Where the rule stopped one, the full run ends infeasible too; every other run is
    # the same. The planner's region's runs are the fixture's, made without the rule.
    for scaled, x0, free, _ in runs:
        ruled = _run(scaled, x0, stall_violation=STALL_VIOLATION)
        assert np.array_equal(free.x, ruled.x) and free.status == ruled.status
    for scaled, x0, ruled in far_runs:
        free = _run(scaled, x0)
        assert free.status is not SqpStatus.STALLED
        if ruled.status is SqpStatus.STALLED:
            assert _summed_violation(scaled, free.x) > 0.0
            assert ruled.iterations < free.iterations
        else:
            assert np.array_equal(free.x, ruled.x) and free.status == ruled.status


@pytest.fixture(scope="module")
def plateau_runs(robot):
    """(scaled problem, start x, run with the plateau rule) from the best global samples of
    seeded targets of bench_no_throw.py's box (most beyond the arm's throws, some near)."""
    rng = np.random.default_rng(62)
    targets = rng.uniform([-2.5, -2.5, -1.0], [2.5, 2.5, 2.0], size=(24, 3))
    out = []
    for target in targets:
        scaled, x0 = _best_start(robot, target, rng)
        out.append((scaled, x0, _run(scaled, x0, plateau_violation=PLATEAU_VIOLATION)))
    return out


def test_a_run_that_stands_still_off_feasible_ends_on_its_plateau(plateau_runs):
    ended = [(scaled, x0, run) for scaled, x0, run in plateau_runs
             if run.status is SqpStatus.PLATEAU]
    assert len(ended) >= 4
    for scaled, x0, run in ended:
        # The looks that stopped it, reproduced by stopping at their iteration limits (a run
        # is a prefix of any longer one): PLATEAU_WINDOWS windows in a row moved neither
        # the violation nor the objective by more than PLATEAU_PROGRESS.
        assert run.iterations % STALL_WINDOW == 0
        assert run.iterations >= (PLATEAU_WINDOWS + 1) * STALL_WINDOW
        looks = [scaled._point(_run(scaled, x0, run.iterations - k * STALL_WINDOW).x)
                 for k in range(PLATEAU_WINDOWS + 1)]
        violations = [float(np.sum(np.maximum(-c, 0.0))) for _, c in looks]
        assert violations[0] == pytest.approx(_summed_violation(scaled, run.x))
        assert violations[0] > PLATEAU_VIOLATION
        for (f_now, _), (f_before, _), now, before in zip(looks, looks[1:], violations,
                                                          violations[1:]):
            assert abs(now - before) <= PLATEAU_PROGRESS * before
            assert abs(f_now - f_before) <= PLATEAU_PROGRESS * max(abs(f_before), 1.0)


def test_the_plateau_rule_ends_only_runs_that_would_end_infeasible(runs, plateau_runs):
    # The oracle: the same runs without the rule (plateau_violation = inf). Where the rule
    # stopped one, the full run ends infeasible too, at about the same violation; every
    # other run is the same, the planner's region's included.
    checked = [(scaled, x0, _run(scaled, x0, plateau_violation=PLATEAU_VIOLATION), free)
               for scaled, x0, free, _ in runs]
    checked += [(scaled, x0, ruled, _run(scaled, x0)) for scaled, x0, ruled in plateau_runs]
    for scaled, x0, ruled, free in checked:
        assert free.status is not SqpStatus.PLATEAU
        if ruled.status is SqpStatus.PLATEAU:
            assert ruled.iterations < free.iterations
            assert _summed_violation(scaled, free.x) > 0.0
            assert (_summed_violation(scaled, ruled.x)
                    <= 1.25 * _summed_violation(scaled, free.x))
        else:
            assert np.array_equal(free.x, ruled.x) and free.status == ruled.status
