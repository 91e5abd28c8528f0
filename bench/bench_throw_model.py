"""Benchmark: batched J(h) + U(h) throughput, one core, against a per-candidate loop.

The batch rate is that of ``ThrowProblem.objective_and_constraints`` (J and U, what the
optimisers call); the rate of ``evaluate`` (every named output as well: release state,
currents, ...) is printed next to it.

The loop does the same work per candidate with Pinocchio's Python calls: release state,
analytic IK (throwplan's, one pose at a time), Jacobian and RNEA from Pinocchio for each
valid branch, branch choice, margins, and for the exact check RNEA on the same sample
grid. Last, one optimiser step as the planner makes it: nine candidates (an iterate and
its forward differences) on one pinned IK slot, with the quick check.

Run:  python bench/bench_throw_model.py [--n 100000] [--n-baseline 300]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from _timing import median_seconds  # noqa: E402

from throwplan.robot import load_robot  # noqa: E402
from throwplan.robot.pinocchio_model import BALL_FRAME, to_pinocchio  # noqa: E402
from throwplan.throw import (  # noqa: E402
    PAPER_H_LOWER,
    PAPER_H_UPPER,
    ThrowModelOptions,
    ThrowProblem,
    release_frame,
    release_point,
    release_velocity,
)

TARGET = np.array([1.0, 1.0, -1.0])


def _loop_evaluate(problem: ThrowProblem, model, data, h_batch: np.ndarray, exact: bool) -> None:
    robot = problem.robot
    ball_id = model.getFrameId(BALL_FRAME)
    n_samples = problem.options.current_samples_per_segment
    for h in h_batch:
        p0 = release_point(robot.release_centre_m, h[None])
        v0 = release_velocity(p0, TARGET, h[5:6], problem.gravity_m_s2)
        rot = release_frame(v0, h[3:4])
        pose = np.eye(4)
        pose[:3, :3] = rot[0]
        pose[:3, 3] = p0[0]
        ik = problem.ik.solve(pose)
        h_b = h[7] * h[6]
        h_a = h[6] - h_b
        best, best_qd, best_ratio = None, None, np.inf
        for q in ik.q_rad[0][ik.valid[0]]:
            jac = pin.computeFrameJacobian(model, data, q, ball_id, pin.LOCAL_WORLD_ALIGNED)
            if np.linalg.cond(jac, 1) > problem.options.condition_number_max:
                continue
            qd = np.linalg.solve(jac, np.r_[v0[0], h[4] * rot[0][:, 2]])
            tau = pin.rnea(model, data, q, qd, np.zeros(6))
            current = robot.k_b_a_s_per_rad * np.abs(qd) + robot.k_m_a_per_nm * np.abs(tau)
            ratio = np.max(current / robot.motor_current_limit_a)
            if ratio < best_ratio:
                best, best_qd, best_ratio = q, qd, ratio
        if best is None:
            continue
        ends = np.stack([best - 2 * best_qd * h_a / 3, best + 2 * best_qd * h_b / 3])
        _ = (robot.position_upper_rad - ends.max(0), 1 - np.abs(best_qd) / robot.velocity_limit_rad_s)
        if exact:
            for segment_t in (np.linspace(0, h_a, n_samples), np.linspace(h_a, h_a + h_b, n_samples)):
                for t in segment_t:
                    if t <= h_a:
                        s = t / h_a
                        q, qd, qdd = (best - best_qd * h_a * (2 / 3 - s**2 + s**3 / 3),
                                      best_qd * s * (2 - s), best_qd * 2 * (1 - s) / h_a)
                    else:
                        u = (t - h_a) / h_b
                        q, qd, qdd = (best + best_qd * h_b * (u - u**3 / 3), best_qd * (1 - u**2),
                                      -best_qd * 2 * u / h_b)
                    pin.rnea(model, data, q, qd, qdd)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--n-baseline", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    robot = load_robot()
    rng = np.random.default_rng(0)
    h = rng.uniform(PAPER_H_LOWER, PAPER_H_UPPER, size=(args.n, 8))
    model, data = to_pinocchio(robot)
    print(f"batch {args.n} random h in the paper's bounds, loop {args.n_baseline}, one core")
    for check in ("quick", "exact"):
        problem = ThrowProblem(robot, TARGET, options=ThrowModelOptions(current_check=check))
        t_batch = median_seconds(lambda: problem.objective_and_constraints(h), args.repeats)
        t_full = median_seconds(lambda: problem.evaluate(h), args.repeats)
        t_loop = median_seconds(
            lambda: _loop_evaluate(problem, model, data, h[: args.n_baseline], check == "exact"),
            max(1, args.repeats // 2))
        rate = args.n / t_batch
        loop_rate = args.n_baseline / t_loop
        status = problem.evaluate(h[:20000]).status
        print(f"{check:5s} current check: {rate:10.0f} candidates/s ({1e6 / rate:.2f} us each); "
              f"loop {loop_rate:8.0f}/s; batch is {rate / loop_rate:.0f}x  "
              f"(reachable {np.mean(status != 1):.0%}); evaluate(): "
              f"{args.n / t_full:.0f}/s ({1e6 * t_full / args.n:.2f} us)")
    quick = ThrowProblem(robot, TARGET, options=ThrowModelOptions(current_check="quick"))
    feasible = h[np.flatnonzero(quick.evaluate(h[:20000]).status == 0)[0]]
    slot = int(quick.evaluate(feasible).branch[0])
    step = feasible + np.vstack([np.zeros(8), np.eye(8) * 1e-7])
    t_step = median_seconds(lambda: [quick.objective_and_constraints(step, slot)
                                     for _ in range(1000)], args.repeats) / 1000
    print(f"one optimiser step (9 candidates, pinned slot, quick check): {t_step * 1e6:.1f} us")


if __name__ == "__main__":
    main()
