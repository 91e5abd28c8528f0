"""Benchmark: knowledge-base build throughput and real-time query latency.

Builds the same grid twice (1 and 2 local workers, fresh files) and reports targets per
second and the scaling ratio; then times queries at seeded random targets inside the
region: the fast repaired answer and the refined one, against cold planning of a subset
in the same run; and the warm-started planner (``warm_plan``: the stored neighbours as
starts, a smaller global stage) against cold planning on the same targets: evaluations,
wall time and objective.

The fast answers' objectives are compared with the cold plans' on the same targets. A 7R
arm (``--robot iiwa14``) builds its base with its held joint searched, and its repairs
hold the joint where the neighbours' throws held it.

Run:  python bench/bench_kb.py [--robot powercube6] [--low X Y Z --high X Y Z]
          [--spacing 0.05] [--queries 1000] [--cold 30] [--warm 50] [--build-workers 1 2]
          [--keep kb.sqlite] [--no-ray] [--repair-holds 1 3 8]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from throwplan.collision import load_scene  # noqa: E402
from throwplan.kb import (  # noqa: E402
    KnowledgeBase,
    KnowledgePlanner,
    build,
    grid_targets,
    problem_of,
    warm_plan,
)
from throwplan.kb import query  # noqa: E402
from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.throw import ObjectiveWeights, ReleaseBounds  # noqa: E402

LOW = np.array([0.9, -0.2, -0.7])
HIGH = np.array([1.1, 0.2, -0.5])


def _latency(values) -> str:
    if not len(values):
        return "not timed"
    values = np.array(values) * 1e3
    return f"median {np.median(values):.2f} ms, p99 {np.quantile(values, 0.99):.2f} ms"


def _fast_answers(planner, queries):
    """Each query's fast answer: wall times (s), objectives (NaN: none found), how many
    were repaired from the base and how many solved by one SQP run from a neighbour."""
    times, objectives, repaired, solved = [], [], 0, 0
    for target in queries:
        start = time.perf_counter()
        plan = planner.plan(target)
        times.append(time.perf_counter() - start)
        repaired += plan.reason.startswith("repaired")
        solved += plan.solver.method == "kb-solve"
        objectives.append(plan.objective.total if plan.found else np.nan)
    return times, np.array(objectives), repaired, solved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacing", type=float, default=0.05)
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--refined", type=int, default=200)
    parser.add_argument("--cold", type=int, default=30)
    parser.add_argument("--warm", type=int, default=50)
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--low", type=float, nargs=3, default=LOW.tolist())
    parser.add_argument("--high", type=float, nargs=3, default=HIGH.tolist())
    parser.add_argument("--build-workers", type=int, nargs="+", default=[1, 2],
                        help="worker counts to build with (the last one's base is queried)")
    parser.add_argument("--keep", metavar="PATH",
                        help="keep the queried base at PATH; a base already there is "
                             "queried without building (its region must be --low/--high)")
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray executor's build")
    parser.add_argument("--repair-holds", type=int, nargs="+", default=[query.REPAIR_HOLDS],
                        help="a 7R base: compare these counts of held angles a repair tries")
    args = parser.parse_args()
    low, high = np.array(args.low), np.array(args.high)
    robot = load_robot(args.robot)
    problem = problem_of(robot, load_scene(), ObjectiveWeights(), ReleaseBounds.for_robot(robot))
    targets = grid_targets(low, high, args.spacing)
    folder = tempfile.mkdtemp()
    base = os.path.join(folder, f"kb{args.build_workers[-1]}.sqlite")
    if args.keep and os.path.exists(args.keep):
        base = args.keep
        print(f"{robot.name}: querying the base {base} (not built now)")
    else:
        rates = {}
        for workers in args.build_workers:
            path = args.keep if args.keep and workers == args.build_workers[-1] else \
                os.path.join(folder, f"kb{workers}.sqlite")
            with KnowledgeBase(path, problem) as kb:
                rates[workers] = build(kb, problem, targets, workers=workers,
                                       progress=None)["targets_per_s"]
        base = args.keep or base
        first = args.build_workers[0]
        print(f"{robot.name}: build of {len(targets)} targets (spacing {args.spacing} m): "
              + ", ".join(f"{w} worker(s) {rate:.2f} targets/s (scaling "
                          f"{rate / rates[first]:.2f})" for w, rate in rates.items()))
    try:
        if args.no_ray:
            raise ImportError
        import ray  # noqa: F401
    except ImportError:
        print("  (Ray executor not timed: pip install 'throwplan[distributed]', without --no-ray)")
    else:
        with KnowledgeBase(os.path.join(folder, "kb_ray.sqlite"), problem) as kb:
            stats = build(kb, problem, targets, workers=2, executor="ray", progress=None)
        print(f"  Ray executor, local instance of 2 CPUs (start-up included): "
              f"{stats['targets_per_s']:.1f} targets/s")
    with KnowledgeBase(base, problem, create=False) as kb:
        planner = KnowledgePlanner(kb, robot)
    rng = np.random.default_rng(3)
    queries = rng.uniform(low, high, size=(args.queries, 3))
    planner.plan(queries[0])
    if planner.held_joint is not None and len(args.repair_holds) > 1:
        # The held angles a 7R repair tries, compared on the same queries (the last kept).
        first = None
        for holds in args.repair_holds:
            query.REPAIR_HOLDS = holds
            times, objectives, count, _ = _fast_answers(planner, queries)
            first = objectives if first is None else first
            print(f"  REPAIR_HOLDS = {holds}: repaired {count}, median "
                  f"{np.median(times) * 1e3:.2f} ms, mean J {np.nanmean(objectives):.3f}; "
                  f"against {args.repair_holds[0]}: better {int(np.sum(objectives < first - 1e-9))}"
                  f", worse {int(np.sum(objectives > first + 1e-9))}")
    fast, fast_objective, repaired, solved = _fast_answers(planner, queries)
    found = int(np.sum(np.isfinite(fast_objective)))
    refined = []
    for target in queries[: args.refined]:
        start = time.perf_counter()
        planner.plan(target, refine=True)
        refined.append(time.perf_counter() - start)
    cold, cold_objective = [], []
    for i, target in enumerate(queries[: args.cold]):
        start = time.perf_counter()
        plan = plan_throw(robot, target, options=PlannerOptions(seed=i))
        cold.append(time.perf_counter() - start)
        cold_objective.append(plan.objective.total if plan.found else np.nan)
    nearest = planner.tree.query(queries)[0]
    print(f"{args.queries} queries inside the region: feasible {found}, repaired {repaired}, "
          f"solved by one SQP run from a neighbour {solved} (the rest fell back to "
          f"warm-started planning); worst distance to the nearest "
          f"stored target {nearest.max():.3f} m")
    print(f"  fast answer: {_latency(fast)}")
    print(f"  refined ({args.refined}): {_latency(refined)}")
    print(f"  cold planning ({args.cold}): {_latency(cold)}")
    ratio = np.array(fast_objective[: args.cold]) / np.array(cold_objective)
    both = np.isfinite(ratio)
    if both.any():
        print(f"  fast answer's objective / cold plan's, where both found ({both.sum()}): "
              f"median {np.median(ratio[both]):.4f}, max {ratio[both].max():.4f}; "
              f"fast only {int(np.sum(np.isfinite(fast_objective[: args.cold]) & ~both))}, "
              f"cold only {int(np.sum(np.isfinite(cold_objective) & ~both))}")
    if not args.warm:
        return
    runs = {"warm": ([], [], []), "cold": ([], [], [])}
    with KnowledgeBase(base, problem, create=False) as kb:
        for i, target in enumerate(queries[: args.warm]):
            for name in runs:
                start = time.perf_counter()
                plan = (warm_plan(kb, robot, target, seed=i, write_back=False) if name == "warm"
                        else plan_throw(robot, target, options=PlannerOptions(seed=i)))
                elapsed = time.perf_counter() - start
                evaluations, times, objectives = runs[name]
                evaluations.append(plan.solver.evaluations)
                times.append(elapsed)
                objectives.append(plan.objective.total if plan.found else np.nan)
    (we, wt, wo), (ce, ct, co) = runs["warm"], runs["cold"]
    print(f"warm start vs cold on {args.warm} targets: evaluations median {np.median(we):.0f} "
          f"vs {np.median(ce):.0f} ({np.median(ce) / np.median(we):.1f}x fewer), wall time "
          f"median {np.median(wt) * 1e3:.1f} vs {np.median(ct) * 1e3:.1f} ms "
          f"({np.median(ct) / np.median(wt):.1f}x); objective warm - cold median "
          f"{np.nanmedian(np.array(wo) - np.array(co)):+.3f}, warm better or equal on "
          f"{int(np.sum(np.array(wo) <= np.array(co) + 1e-9))}")


if __name__ == "__main__":
    main()
