"""Benchmark: 7R throws with the held joint optimised against the common practice of
holding it at mid-range, on seeded random targets (default options).

For each target: ``plan_throw(arm, target)`` (the held joint searched: joint 3 of the
iiwa14, joint 7 of the panda; ``plan.held_joint``) and the same arm with that joint held
at the middle of its range planned by the same 6R planner without caps. Every found redundant plan is re-checked densely
and independently (``check_plan`` on its plan file: the limits of every joint, the held
joint's torque by the 7R arm's own inverse dynamics, collisions, the landing point).
Reported: how many targets each solves, the median objective improvement where both
solve, the fraction only the redundant formulation solves, the planning times (median,
p95; and apart for the targets with a throw and those without), the re-check's pass
count and the worst landing error.

Run:  python bench/bench_redundant.py [--robot iiwa14|panda] [--n 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import throwplan as tp
from throwplan.plan.io import plan_to_dict
from throwplan.plan.redundant import held_joint_of, plan_held
from throwplan.robot import lock_joint


def _targets(n, seed):
    rng = np.random.default_rng(seed)
    radius, azimuth = rng.uniform(0.5, 1.4, n), rng.uniform(-1.5, 1.5, n)
    return np.column_stack([radius * np.cos(azimuth), radius * np.sin(azimuth),
                            rng.uniform(-1.0, 0.3, n)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="iiwa14", choices=["iiwa14", "panda"])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    robot = tp.load_robot(args.robot)
    joint = held_joint_of(robot)
    mid = float(robot.position_lower_rad[joint - 1] + robot.position_upper_rad[joint - 1]) / 2
    tp.plan_throw(lock_joint(robot, joint, mid), tp.PAPER_TARGET_M)  # kernels loaded
    rows = []
    for k, target in enumerate(_targets(args.n, args.seed)):
        start = time.perf_counter()
        plan = tp.plan_throw(robot, target)
        t_redundant = time.perf_counter() - start
        start = time.perf_counter()
        baseline = plan_held(robot, target,
                             lambda arm, warm, caps: tp.plan_throw(arm, target), held_at_rad=mid)
        t_baseline = time.perf_counter() - start
        passed, landing = None, None
        if plan.found:
            check = tp.check_plan(plan_to_dict(plan))
            passed, landing = check.passed, check.landing_error_m
        rows.append((plan.found, plan.objective.total, t_redundant, baseline.found,
                     baseline.objective.total, t_baseline, passed, landing))
        print(f"{k:4d} {np.round(target, 3).tolist()} redundant {plan.found!s:5} "
              f"{plan.objective.total:8.4f} ({t_redundant * 1e3:6.0f} ms)  mid-range "
              f"{baseline.found!s:5} {baseline.objective.total:8.4f} ({t_baseline * 1e3:6.0f} ms)",
              flush=True)
    found = np.array([r[0] for r in rows])
    base_found = np.array([r[3] for r in rows])
    both = found & base_found
    gain = np.array([(r[4] - r[1]) / r[4] for r, b in zip(rows, both) if b])
    times = np.array([r[2] for r in rows])
    base_times = np.array([r[5] for r in rows])
    checks = [r[6] for r in rows if r[0]]
    landing = [r[7] for r in rows if r[0]]
    print(f"\n{robot.name}, joint {joint} held (mid-range {np.degrees(mid):.1f} deg); "
          f"{args.n} targets (seed {args.seed}): redundant solves {found.sum()}, mid-range "
          f"{base_found.sum()}, both {both.sum()}; only redundant {np.sum(found & ~base_found)} "
          f"({np.mean(found & ~base_found):.1%} of targets, "
          f"{np.sum(found & ~base_found) / max(1, found.sum()):.1%} of those it solves); "
          f"only mid-range {np.sum(~found & base_found)}")
    if gain.size:
        print(f"objective improvement where both solve: median {np.median(gain):.2%}, "
              f"mean {gain.mean():.2%}, max {gain.max():.2%}, min {gain.min():.2%}")
    print(f"planning time: redundant median {np.median(times) * 1e3:.0f} ms, p95 "
          f"{np.quantile(times, 0.95) * 1e3:.0f} ms; mid-range median "
          f"{np.median(base_times) * 1e3:.0f} ms, p95 {np.quantile(base_times, 0.95) * 1e3:.0f} ms "
          f"(ratio of medians {np.median(times) / np.median(base_times):.1f})")
    if found.any() and (~found).any():
        # The overall median sits among the solved targets' slower ones when a fifth or
        # more have no throw: each "no" pays every grid value's plan.
        print(f"redundant planning time by answer: {found.sum()} throws median "
              f"{np.median(times[found]) * 1e3:.0f} ms (p90 "
              f"{np.quantile(times[found], 0.9) * 1e3:.0f} ms), {(~found).sum()} 'no's median "
              f"{np.median(times[~found]) * 1e3:.0f} ms")
    if checks:
        print(f"dense re-check of the {len(checks)} redundant plans: {sum(checks)} passed; worst "
              f"landing error {1e3 * max(landing):.4f} mm")


if __name__ == "__main__":
    main()
