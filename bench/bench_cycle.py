"""Benchmark: throws from a start state (issue 20): the integrated cycle against "plan the
free-start throw, then approach it with Ruckig", in the same run.

Seeded (q_pick, target) pairs: q_pick uniform in the middle half of every joint's range,
the target in bench_sim.py's region; the cycle returns to q_pick. For each pair both
plans are made with collision checks (the approach and return paths included); pairs
where either has no cycle are counted apart. Reported: the median of the integrated cycle
time over the fitted one, both medians, and the integrated planner's wall time (median,
p95).

Run:  python bench/bench_cycle.py [--n 100] [--robot powercube6] [--seed 31]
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
    args = parser.parse_args()
    robot = load_robot(args.robot)
    home = JointState(np.zeros(6))
    plan_cycle(robot, [1.0, 1.0, -1.0], home, home)  # compiled kernels loaded
    rng = np.random.default_rng(args.seed)
    rows, tried, missing = [], 0, 0
    while len(rows) < args.n and tried < 10 * args.n:
        tried += 1
        q = rng.uniform(0.5 * robot.position_lower_rad, 0.5 * robot.position_upper_rad)
        target = rng.uniform(REGION_LOW, REGION_HIGH)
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
            missing += 1
            continue
        rows.append((fitted.cycle_time_s, integrated.cycle_time_s, elapsed))
    a = np.array(rows)
    print(f"robot {args.robot}: {len(a)} pairs with both cycles ({missing} pairs where a "
          f"cycle collided or overran a limit, of {tried} tried)")
    print(f"  cycle time: fitted median {np.median(a[:, 0]):.3f} s, integrated "
          f"{np.median(a[:, 1]):.3f} s; integrated / fitted median "
          f"{np.median(a[:, 1] / a[:, 0]):.3f} (p90 {np.percentile(a[:, 1] / a[:, 0], 90):.3f})")
    print(f"  integrated planning time: median {1000 * np.median(a[:, 2]):.1f} ms, p95 "
          f"{1000 * np.percentile(a[:, 2], 95):.1f} ms")


if __name__ == "__main__":
    main()
