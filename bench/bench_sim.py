"""Benchmark: plans thrown in MuJoCo, landing errors over seeded random targets.

Each target is planned (drag-free, as the planner plans today) and the plan thrown in
MuJoCo with a tennis ball, drag-free (issue 16's case (a)); ``--gripper-delay-ms``
releases that much late, to show what an unplanned gripper delay costs. Cases (b) and
(c) of issue 16 (air drag, drag-aware plans) need the drag model, not built yet.

Run:  python bench/bench_sim.py [--robot powercube6] [--n 100] [--gripper-delay-ms 0]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.sim import MujocoThrowOptions, simulate_in_mujoco  # noqa: E402
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m  # noqa: E402

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n", type=int, default=100, help="plans to throw (found ones)")
    parser.add_argument("--gripper-delay-ms", type=float, default=0.0)
    args = parser.parse_args()

    robot = load_robot(args.robot)
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    rng = np.random.default_rng(2026)
    errors, sim_times, touched = [], [], 0
    options = MujocoThrowOptions(gripper_delay_ms=args.gripper_delay_ms)
    seed = 0
    while len(errors) < args.n:
        target = rng.uniform(REGION_LOW * scale, REGION_HIGH * scale)
        plan = plan_throw(robot, target, options=PlannerOptions(seed=seed))
        seed += 1
        if not plan.found:
            continue
        start = time.perf_counter()
        result = simulate_in_mujoco(plan, options)
        sim_times.append(time.perf_counter() - start)
        errors.append(result.landing_error_m)
        touched += bool(result.contacts_after_release)
    errors = 1000 * np.array(errors)
    print(f"{robot.name}: {args.n} found plans of {seed} random targets, thrown in MuJoCo "
          f"(tennis ball, no air, gripper delay {args.gripper_delay_ms:g} ms)")
    print(f"  landing error median {np.median(errors):.2f} mm, p95 "
          f"{np.quantile(errors, 0.95):.2f} mm, max {errors.max():.2f} mm; "
          f"{touched} balls touched the arm after release")
    print(f"  MuJoCo time per throw median {1000 * np.median(sim_times):.0f} ms")


if __name__ == "__main__":
    main()
