"""Plan throws to a row of targets, tabulate them, and plot the best one (Fig.-2 style).

Run:  python examples/02_plan_a_batch_and_plot.py [out.png]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import throwplan as tp


def main() -> None:
    robot = tp.load_robot("powercube6")
    options = tp.PlannerOptions(seed=0)
    targets = [[1.0, y, -0.8] for y in np.linspace(-1.0, 1.0, 5)]
    plans = [tp.plan_throw(robot, target, options=options) for target in targets]
    print(" target [m]             status       J     H_s [s]  F_l [s]  solver [ms]")
    for plan in plans:
        print(f" {np.round(plan.target_m, 2).tolist()!s:22s} {plan.status.value:10s} "
              f"{plan.objective.total:7.3f}  {plan.h.duration_s:6.3f}  "
              f"{plan.h.flight_time_s:6.3f}  {1000 * plan.solver.wall_time_s:8.1f}")
    found = [plan for plan in plans if plan.found]
    best = min(found, key=lambda plan: plan.objective.total)
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()) / "best.png"
    tp.plot_plan(best, out)
    print(f"plotted the best throw (to {best.target_m.tolist()} m) in {out}")


if __name__ == "__main__":
    main()
