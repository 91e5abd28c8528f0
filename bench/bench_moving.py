"""Benchmark: pick-and-throw cycles to moving targets (issue 20, item 3), against a
brute-force oracle in the same run.

Seeded (q_pick, target, velocity) cases: q_pick uniform in the middle half of every
joint's range, the target where it is at the cycle's start uniform in bench_cycle.py's
region, its velocity uniform in [-V, V] along x and y (a conveyor). For each case the
moving cycle is planned (collision checks on) and every cycle found is checked: the
ball, flown from the release state, must reach the target's position at the catch
instant taken from the cycle's own segment times (within 1 mm), and `check` must pass the
plan file. For each case without a cycle the oracle plans the free-start throw at the
delays 0.1, 0.2, ... 4 s and reports the first one whose approach (Ruckig, drive load
held) reaches the throw's start in time and whose cycle holds every limit and clears the
scene: a case the oracle solves and the planner does not is a miss. Reported: cycles found, oracle-only cases, misses over 1 mm, and the
planner's wall time (median, p95).

Run:  python bench/bench_moving.py [--n 30] [--speed 0.5] [--seed 41]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import throwplan as tp  # noqa: E402
from throwplan.collision import collision_model  # noqa: E402
from throwplan.plan.cycle import (  # noqa: E402
    JointState,
    Objective,
    _approach_duration_s,
    _assemble,
    _limits,
    cycle_to_dict,
    plan_cycle,
)
from throwplan.plan.verify import landing_error  # noqa: E402

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])
ORACLE_DELAYS_S = np.arange(1, 41) * 0.1


def _oracle(robot, target, start, velocity, collisions) -> float | None:
    """The first delay whose free-start throw the approach reaches in time, its cycle
    within every limit and collision-free (None: none)."""
    for delay in ORACLE_DELAYS_S:
        plan = tp.plan_throw(robot, target,
                             target_velocity_m_s=tp.TargetMotion(velocity, float(delay)))
        if not plan.found:
            continue
        limits = _limits(robot, plan.acceleration_limit_rad_s2)
        if _approach_duration_s(robot, plan, start, limits, 250.0) > delay:
            continue
        try:
            cycle = _assemble(robot, plan, start, None, Objective.THROW, collisions, 1000.0,
                              time.perf_counter())
        except tp.InputError:  # Ruckig finds no approach
            continue
        if cycle.found:
            return float(delay)
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n", type=int, default=30, help="cases")
    parser.add_argument("--speed", type=float, default=0.5, help="V, m/s per axis")
    parser.add_argument("--seed", type=int, default=41)
    args = parser.parse_args()
    robot = tp.load_robot(args.robot)
    home = JointState(np.zeros(6))
    plan_cycle(robot, [1.0, 1.0, -1.0], home, target_velocity_m_s=[0.1, 0.0, 0.0])
    collisions = collision_model(robot, tp.load_scene())
    rng = np.random.default_rng(args.seed)
    found, oracle_only, bad, times = 0, 0, 0, []
    for _ in range(args.n):
        q_pick = rng.uniform(0.5 * robot.position_lower_rad, 0.5 * robot.position_upper_rad)
        target = rng.uniform(REGION_LOW, REGION_HIGH)
        velocity = np.r_[rng.uniform(-args.speed, args.speed, 2), 0.0]
        start = JointState(q_pick)
        began = time.perf_counter()
        cycle = plan_cycle(robot, target, start, target_velocity_m_s=velocity)
        times.append(time.perf_counter() - began)
        if cycle.found:
            found += 1
            throw = cycle.throw
            t_catch = cycle.segments[0].t_end_s + throw.release.t_s + throw.h.flight_time_s
            miss = landing_error(robot, throw.release.q_rad, throw.release.qd_rad_s,
                                 target + velocity * t_catch, throw.gravity_m_s2)
            data = tp.plan_to_dict(throw)
            data["cycle"] = cycle_to_dict(cycle)
            if miss > 1e-3 or not tp.check_plan(json.loads(json.dumps(data))).passed:
                bad += 1
        elif _oracle(robot, target, start, velocity, collisions) is not None:
            oracle_only += 1
    times_ms = 1000.0 * np.array(times)
    print(f"moving cycles ({args.robot}, {args.n} cases, |v_x|, |v_y| <= {args.speed:g} m/s)")
    print(f"  found {found}/{args.n}; failing the landing or the check: {bad}")
    print(f"  solved by the oracle only: {oracle_only} of {args.n - found} without a cycle")
    print(f"  planning time: median {np.median(times_ms):.1f} ms, "
          f"p95 {np.percentile(times_ms, 95):.1f} ms")


if __name__ == "__main__":
    main()
