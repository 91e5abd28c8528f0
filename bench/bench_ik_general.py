"""Benchmark: the general 6R IK (elimination, all solutions; numpy) on random general
arms, random Pieper-type arms and powercube6 with its wrist moved 5 cm off its axis:
rate, completeness, and the oracles in the same run.

For each arm: the median time per pose over ``--repeats`` runs of ``--n-time`` poses;
on ``--n`` poses (random configurations) the share reported complete, the share whose
generating configuration is among the solutions (configurations with the ball
Jacobian's smallest singular value above 1e-4), the solutions per pose; on
``--n-oracle`` poses every solution a 300-start Newton solve finds (missing: not among
ours). For the first general arm, ik-geo's general 6R search (``gen_six_dof``, one pose
per call) on ``--n-ik-geo`` of the poses: its time per pose, and its solutions (refined
by Newton steps) against ours. For Pieper arms that eaik decomposes, eaik's solutions on
all ``--n`` poses against ours.

Run:  python bench/bench_ik_general.py [--n 100000] [--n-time 10000] [--n-oracle 100]
                                       [--n-ik-geo 100000]
"""

from __future__ import annotations

import argparse
import copy
import math
import time
from importlib import resources

import numpy as np
import yaml
from _timing import median_seconds

from throwplan.kinematics import GeneralIK, KinematicFamily, ball_pose, kinematic_family, link_frames
from throwplan.kinematics.ik_common import UNREACHABLE
from throwplan.robot import robot_from_mapping


def _mapping():
    text = (resources.files("throwplan.robot") / "data" / "powercube6.yaml").read_text()
    return copy.deepcopy(yaml.safe_load(text))


def _arm(alpha, a, d, name):
    data = _mapping()
    data.update(name=name, power_supplies=[], collision_boxes=[], release_centre_m=None)
    data["transform_ball_to_flange"] = {"translation_m": [0.01, -0.02, 0.08]}
    for i, joint in enumerate(data["joints"]):
        joint["mdh"] = {"alpha_deg": math.degrees(alpha[i]), "a_m": float(a[i]),
                        "d_m": float(d[i]), "theta_offset_deg": 0.0}
        joint["position_limits_deg"] = [-180.0, 180.0]
        joint["motor"] = None
        joint["torque_limit_nm"] = 100.0
    return robot_from_mapping(data)


def _arms(rng):
    arms = []
    for k in range(3):
        arms.append(_arm(rng.uniform(-math.pi, math.pi, 6), rng.uniform(-0.5, 0.5, 6),
                         rng.uniform(-0.5, 0.5, 6), f"general_{k}"))
    while len(arms) < 6:
        alpha = rng.choice([0.0, math.pi / 2, -math.pi / 2], 6)
        a = rng.uniform(0.1, 0.5, 6) * rng.choice([-1.0, 1.0], 6) * (rng.random(6) < 0.5)
        d = rng.uniform(0.05, 0.4, 6) * rng.choice([-1.0, 1.0], 6) * (rng.random(6) < 0.5)
        a = np.where(np.abs(np.sin(alpha)) < 1e-9, rng.uniform(0.1, 0.4, 6), a)
        robot = _arm(alpha, a, d, f"pieper_{len(arms) - 3}")
        if kinematic_family(robot) is KinematicFamily.PIEPER:
            try:
                GeneralIK(robot)
            except Exception:  # a degenerate draw: refused by name, draw again
                continue
            arms.append(robot)
    data = _mapping()
    data["name"] = "powercube6_wrist_offset"
    data["joints"][4]["mdh"]["d_m"] = 0.05
    arms.append(robot_from_mapping(data))
    return arms


def _jacobian(robot, q):
    frames = link_frames(robot, q)
    ball = frames[:, 5] @ robot.transform_ball_to_flange
    jac = np.zeros((len(q), 6, 6))
    for i in range(6):
        jac[:, :3, i] = np.cross(frames[:, i, :3, 2], ball[:, :3, 3] - frames[:, i, :3, 3])
        jac[:, 3:, i] = frames[:, i, :3, 2]
    return jac, ball


def _gap(candidates, q):
    return np.abs((candidates - q[..., None, :] + math.pi) % (2 * math.pi) - math.pi).max(-1)


def _newton(robot, pose, q, steps=60):
    """Distinct exact solutions damped Newton steps reach from the starts q."""
    for _ in range(steps):
        jac, ball = _jacobian(robot, q)
        err = np.concatenate([pose[:3, 3] - ball[:, :3, 3], 0.5 * sum(
            np.cross(ball[:, :3, c], pose[:3, c]) for c in range(3))], axis=1)
        jt = np.transpose(jac, (0, 2, 1))
        step = np.linalg.solve(jt @ jac + 1e-9 * np.eye(6), jt @ err[..., None])[..., 0]
        size = np.linalg.norm(step, axis=1, keepdims=True)
        q = q + step * np.minimum(1.0, 0.5 / np.maximum(size, 1e-300))
    exact = q[np.abs(ball_pose(robot, q) - pose).max(axis=(1, 2)) < 1e-10]
    distinct = []
    for s in exact:
        if not distinct or _gap(np.array(distinct), s).min() > 1e-6:
            distinct.append(s)
    return np.array(distinct).reshape(-1, 6)


