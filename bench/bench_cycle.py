"""Benchmark: throws from a start state (issue 20): the integrated cycle against "plan the
free-start throw, then approach it with Ruckig", in the same run.

Seeded (q_pick, target) pairs: q_pick uniform in [S lower, S upper] for every joint (S =
``--spread``, 0.5 by default), the target in bench_sim.py's region (or ``--region``); the
cycle returns to q_pick. For each pair both plans are made with collision checks (the
approach and return paths included); pairs where either has no cycle are counted apart,
by which of the two was found. Reported: the median of the integrated cycle time over the
fitted one, both medians, and the integrated planner's wall time (median, p95).

Run:  python bench/bench_cycle.py [--n 100] [--robot powercube6] [--seed 31]
      [--region X0 Y0 Z0 X1 Y1 Z1] [--spread 0.5]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from throwplan.errors import InputError  # noqa: E402
from throwplan.plan.cycle import JointState, plan_cycle  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n", type=int, default=100, help="pairs with both cycles")
    parser.add_argument("--seed", type=int, default=31)
    parser.add_argument("--region", nargs=6, type=float, metavar=("X0", "Y0", "Z0", "X1",
                                                                   "Y1", "Z1"),
                        default=[*REGION_LOW, *REGION_HIGH], help="target box, m")
    parser.add_argument("--spread", type=float, default=0.5,
                        help="q_pick uniform in [S lower, S upper] for every joint "
                             "(limits scaled towards q = 0)")
    args = parser.parse_args()
    low, high = np.array(args.region[:3]), np.array(args.region[3:])
    robot = load_robot(args.robot)
    home = JointState(np.zeros(6))
    plan_cycle(robot, [1.0, 1.0, -1.0], home, home)  # compiled kernels loaded
    rng = np.random.default_rng(args.seed)
    rows, tried = [], 0
    missing = {(True, False): 0, (False, True): 0, (False, False): 0}
    while len(rows) < args.n and tried < 10 * args.n:
        tried += 1
        q = rng.uniform(args.spread * robot.position_lower_rad,
                        args.spread * robot.position_upper_rad)
        target = rng.uniform(low, high)
        state = JointState(q)
        try:
            fitted = plan_cycle(robot, target, state, state, objective="throw")
        except InputError:  # a start in collision: not a pair
            continue
        if not fitted.throw.found:
            continue
        start = time.perf_counter()
        integrated = plan_cycle(robot, target, state, state)
        elapsed = time.perf_counter() - start
        if not (fitted.found and integrated.found):
            missing[(fitted.found, integrated.found)] += 1
            continue
        rows.append((fitted.cycle_time_s, integrated.cycle_time_s, elapsed))
    a = np.array(rows)
    print(f"robot {args.robot}: {len(a)} pairs with both cycles, of {tried} tried; where a "
          f"cycle collided or overran a limit: only the fitted one found "
          f"{missing[True, False]}, only the integrated one {missing[False, True]}, neither "
          f"{missing[False, False]}")
    print(f"  cycle time: fitted median {np.median(a[:, 0]):.3f} s, integrated "
          f"{np.median(a[:, 1]):.3f} s; integrated / fitted median "
          f"{np.median(a[:, 1] / a[:, 0]):.3f} (p90 {np.percentile(a[:, 1] / a[:, 0], 90):.3f})")
    print(f"  integrated planning time: median {1000 * np.median(a[:, 2]):.1f} ms, p95 "
          f"{1000 * np.percentile(a[:, 2], 95):.1f} ms")


if __name__ == "__main__":
    main()
