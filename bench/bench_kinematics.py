"""Benchmark: batched analytic IK (all branches) and FK + Jacobian, one core.

Baseline in the same run: Pinocchio's forward kinematics + frame Jacobian called per
configuration from Python (FK+J), and the same per-pose loop through throwplan's own IK
called one pose at a time (IK; Pinocchio has no analytic IK). Also the IK's vectorised
atan2 pass against a compiled loop of libm atan2 calls (what the IK made before) and
numpy's arctan2 on the same pairs.

Run:  python bench/bench_kinematics.py [--n 200000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import math
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba as nb  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from _timing import median_seconds  # noqa: E402

from throwplan.kinematics import AnalyticIK, ball_pose, ball_pose_and_jacobian  # noqa: E402
from throwplan.kinematics._vecmath import atan2_batch  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.robot.pinocchio_model import BALL_FRAME, to_pinocchio  # noqa: E402


@nb.njit(cache=True)
def _libm_atan2(y, x, out):
    for k in range(y.shape[0]):
        out[k] = math.atan2(y[k], x[k])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000)
    parser.add_argument("--n-baseline", type=int, default=5_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    robot = load_robot()
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(args.n, 6))
    poses = ball_pose(robot, q)
    ik = AnalyticIK(robot)

    t_ik = median_seconds(lambda: ik.solve(poses), args.repeats)
    t_fkj = median_seconds(lambda: ball_pose_and_jacobian(robot, q), args.repeats)

    nb = args.n_baseline
    model, data = to_pinocchio(robot)
    ball_id = model.getFrameId(BALL_FRAME)

    def pinocchio_loop():
        for k in range(nb):
            pin.framesForwardKinematics(model, data, q[k])
            pin.computeFrameJacobian(model, data, q[k], ball_id, pin.LOCAL_WORLD_ALIGNED)

    def ik_loop():
        for k in range(nb):
            ik.solve(poses[k])

    sines, cosines = rng.normal(size=(2, 48 * 20_000))
    angles = np.empty_like(sines)
    t_atan2 = median_seconds(lambda: atan2_batch(sines, cosines, angles), args.repeats)
    _libm_atan2(sines, cosines, angles)
    t_libm_atan2 = median_seconds(lambda: _libm_atan2(sines, cosines, angles), args.repeats)
    t_np_atan2 = median_seconds(lambda: np.arctan2(sines, cosines, out=angles), args.repeats)

    t_pin = median_seconds(pinocchio_loop, max(3, args.repeats // 2))
    t_ik_loop = median_seconds(ik_loop, max(3, args.repeats // 2))

    ik_rate = args.n / t_ik
    fkj_rate = args.n / t_fkj
    print(f"batch size {args.n}, median of {args.repeats} runs, one core")
    print(f"IK, all {ik.n_candidates} branches : {ik_rate / 1e6:7.3f} M poses/s  "
          f"({1e6 * t_ik / args.n:.3f} us/pose)")
    print(f"  per-pose Python loop     : {nb / t_ik_loop / 1e6:7.3f} M poses/s  "
          f"-> batch is {ik_rate / (nb / t_ik_loop):.0f}x")
    print(f"  atan2 pass               : {1e9 * t_atan2 / sines.size:7.2f} ns/angle, "
          f"libm loop {1e9 * t_libm_atan2 / sines.size:.2f}, "
          f"numpy arctan2 {1e9 * t_np_atan2 / sines.size:.2f} ns/angle")
    print(f"FK + Jacobian (ball)       : {fkj_rate / 1e6:7.3f} M configs/s "
          f"({1e6 * t_fkj / args.n:.3f} us/config)")
    print(f"  Pinocchio per-config loop: {nb / t_pin / 1e6:7.3f} M configs/s "
          f"-> batch is {fkj_rate / (nb / t_pin):.0f}x")


if __name__ == "__main__":
    main()