def _missing(robot, solutions, k, theirs):
    """How many of theirs are not among our candidates of pose k: within 1e-6 rad, or
    1e-9 / sigma_min where the Jacobian is near singular (a pose met to 1e-10 leaves the
    joints that loose there)."""
    reached = (solutions.flags[k] & UNREACHABLE) == 0
    theirs = np.asarray(theirs).reshape(-1, 6)
    if not len(theirs):
        return 0
    sigma = np.linalg.svd(_jacobian(robot, theirs)[0], compute_uv=False)[:, -1]
    missing = 0
    for s, tol in zip(theirs, np.maximum(1e-6, 1e-9 / np.maximum(sigma, 1e-300))):
        gap = _gap(solutions.q_rad[k], s)
        gap[~reached] = np.inf
        missing += gap.min() > tol
    return missing


def _ik_geo(robot, poses, solutions):
    try:
        import ik_geo
    except ImportError:
        print("    ik-geo: not installed (pip install ik-geo)")
        return
    frames = link_frames(robot, np.zeros(6))
    ball0 = frames[5] @ robot.transform_ball_to_flange
    points = [frames[0][:3, 3]] + [frames[i + 1][:3, 3] - frames[i][:3, 3] for i in range(5)]
    twin = ik_geo.Robot.gen_six_dof([f[:3, 2].tolist() for f in frames],
                                    [p.tolist() for p in points]
                                    + [(ball0[:3, 3] - frames[5][:3, 3]).tolist()])
    start = time.perf_counter()
    answers = [twin.get_ik((p[:3, :3] @ ball0[:3, :3].T).T.tolist(), p[:3, 3].tolist())
               for p in poses]
    seconds = (time.perf_counter() - start) / len(poses)
    found = missing = 0
    for k, answer in enumerate(answers):
        if answer:
            theirs = _newton(robot, poses[k], np.array([q for q, _ in answer]), steps=10)
            found += len(theirs)
            missing += _missing(robot, solutions, k, theirs)
    ours = int(solutions.n_solutions[:len(poses)].sum())
    print(f"    ik-geo gen_six_dof on {len(poses)} poses: {seconds * 1e6:8.0f} us/pose; its "
          f"{found} solutions (Newton-refined), {missing} not among ours; ours {ours}")
    return seconds


def _eaik(robot, poses, solutions):
    try:
        from eaik.IK_HP import HPRobot
    except ImportError:
        return
    frames = link_frames(robot, np.zeros(6))
    axes = np.array([f[:3, 2] for f in frames])
    points = np.array([f[:3, 3] for f in frames])
    twin = HPRobot(axes, np.vstack([points[:1], np.diff(points, axis=0), np.zeros((1, 3))]))
    if not twin.hasKnownDecomposition():
        print("    eaik: no known decomposition")
        return
    fix = np.linalg.inv(twin.fwdKin(np.zeros(6))) @ frames[5]
    frame6 = poses @ np.linalg.inv(robot.transform_ball_to_flange)
    found = missing = 0
    for k, result in enumerate(twin.IK_batched(frame6 @ np.linalg.inv(fix), 1)):
        theirs = [s for s, ls in zip(result.Q, result.is_LS) if not ls]
        found += len(theirs)
        if solutions.complete[k]:
            missing += _missing(robot, solutions, k, theirs)
    print(f"    eaik: {found} solutions on {len(poses)} poses, {missing} not among ours "
          "(complete poses)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--n-time", type=int, default=10_000)
    parser.add_argument("--n-oracle", type=int, default=100)
    parser.add_argument("--n-ik-geo", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"N = {args.n} poses per arm (timing: {args.n_time}, median of {args.repeats}; "
          f"Newton oracle: {args.n_oracle} poses x 300 starts)")
    for index, robot in enumerate(_arms(rng)):
        start = time.perf_counter()
        ik = GeneralIK(robot)
        setup = time.perf_counter() - start
        q = rng.uniform(-math.pi, math.pi, (args.n, 6))
        poses = ball_pose(robot, q)
        seconds = median_seconds(lambda: ik.solve(poses[:args.n_time]), args.repeats)
        solutions = ik.solve(poses)
        reached = (solutions.flags & UNREACHABLE) == 0
        gap = _gap(solutions.q_rad, q)
        gap[~reached] = np.inf
        sigma = np.linalg.svd(_jacobian(robot, q)[0], compute_uv=False)[:, -1]
        regular = sigma > 1e-4
        recovered = np.mean(gap.min(axis=1)[regular] < 1e-6)
        oracle_found = oracle_missing = 0
        for k in range(args.n_oracle):
            theirs = _newton(robot, poses[k], rng.uniform(-math.pi, math.pi, (300, 6)))
            oracle_found += len(theirs)
            oracle_missing += _missing(robot, solutions, k, theirs)
        print(f"  {robot.name:24s} ({kinematic_family(robot).name.lower()}, {len(ik.splits)} "
              f"good splits, set-up {setup:.2f} s): {seconds / args.n_time * 1e6:6.0f} us/pose, "
              f"complete {solutions.complete.mean():.5f}, recovered {recovered:.5f}, "
              f"solutions/pose {solutions.n_solutions.mean():.2f} (max "
              f"{solutions.n_solutions.max()}); Newton: {oracle_found} found, "
              f"{oracle_missing} missing")
        if index == 0:
            baseline = _ik_geo(robot, poses[:args.n_ik_geo], solutions)
            if baseline:
                print(f"    ratio: ik-geo / ours per pose {baseline / (seconds / args.n_time):.1f}")
        if kinematic_family(robot) is KinematicFamily.PIEPER:
            _eaik(robot, poses, solutions)


if __name__ == "__main__":
    main()
