"""Benchmark: how close default plans come to the best-known throw, and how much the
seed matters.

Seeded random targets in a region wider than bench_planner.py's; for each reachable
target (one that any of the runs below plans: the default's "no" on a target another run
plans counts as a miss): the default plan (seed 0), plans of seeds 1 and 2, a plan with
``mirror_branches`` and an exhaustive run (60 local starts, 40 000 global samples) in the
same command. The best-known objective of a target is the least of all five; the report
gives the share of targets whose default plan is within 0.1 % of it (and how many the
default answered "no"), the gap's p90 and worst, the share whose three seeds agree to 0.1 %,
and the planning times of the default and of ``mirror_branches``. With ``--compare
name=value`` (repeatable) each target is also planned with those options changed (the
two in alternating order), the best known is the least of all six, and the changed
options' share within 0.1 % and planning times are reported beside the default's. With
``--table FILE`` that second plan starts from the azimuth table in FILE instead of the
built-in one (``plan_throw(..., table=...)``; e.g. a shipped table before its polish:
``git show 9b4f0b3:src/throwplan/plan/data/azimuth/ur5.json > ur5_unpolished.json``).

Run:  python bench/bench_optimality.py [--robot powercube6] [--n 40] [--seed 1717]
          [--compare screened_branches=0] [--table FILE]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bench_options import _setting  # noqa: E402
from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.plan.continuation import AzimuthTable  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m  # noqa: E402

REGION_LOW = np.array([0.3, -1.6, -1.0])
REGION_HIGH = np.array([1.8, 1.6, 0.5])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n", type=int, default=40, help="reachable targets")
    parser.add_argument("--seed", type=int, default=1717, help="seed of the targets")
    parser.add_argument("--compare", dest="changes", type=_setting, action="append",
                        default=[], metavar="NAME=VALUE",
                        help="a PlannerOptions field to change on a second plan per target")
    parser.add_argument("--table", help="an azimuth table file the second plan starts from")
    args = parser.parse_args()
    changes = dict(args.changes)
    table = AzimuthTable.read(args.table) if args.table else None
    compared = bool(changes) or table is not None
    label = ", ".join([*(f"{k}={v}" for k, v in changes.items()),
                       *([f"table {args.table}"] if table is not None else [])])

    def plan_changed(target):
        return plan_throw(robot, target, options=PlannerOptions(**changes), table=table)
    robot = load_robot(args.robot)
    plan_throw(robot, [1.0, 1.0, -1.0])
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    rng = np.random.default_rng(args.seed)
    gaps, agree, times, mirror_gaps, mirror_times = [], [], [], [], []
    changed_gaps, changed_times = [], []
    tried = missed = 0
    while len(gaps) < args.n:
        target = rng.uniform(REGION_LOW * scale, REGION_HIGH * scale)
        tried += 1
        changed = changed_elapsed = None
        if compared and tried % 2 == 0:  # the changed plan first on every other target
            start = time.perf_counter()
            changed = plan_changed(target)
            changed_elapsed = time.perf_counter() - start
        start = time.perf_counter()
        default = plan_throw(robot, target)
        elapsed = time.perf_counter() - start
        exhaustive = plan_throw(robot, target, options=PlannerOptions(
            local_starts=60, global_samples=40_000))
        seeds = [default] + [plan_throw(robot, target, options=PlannerOptions(seed=s))
                             for s in (1, 2)]
        if not any(p.found for p in seeds + [exhaustive]):
            continue  # unreachable as far as any run knows
        missed += not default.found
        if compared and changed is None:
            start = time.perf_counter()
            changed = plan_changed(target)
            changed_elapsed = time.perf_counter() - start
        times.append(elapsed)
        start = time.perf_counter()
        mirrored = plan_throw(robot, target, options=PlannerOptions(mirror_branches=True))
        mirror_times.append(time.perf_counter() - start)
        values = [p.objective.total for p in seeds + [mirrored] + ([changed] if compared else [])
                  if p.found]
        if exhaustive.found:
            values.append(exhaustive.objective.total)
        best = min(values)
        gaps.append((default.objective.total - best) / abs(best) if default.found
                    else np.inf)
        mirror_gaps.append((mirrored.objective.total - best) / abs(best) if mirrored.found
                           else np.inf)
        if compared:
            changed_gaps.append((changed.objective.total - best) / abs(best) if changed.found
                                else np.inf)
            changed_times.append(changed_elapsed)
        seed_values = np.array([p.objective.total if p.found else np.inf for p in seeds])
        agree.append(np.all(seed_values <= seed_values.min() + 1e-3 * abs(best)))
    gaps, times = np.array(gaps), 1000 * np.array(times)
    mirror_gaps, mirror_times = np.array(mirror_gaps), 1000 * np.array(mirror_times)
    print(f"{robot.name}: {args.n} reachable targets of {tried} seeded targets in "
          f"{np.round(REGION_LOW * scale, 2).tolist()} .. {np.round(REGION_HIGH * scale, 2).tolist()} m")
    found = np.isfinite(gaps)
    print(f"  default within 0.1 % of the best known: {np.mean(gaps <= 1e-3):.1%} "
          f"({missed} answered no); of its plans, gap p90 "
          f"{100 * np.quantile(gaps[found], 0.9):.2f} %, worst {100 * gaps[found].max():.2f} %")
    print(f"  seeds 0, 1, 2 within 0.1 % of each other: {np.mean(agree):.0%}")
    print(f"  default planning time median {np.median(times):.1f} ms, p95 "
          f"{np.quantile(times, 0.95):.1f} ms")
    print(f"  mirror_branches: within 0.1 % {np.mean(mirror_gaps <= 1e-3):.0%}; gap p90 "
          f"{100 * np.quantile(mirror_gaps, 0.9):.2f} %; planning median "
          f"{np.median(mirror_times):.1f} ms, p95 {np.quantile(mirror_times, 0.95):.1f} ms")
    if compared:
        changed_gaps, changed_times = np.array(changed_gaps), 1000 * np.array(changed_times)
        print(f"  {label}: within 0.1 % {np.mean(changed_gaps <= 1e-3):.0%}; planning median "
              f"{np.median(changed_times):.1f} ms, p95 {np.quantile(changed_times, 0.95):.1f} ms "
              f"(default in the same run: {np.median(times):.1f} ms)")


if __name__ == "__main__":
    main()
