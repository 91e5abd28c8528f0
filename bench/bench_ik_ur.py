"""Benchmark: batched closed-form IK of the UR family (all 8 branches), one core, against
eaik in the same run.

Ours: ``AnalyticIK(ur5).solve`` on N poses (flange poses of random one-turn
configurations, ball frame as in the built-in ``ur5``). eaik (subproblem decomposition,
C++): its batched call ``IK_batched`` on the same flange poses with one thread, and its
one-pose call ``IK`` from a Python loop. Completeness on the same poses: every exact
solution eaik returns is among ours (1e-6 rad), and our count of solutions.

Then the OPW-type solver's rate on a KUKA KR 6-like arm.

Run:  python bench/bench_ik_ur.py [--n 1000000] [--n-baseline 100000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _timing import median_seconds  # noqa: E402
from eaik.IK_DH import DhRobot  # noqa: E402

from throwplan.kinematics import AnalyticIK, ball_pose  # noqa: E402
from throwplan.robot import load_robot, robot_from_mapping  # noqa: E402

# The UR5's published standard DH rows (Universal Robots), the arm of ur5_robot.urdf.
UR5_DH_ALPHA = np.array([np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0])
UR5_DH_A = np.array([0, -0.425, -0.39225, 0, 0, 0])
UR5_DH_D = np.array([0.089159, 0, 0, 0.10915, 0.09465, 0.0823])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--n-baseline", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    robot = load_robot("ur5")
    ik = AnalyticIK(robot)
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(args.n, 6))
    poses = ball_pose(robot, q)
    t_ours = median_seconds(lambda: ik.solve(poses), args.repeats)

    # eaik's frames: the DH base is the URDF's "base" link (base_link turned by pi about
    # z), its end frame a fixed turn of our frame 6; the joint zeros are the same. The
    # fixed end transform comes from q = 0 and is checked at a random q.
    dh = DhRobot(UR5_DH_ALPHA, UR5_DH_A, UR5_DH_D)
    base_turn = np.diag([-1.0, -1.0, 1.0, 1.0])
    to_frame6 = np.linalg.inv(robot.transform_ball_to_flange)
    frame6 = poses[: args.n_baseline] @ to_frame6
    zero = ball_pose(robot, np.zeros(6)) @ to_frame6
    end = np.linalg.inv(base_turn @ zero) @ dh.fwdKin(np.zeros(6))
    dh_poses = base_turn[None] @ frame6 @ end[None]
    assert np.abs(dh.fwdKin(q[0]) - dh_poses[0]).max() < 1e-9, "eaik's frames differ from ours"

    t_batched = median_seconds(lambda: dh.IK_batched(dh_poses, 1), max(1, args.repeats // 2))
    n_loop = min(args.n_baseline, 20_000)
    t_loop = median_seconds(lambda: [dh.IK(dh_poses[k]) for k in range(n_loop)], 1)

    ours = ik.solve(poses[: args.n_baseline])
    missing = found = 0
    for k, result in enumerate(dh.IK_batched(dh_poses, 1)):
        for solution, ls in zip(result.Q, result.is_LS):
            if ls:
                continue
            found += 1
            gap = np.abs(((ours.q_rad[k] - solution) + np.pi) % (2 * np.pi) - np.pi)
            gap = gap.max(axis=1)
            gap[~ours.valid[k]] = np.inf
            missing += gap.min() > 1e-6

    rate_ours = args.n / t_ours
    rate_batched = args.n_baseline / t_batched
    rate_loop = n_loop / t_loop
    print(f"UR5 IK, all branches, one core, N = {args.n} (eaik on {args.n_baseline}):")
    print(f"  throwplan AnalyticIK.solve   {rate_ours:12.0f} poses/s  "
          f"({1e9 * t_ours / args.n:.0f} ns/pose)")
    print(f"  eaik IK_batched (1 thread)   {rate_batched:12.0f} poses/s  "
          f"ratio {rate_ours / rate_batched:.1f}x")
    print(f"  eaik IK, one pose per call   {rate_loop:12.0f} poses/s  "
          f"ratio {rate_ours / rate_loop:.1f}x")
    print(f"  completeness: eaik found {found} exact solutions, {missing} missing from ours; "
          f"ours {int(ours.n_valid.sum())}")

    # The OPW-type solver on a KUKA KR 6 R900-like arm (MDH rows), the same N.
    kuka = _kuka_like(robot)
    opw = AnalyticIK(kuka)
    q = rng.uniform(-np.pi, np.pi, size=(args.n, 6))
    poses = ball_pose(kuka, q)
    t_opw = median_seconds(lambda: opw.solve(poses), args.repeats)
    print(f"OPW-type IK ({opw.solver.name}, KUKA KR 6-like), all branches, one core: "
          f"{args.n / t_opw:12.0f} poses/s ({1e9 * t_opw / args.n:.0f} ns/pose)")


def _kuka_like(template):
    """A KUKA KR 6 R900-like arm (OPW a1 = 0.025, a2 = -0.035, c1 = 0.4, c2 = 0.455,
    c3 = 0.42, c4 = 0.08) with the template's other data, one-turn joints."""
    data = template.description.model_dump()
    rows = [(0, 0, 0.4), (-90, 0.025, 0), (0, 0.455, 0), (-90, 0.035, 0.42), (90, 0, 0),
            (-90, 0, 0.08)]
    for joint, (alpha, a, d) in zip(data["joints"], rows):
        joint["mdh"] = {"alpha_deg": alpha, "a_m": a, "d_m": d, "theta_offset_deg": 0.0}
        joint["position_limits_deg"] = [-180.0, 180.0]
    data["name"], data["collision_boxes"], data["disabled_collision_pairs"] = "kuka_like", [], []
    data["release_centre_m"] = None
    return robot_from_mapping(data)


if __name__ == "__main__":
    main()
