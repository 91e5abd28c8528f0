"""Benchmark: batched closed-form IK of the 7R arms given their redundancy parameter (all
8 branches; numpy), against the compiled 6R IK of the UR5 in the same run.

Poses: ball poses of random configurations within the limits; the parameter of each
(q7 for the Panda, the arm angle for the iiwa) from its generating configuration.
Reported: the median time per pose over ``--repeats`` runs, the ratio to the 6R IK, and
the share of poses whose generating configuration is among the branches (1e-6 rad).

Run:  python bench/bench_ik_redundant.py [--n 100000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _timing import median_seconds  # noqa: E402

from throwplan.kinematics import AnalyticIK, RedundantIK, ball_pose  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402


def _poses(robot, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad,
                    size=(n, robot.n_joints))
    return q, ball_pose(robot, q)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    ur5 = load_robot("ur5")
    _, ur5_poses = _poses(ur5, args.n, 0)
    ur5_ik = AnalyticIK(ur5)
    t_base = median_seconds(lambda: ur5_ik.solve(ur5_poses), args.repeats)
    print(f"N = {args.n} poses, median of {args.repeats} runs, one core")
    print(f"  ur5    (6R, compiled)      {t_base / args.n * 1e6:7.3f} us/pose  (baseline)")
    for name in ("panda", "iiwa14"):
        robot = load_robot(name)
        ik = RedundantIK(robot)
        q, poses = _poses(robot, args.n, 1)
        parameter = ik.parameter_of(q)
        seconds = median_seconds(lambda: ik.solve(poses, parameter), args.repeats)
        solutions = ik.solve(poses, parameter)
        gap = np.abs((solutions.q_rad - q[:, None] + np.pi) % (2 * np.pi) - np.pi).max(axis=2)
        recovered = float(np.mean(gap.min(axis=1) < 1e-6))
        print(f"  {name:6s} (7R, {ik.parameter_name:13s}) {seconds / args.n * 1e6:7.3f} us/pose"
              f"  ratio {seconds / t_base:5.2f}  recovered {recovered:.5f}"
              f"  valid branches/pose {solutions.n_valid.mean():.2f}")


if __name__ == "__main__":
    main()
