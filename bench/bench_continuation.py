"""Benchmark: plans started from an azimuth table against plans without one, on
bench_optimality.py's targets.

Builds an azimuth table (:mod:`throwplan.plan.continuation`) over the (radius, height)
range of bench_optimality.py's region at ``--spacing``, then plans the same seeded
targets as bench_optimality.py (the first ``--n`` with a plan without a table) without one
(``azimuth_table=False``: a built-in arm's own table left out) and from the built one
(``plan_throw(..., table=table)``), in alternating order. The best known per
target is the least of those two, seeds 1 and 2 and an exhaustive run (60 local starts,
40 000 samples). Reports the build time and cells, the share within 0.1 % of the best
known, seed agreement, and the planning medians (the table look-up included).

Run:  python bench/bench_continuation.py [--robot powercube6] [--n 40] [--seed 1717]
          [--spacing 0.05] [--azimuth -60 0 60]
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bench_optimality import REGION_HIGH, REGION_LOW  # noqa: E402
from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.plan.continuation import DEFAULT_AZIMUTHS_RAD, build_azimuth_table  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m  # noqa: E402

MAX_CELLS = 20_000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n", type=int, default=40, help="targets with a plan without a table")
    parser.add_argument("--seed", type=int, default=1717, help="seed of the targets")
    parser.add_argument("--spacing", type=float, default=0.05, help="table grid step, m")
    parser.add_argument("--azimuth", type=float, nargs="+",
                        default=[math.degrees(a) for a in DEFAULT_AZIMUTHS_RAD],
                        help="the table's layers, deg")
    args = parser.parse_args()
    robot = load_robot(args.robot)
    plan_throw(robot, [1.0, 1.0, -1.0])
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    low, high = REGION_LOW * scale, REGION_HIGH * scale
    # The region's (r, z) range: r from the box's nearest x to its farthest corner.
    r_max = math.hypot(max(abs(low[0]), abs(high[0])), max(abs(low[1]), abs(high[1])))
    radius = np.arange(max(low[0], 0.0), r_max + args.spacing, args.spacing)
    height = np.arange(low[2], high[2] + args.spacing / 2, args.spacing)
    if radius.size * height.size * len(args.azimuth) > MAX_CELLS:
        raise SystemExit(f"{radius.size * height.size * len(args.azimuth)} cells; at most "
                         f"{MAX_CELLS}: a larger --spacing or fewer --azimuth")
    start = time.perf_counter()
    table = build_azimuth_table(robot, radius, height,
                                azimuth_rad=np.radians(sorted(args.azimuth)))
    build_s = time.perf_counter() - start
    print(f"{robot.name}: table of {len(args.azimuth)} x {radius.size} x {height.size} cells (r {radius[0]:.2f}.."
          f"{radius[-1]:.2f} m, z {height[0]:.2f}..{height[-1]:.2f} m, step {args.spacing:g} "
          f"m) built in {build_s:.0f} s, {table.cells_found} with a throw")
    start_of = {"no table": lambda seed: {"options": PlannerOptions(seed=seed,
                                                                   azimuth_table=False)},
                "table": lambda seed: {"options": PlannerOptions(seed=seed), "table": table}}
    rng = np.random.default_rng(args.seed)
    gaps = {"no table": [], "table": []}
    times = {"no table": [], "table": []}
    agree = {"no table": [], "table": []}
    tried = 0
    while len(gaps["no table"]) < args.n:
        target = rng.uniform(low, high)
        tried += 1
        plans, elapsed = {}, {}
        for kind in (("no table", "table") if tried % 2 else ("table", "no table")):
            begin = time.perf_counter()
            plans[kind] = plan_throw(robot, target, **start_of[kind](0))
            elapsed[kind] = time.perf_counter() - begin
        if not plans["no table"].found:
            continue
        seeds = {kind: [plan_throw(robot, target, **start_of[kind](s)) for s in (1, 2)]
                 for kind in gaps}
        exhaustive = plan_throw(robot, target, options=PlannerOptions(
            local_starts=60, global_samples=40_000))
        values = [p.objective.total for p in [*plans.values(), *seeds["no table"],
                                              *seeds["table"], exhaustive] if p.found]
        best = min(values)
        for kind in gaps:
            plan = plans[kind]
            gaps[kind].append((plan.objective.total - best) / abs(best) if plan.found
                              else np.inf)
            times[kind].append(elapsed[kind])
            trio = np.array([p.objective.total if p.found else np.inf
                             for p in [plan, *seeds[kind]]])
            agree[kind].append(bool(np.all(np.abs(trio - trio.min()) <= 1e-3 * abs(best))))
    print(f"  {args.n} targets with a plan without a table of {tried} seeded targets "
          f"(bench_optimality.py's, seed {args.seed})")
    g_none, g_table = np.array(gaps["no table"]), np.array(gaps["table"])
    print(f"  table-started against no table, target by target: {np.sum(g_table < g_none - 1e-3)}"
          f" better by > 0.1 % of the best known, {np.sum(g_table > g_none + 1e-3)} worse, "
          f"{np.sum(~np.isfinite(g_table))} without a throw (no table: none, by selection)")
    for kind, label in (("no table", "plans without a table"), ("table", "table-started plans")):
        g, t = np.array(gaps[kind]), 1000 * np.array(times[kind])
        print(f"  {label}: within 0.1 % of the best known {np.mean(g <= 1e-3):.0%}, gap p90 "
              f"{100 * np.quantile(g, 0.9):.2f} %, worst {100 * g.max():.2f} %; seeds 0, 1, 2 "
              f"agree {np.mean(agree[kind]):.0%}; planning median {np.median(t):.1f} ms, "
              f"p95 {np.quantile(t, 0.95):.1f} ms")


if __name__ == "__main__":
    main()
