"""Benchmark: time to design the tracking feedback of all six joints, both designs.

Run:  python bench/bench_control.py [--repeats 5]
"""

from __future__ import annotations

import argparse

from _timing import median_seconds

from throwplan.control import design_tracking
from throwplan.plan import plan_throw
from throwplan.robot import load_robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    plan = plan_throw(load_robot())
    for kind in ("continuous", "discrete"):
        seconds = median_seconds(lambda: design_tracking(plan, kind=kind), args.repeats)
        design = design_tracking(plan, kind=kind)
        rates = ", ".join(f"{joint.rate:.3g}" for joint in design.joints)
        print(f"{kind:10s} design of 6 joints: median {seconds:.3f} s; rates [{rates}]")


if __name__ == "__main__":
    main()
