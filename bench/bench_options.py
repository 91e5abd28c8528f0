"""Benchmark: a planner option against the defaults, target by target, in one run.

The targets are those of ``bench_planner.py`` (its region, seed 2026) and of
``bench_no_throw.py`` (its wide box, seed 17), each planned with the default options and
with the options given (``--set name=value``, repeatable), the seed of each target the
same on both sides. Reported per region: targets solved by each, how many plans are equal
(objective within 1e-9), better or worse by more than 0.1 %, solved by one side only, and
the planning times (median and p95, of the found plans and of the "no"s) with their
ratios.

Run:  python bench/bench_options.py --set slsqp_fallback_violation=1.0 [--robot R]
          [--n-planner 100] [--n-no-throw 300]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bench_no_throw import REGION_HIGH as WIDE_HIGH  # noqa: E402
from bench_no_throw import REGION_LOW as WIDE_LOW  # noqa: E402
from bench_planner import REGION_HIGH, REGION_LOW  # noqa: E402
from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.throw.release import PAPER_REACH_M, arm_reach_m  # noqa: E402


def _setting(text: str) -> tuple[str, object]:
    name, _, value = text.partition("=")
    if name not in PlannerOptions.__dataclass_fields__ or not value:
        raise argparse.ArgumentTypeError(f"{text!r}: give name=value with a PlannerOptions "
                                         "field")
    for kind in (int, float):
        try:
            return name, kind(value)
        except ValueError:
            pass
    return name, {"true": True, "false": False}.get(value.lower(), value)


def _times(values) -> str:
    if not len(values):
        return "-"
    values = 1e3 * np.asarray(values)
    return f"{np.median(values):.1f} / {np.quantile(values, 0.95):.1f} ms"


def compare(robot, targets, changes: dict, label: str) -> None:
    rows = []
    for seed, target in enumerate(targets):
        pair = []
        for options in (PlannerOptions(seed=seed), PlannerOptions(seed=seed, **changes)):
            start = time.perf_counter()
            plan = plan_throw(robot, target, options=options)
            pair.append((time.perf_counter() - start, plan.found,
                         plan.objective.total if plan.found else np.inf))
        rows.append(pair)
    base = np.array([r[0] for r in rows])
    new = np.array([r[1] for r in rows])
    both = (base[:, 1] == 1) & (new[:, 1] == 1)
    ratio = np.where(both, new[:, 2] / np.where(both, base[:, 2], 1.0), 1.0)
    print(f"{label}: {len(targets)} targets; solved default {int(base[:, 1].sum())}, "
          f"changed {int(new[:, 1].sum())}; equal {int(np.sum(both & (np.abs(ratio - 1) <= 1e-9)))}"
          f", better > 0.1 % {int(np.sum(both & (ratio < 0.999)))}, worse > 0.1 % "
          f"{int(np.sum(both & (ratio > 1.001)))} (worst {100 * (ratio.max() - 1):+.2f} %); "
          f"only default {int(np.sum((base[:, 1] == 1) & (new[:, 1] == 0)))}, only changed "
          f"{int(np.sum((base[:, 1] == 0) & (new[:, 1] == 1)))}")
    for name, side in (("default", base), ("changed", new)):
        found = side[:, 1] == 1
        print(f"  {name}: all {_times(side[:, 0])}, found {_times(side[found, 0])}, "
              f"no {_times(side[~found, 0])} (median / p95)")
    print(f"  median ratio changed / default: all {np.median(new[:, 0]) / np.median(base[:, 0]):.2f}"
          + (f", no {np.median(new[new[:, 1] == 0, 0]) / np.median(base[base[:, 1] == 0, 0]):.2f}"
             if np.any(new[:, 1] == 0) and np.any(base[:, 1] == 0) else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", dest="settings", type=_setting, action="append", required=True,
                        metavar="NAME=VALUE", help="a PlannerOptions field to change")
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n-planner", type=int, default=100)
    parser.add_argument("--n-no-throw", type=int, default=300)
    args = parser.parse_args()
    changes = dict(args.settings)
    PlannerOptions(**changes)  # refused here, by name, if out of range
    robot = load_robot(args.robot)
    plan_throw(robot, [1.0, 1.0, -1.0])  # kernels loaded outside the clock
    scale = np.array([arm_reach_m(robot) / PAPER_REACH_M] * 2 + [1.0])
    print(f"{robot.name}, changed: {changes}")
    planner = np.random.default_rng(2026).uniform(REGION_LOW * scale, REGION_HIGH * scale,
                                                  size=(args.n_planner, 3))
    compare(robot, planner, changes, "bench_planner's region")
    wide = np.random.default_rng(17).uniform(WIDE_LOW * scale, WIDE_HIGH * scale,
                                             size=(args.n_no_throw, 3))
    compare(robot, wide, changes, "bench_no_throw's box")


if __name__ == "__main__":
    main()
