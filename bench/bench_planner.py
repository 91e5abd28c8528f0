"""Benchmark: cold planning over seeded random targets, against the paper's method done plainly.

Ours: ``plan_throw`` (batched global stage, compiled SQP with batched forward differences).
Baseline, in the same run, on each of the first ``--n-baseline`` targets right after ours:
random multi-start SLSQP with SciPy's own finite differences on the scalar model (one h per
call), the best feasible and collision-free local result kept (the paper's binary
collision check of the optima), as the paper's fmincon set-up would do.
``--compare-solvers`` runs the compiled SQP, SciPy's SLSQP and trust-constr from the same
starts, for the choice of local solver.
``--robot ur5 --reference-starts 60`` plans another arm (targets in the region scaled in x
and y by its reach against powercube6's) and, right after ours on each target, a run with
60 local starts: ours is scored on the targets that run solves.

Run:  python bench/bench_planner.py [--n 100] [--n-baseline 20] [--compare-solvers]
      python bench/bench_planner.py --robot ur5 --n 200 --n-baseline 0 --reference-starts 60
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.optimize import NonlinearConstraint, minimize  # noqa: E402

from throwplan.collision import collision_model  # noqa: E402
from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.plan.optimize import _check_collisions, _ScaledProblem, rank_candidates  # noqa: E402
from throwplan.plan.sqp import solve_sqp  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.throw import ThrowModelOptions, ThrowProblem  # noqa: E402
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m  # noqa: E402

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])


def baseline_plan(robot, target, seed: int, starts: int):
    """Random multi-start SLSQP, SciPy finite differences, one candidate per call."""
    problem = ThrowProblem(robot, target)
    collisions = collision_model(robot)
    lower, upper = problem.bounds.lower, problem.bounds.upper
    rng = np.random.default_rng(seed)
    cache: dict[bytes, tuple[float, np.ndarray]] = {}

    def evaluate(h):
        key = h.tobytes()
        if key not in cache:
            e = problem.evaluate(h)
            cache.clear()
            cache[key] = (float(e.objective[0]), e.constraints[0])
        return cache[key]

    best = None
    for _ in range(starts):
        result = minimize(lambda h: evaluate(h)[0], rng.uniform(lower, upper), method="SLSQP",
                          bounds=list(zip(lower, upper)),
                          constraints=[{"type": "ineq", "fun": lambda h: evaluate(h)[1]}],
                          options={"maxiter": 100, "ftol": 1e-6})
        e = problem.evaluate(result.x)
        if not e.feasible[0] or (best is not None and e.objective[0] >= best):
            continue
        if _check_collisions(collisions, problem, e).collision_free:
            best = float(e.objective[0])
    return best


def compare_solvers(robot, targets) -> None:
    print("\nlocal solver comparison from the same global-stage starts, as the planner's local "
          "stage runs (quick model, the start's IK slot pinned):")
    for name in ("compiled SQP", "SLSQP", "trust-constr"):
        times, objectives, evaluations, iterations = [], [], [], []
        for i, target in enumerate(targets):
            problem = ThrowProblem(robot, target, options=ThrowModelOptions(current_check="quick"))
            options = PlannerOptions(seed=i)
            rng = np.random.default_rng(i)
            samples = rng.uniform(problem.bounds.lower, problem.bounds.upper, (4000, 8))
            order, _ = rank_candidates(problem, samples)
            branch = int(problem.evaluate(samples[order[0]]).branch[0])
            scaled = _ScaledProblem(problem, options, branch=branch)
            x0 = (samples[order[0]] - scaled.lower) / scaled.scale
            start = time.perf_counter()
            if name == "compiled SQP":
                result = solve_sqp(problem, x0, scaled.required, scaled.branch,
                                   options.finite_difference_step, options.max_iterations,
                                   options.tolerance)
                scaled.evaluations = result.evaluations
                iterations.append(result.iterations)
            elif name == "SLSQP":
                result = minimize(scaled.objective, x0, jac=scaled.gradient, method="SLSQP",
                                  bounds=[(0, 1)] * 8,
                                  constraints=[{"type": "ineq", "fun": scaled.constraints,
                                                "jac": scaled.constraint_jacobian}],
                                  options={"maxiter": 100, "ftol": 1e-6})
                iterations.append(result.nit)
            else:
                result = minimize(scaled.objective, x0, jac=scaled.gradient, method="trust-constr",
                                  bounds=[(0, 1)] * 8,
                                  constraints=[NonlinearConstraint(scaled.constraints, 0, np.inf,
                                                                   jac=scaled.constraint_jacobian)],
                                  options={"maxiter": 300})
                iterations.append(result.nit)
            times.append(time.perf_counter() - start)
            e = problem.evaluate(scaled.h_of(result.x), branch)
            objectives.append(e.objective[0] if e.feasible[0] else np.nan)
            evaluations.append(scaled.evaluations)
        print(f"  {name:12s} feasible {np.sum(np.isfinite(objectives))}/{len(targets)}, median "
              f"objective {np.nanmedian(objectives):.3f}, median time "
              f"{1e3 * np.median(times):.1f} ms, "
              f"median evaluations {np.median(evaluations):.0f}, "
              f"median {1e6 * np.median(np.array(times) / np.maximum(iterations, 1)):.0f} us "
              f"per iteration")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--n-baseline", type=int, default=20)
    parser.add_argument("--baseline-starts", type=int, default=10)
    parser.add_argument("--compare-solvers", action="store_true")
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--reference-starts", type=int, default=0,
                        help="also plan each target with this many local starts (0: no)")
    args = parser.parse_args()

    robot = load_robot(args.robot)
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    low, high = REGION_LOW * scale, REGION_HIGH * scale
    rng = np.random.default_rng(2026)
    targets = rng.uniform(low, high, size=(args.n, 3))
    plan_throw(robot, targets[0])  # compile
    nb = min(args.n_baseline, args.n)
    times, objectives, found, drops = [], [], [], []
    base_times, base_objectives = [], []
    reference_found, reference_objectives = [], []
    for i, target in enumerate(targets):
        start = time.perf_counter()
        plan = plan_throw(robot, target, options=PlannerOptions(seed=i))
        times.append(time.perf_counter() - start)
        found.append(plan.found)
        drops.append(plan.solver.method == "drop")
        objectives.append(plan.objective.total if plan.found else np.nan)
        if args.reference_starts:
            reference = plan_throw(robot, target, options=PlannerOptions(
                seed=i, local_starts=args.reference_starts))
            reference_found.append(reference.found)
            reference_objectives.append(reference.objective.total if reference.found
                                        else np.nan)
        if i < nb:
            # Right after ours on the same target, so that both see the same machine (its
            # speed drifts by tens of percent over a run).
            start = time.perf_counter()
            base_objectives.append(baseline_plan(robot, target, seed=i,
                                                 starts=args.baseline_starts))
            base_times.append(time.perf_counter() - start)
    times = np.array(times)
    print(f"{robot.name}: {args.n} targets in x {low[0]:.2f}..{high[0]:.2f}, y {low[1]:.2f}.."
          f"{high[1]:.2f}, z {low[2]}..{high[2]} m, one core")
    print(f"ours:     solved {np.sum(found)}/{args.n} ({np.mean(found):.1%}); wall time median "
          f"{np.median(times) * 1e3:.0f} ms, p95 {np.quantile(times, 0.95) * 1e3:.0f} ms; "
          f"median objective {np.nanmedian(objectives):.3f}")
    drops = np.array(drops)
    if drops.any():
        print(f"  drops (the ball let go at rest, J at its least): {drops.sum()}, median "
              f"{np.median(times[drops]) * 1e3:.1f} ms; the other plans' median "
              f"{np.median(times[~drops]) * 1e3:.1f} ms")
    if args.reference_starts:
        solvable = np.array(reference_found)
        ours_found = np.array(found)
        gap = np.array(objectives) - np.array(reference_objectives)
        both = solvable & ours_found
        print(f"reference: {args.reference_starts} local starts solve {solvable.sum()}/{args.n}; "
              f"ours solves {np.sum(ours_found & solvable)} of them "
              f"({np.mean(ours_found[solvable]):.1%}), in median "
              f"{np.median(times[solvable]) * 1e3:.0f} ms, p95 "
              f"{np.quantile(times[solvable], 0.95) * 1e3:.0f} ms; objective ours - reference "
              f"median {np.median(gap[both]):+.4f}, p95 {np.quantile(gap[both], 0.95):+.4f}; "
              f"ours solves {np.sum(ours_found & ~solvable)} it does not")
    if nb == 0:
        return

    solved = [o is not None for o in base_objectives]
    ours = np.array(objectives[:nb])
    theirs = np.array([np.nan if o is None else o for o in base_objectives])
    both = np.isfinite(ours) & np.isfinite(theirs)
    print(f"baseline: {args.baseline_starts}-start SLSQP, SciPy FD, scalar model, first {nb} "
          f"targets: solved {sum(solved)}/{nb}; wall time median {np.median(base_times):.2f} s")
    print(f"  same {nb} targets, ours: median {np.median(times[:nb]) * 1e3:.0f} ms -> "
          f"{np.median(base_times) / np.median(times[:nb]):.0f}x faster; objective ours - "
          f"baseline on {both.sum()} solved by both: median {np.median((ours - theirs)[both]):+.3f}, "
          f"ours better or equal on {np.sum(ours[both] <= theirs[both] + 1e-6)}")
    if args.compare_solvers:
        compare_solvers(robot, targets[:nb])


if __name__ == "__main__":
    main()
