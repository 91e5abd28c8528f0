"""Benchmark: planning arms without a closed-form IK (the seeded Newton IK in the throw
kernel). Two measurements on seeded random targets (x 0.6-1.4, y -1.2-1.2, z -1-0 m,
x and y scaled by the arm's reach over powercube6's):

* the UR5 planned with the seeded IK against its own closed form, same targets and
  seeds, same run: targets solved by each, the objective ratio where both solve, and
  the planning time (median, p95);
* powercube6 with its wrist 5 cm off its axis (no closed form): targets solved, the
  planning time, and every found plan's dense re-check (1 kHz) and landing error.

Run:  python bench/bench_seeded_planning.py [--n 40]
"""

from __future__ import annotations

import argparse
import copy
import time
from importlib import resources

import numpy as np
import yaml

import throwplan.throw.model as throw_model
from throwplan.kinematics.ik import SeededIK, planning_ik
from throwplan.plan import PlannerOptions, plan_throw
from throwplan.plan.io import plan_to_dict
from throwplan.plan.verify import check_plan
from throwplan.robot import load_robot, robot_from_mapping
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])


def _targets(robot, n, seed):
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    return np.random.default_rng(seed).uniform(REGION_LOW * scale, REGION_HIGH * scale,
                                               size=(n, 3))


def _plans(robot, targets):
    plans, seconds = [], []
    plan_throw(robot, targets[0])  # compile and warm up
    for i, target in enumerate(targets):
        start = time.perf_counter()
        plans.append(plan_throw(robot, target, options=PlannerOptions(seed=i)))
        seconds.append(time.perf_counter() - start)
    return plans, np.array(seconds)


def _times(seconds):
    return f"median {np.median(seconds) * 1e3:.0f} ms, p95 {np.percentile(seconds, 95) * 1e3:.0f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=40)
    args = parser.parse_args()

    ur5 = load_robot("ur5")
    targets = _targets(ur5, args.n, 22)
    closed, t_closed = _plans(ur5, targets)
    throw_model.planning_ik = SeededIK
    seeded, t_seeded = _plans(ur5, targets)
    throw_model.planning_ik = planning_ik
    ratio = [s.objective.total / c.objective.total for s, c in zip(seeded, closed)
             if s.found and c.found]
    print(f"ur5, {args.n} targets: closed form solves {sum(p.found for p in closed)} "
          f"({_times(t_closed)}); seeded IK solves {sum(p.found for p in seeded)} "
          f"({_times(t_seeded)}); both {len(ratio)}, objective seeded / closed: median "
          f"{np.median(ratio):.4f}, max {np.max(ratio):.4f}; only seeded "
          f"{sum(s.found and not c.found for s, c in zip(seeded, closed))}, only closed "
          f"{sum(c.found and not s.found for s, c in zip(seeded, closed))}")

    text = (resources.files("throwplan.robot") / "data" / "powercube6.yaml").read_text()
    data = copy.deepcopy(yaml.safe_load(text))
    data["name"] = "powercube6_wrist_offset"
    data["joints"][4]["mdh"]["d_m"] = 0.05
    robot = robot_from_mapping(data)
    plans, seconds = _plans(robot, _targets(robot, args.n, 21))
    checks = [check_plan(plan_to_dict(p), rate_hz=1000.0) for p in plans if p.found]
    print(f"powercube6 with the wrist 5 cm off its axis, {args.n} targets: solves "
          f"{len(checks)} ({_times(seconds)}); dense re-check passed "
          f"{sum(c.passed for c in checks)}/{len(checks)}, worst landing error "
          f"{max(c.landing_error_m for c in checks) * 1e3:.4f} mm")


if __name__ == "__main__":
    main()
