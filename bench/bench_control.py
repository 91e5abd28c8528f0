"""Benchmark: tracking design time, simulation time, and landing error after tracking.

Design of all six joints (both designs) and one simulated throw on the default plan;
then the landing error over seeded random feasible plans with the default disturbances
of the tests (initial error 0.01 rad / 0.05 rad/s, friction 0.2 rad/s^2 + 0.1 1/s,
noise 1e-4 rad), discrete design.

Run:  python bench/bench_control.py [--plans 50] [--repeats 5]
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import median_seconds

from throwplan.control import SimulationOptions, design_tracking, simulate_tracking
from throwplan.plan import PlannerOptions, plan_throw
from throwplan.robot import load_robot

DISTURBED = SimulationOptions(initial_error_rad=(0.01,) * 6, initial_error_rad_s=(0.05,) * 6,
                              coulomb_rad_s2=0.2, viscous_1_s=0.1, noise_rad=1e-4)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    robot = load_robot()
    plan = plan_throw(robot)
    total = 0.0
    for kind in ("continuous", "discrete"):
        seconds = median_seconds(lambda: design_tracking(plan, kind=kind), args.repeats)
        total += seconds
        print(f"{kind:10s} design of 6 joints: median {seconds:.3f} s")
    print(f"both designs: {total:.3f} s (target <= 1 s)")
    design = design_tracking(plan, kind="discrete")
    seconds = median_seconds(lambda: simulate_tracking(plan, design, DISTURBED), args.repeats)
    print(f"one simulated throw ({plan.h.duration_s:.2f} s of motion, >= 1 kHz): median "
          f"{1000 * seconds:.1f} ms (target <= 50 ms)")
    rng = np.random.default_rng(12)
    landing, inside = [], 0
    i = 0
    while len(landing) < args.plans and i < 3 * args.plans:
        target = rng.uniform([0.6, -1.2, -1.0], [1.4, 1.2, 0.0])
        candidate = plan_throw(robot, target, options=PlannerOptions(seed=i))
        i += 1
        if not candidate.found:
            continue
        result = simulate_tracking(candidate, design_tracking(candidate, kind="discrete"),
                                   DISTURBED)
        landing.append(result.landing_error_m)
        inside += bool(np.all(result.worst_after_rad < 0.05)
                       and np.all(result.worst_after_rad_s < 0.1))
    landing = 1000 * np.array(landing)
    print(f"{len(landing)} random feasible plans: landing error after tracking median "
          f"{np.median(landing):.2f} mm, p95 {np.quantile(landing, 0.95):.2f} mm, max "
          f"{landing.max():.2f} mm (target median <= 20 mm); inside the paper's envelope: "
          f"{inside}/{len(landing)}")


if __name__ == "__main__":
    main()
