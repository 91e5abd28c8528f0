"""Benchmark: a knowledge base of pick-and-throw cycles (issue 20, item 4) against cold
cycle planning, in the same run.

Builds a base of cycles from one start state (returning to it) over a grid, then plans
the cycle to seeded random targets inside the grid both ways: ``KnowledgePlanner.plan_cycle``
(the stored throws of the nearest targets among the starts) and ``plan_cycle`` cold.
Reported: cycles found each way, the median ratio of the cycle objectives (base / cold),
how many are better or worse by more than 0.1 %, and both median planning times.

Run:  python bench/bench_kb_cycle.py [--queries 20] [--spacing 0.2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import throwplan as tp  # noqa: E402
from throwplan.kb import KnowledgeBase, KnowledgePlanner, build, grid_targets, problem_of  # noqa: E402

START_DEG = [30.0, -100.0, -70.0, 0.0, 40.0, 0.0]
LOW, HIGH = np.array([0.8, -0.4, -1.0]), np.array([1.2, 0.4, -0.6])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=20)
    parser.add_argument("--spacing", type=float, default=0.2)
    args = parser.parse_args()
    robot = tp.load_robot("powercube6")
    start = tp.JointState(np.radians(START_DEG))
    problem = problem_of(robot, tp.load_scene(), tp.ObjectiveWeights(),
                         tp.ReleaseBounds.for_robot(robot), start, start)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "cycles.sqlite"
        targets = grid_targets(LOW, HIGH, args.spacing)
        with KnowledgeBase(path, problem) as kb:
            build(kb, problem, targets, progress=None)
            planner = KnowledgePlanner(kb)
        planner.plan_cycle((LOW + HIGH) / 2.0)  # kernels and caches warm
        rng = np.random.default_rng(1)
        rows = []
        for target in rng.uniform(LOW + 0.05, HIGH - 0.05, size=(args.queries, 3)):
            began = time.perf_counter()
            based = planner.plan_cycle(target)
            based_s = time.perf_counter() - began
            began = time.perf_counter()
            cold = tp.plan_cycle(robot, target, start, start)
            cold_s = time.perf_counter() - began
            rows.append((based.found, cold.found, based.cycle_objective, cold.cycle_objective,
                         based_s, cold_s))
    r = np.array(rows, dtype=float)
    both = (r[:, 0] == 1) & (r[:, 1] == 1)
    ratio = r[both, 2] / r[both, 3]
    print(f"base of {len(targets)} cycles from {START_DEG} deg and back, {args.queries} "
          f"queries: found {int(r[:, 0].sum())} from the base, {int(r[:, 1].sum())} cold")
    print(f"  cycle objective base / cold: median {np.median(ratio):.4f}; better by > 0.1 %: "
          f"{int((ratio < 0.999).sum())}, worse by > 0.1 %: {int((ratio > 1.001).sum())}")
    print(f"  planning time: base median {1000 * np.median(r[:, 4]):.1f} ms, cold median "
          f"{1000 * np.median(r[:, 5]):.1f} ms")


if __name__ == "__main__":
    main()
