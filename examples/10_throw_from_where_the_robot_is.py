"""Plan a pick-and-throw cycle from the arm's current joint state: a Ruckig approach to the
throw, the throw, and a return, with the cycle time minimised; compare it with fitting the
approach to the free-start optimum.

Run:  python examples/10_throw_from_where_the_robot_is.py   (needs the cycle extra: ruckig)
"""

import numpy as np

import throwplan as tp


def main() -> None:
    robot = tp.load_robot("powercube6")
    here = tp.JointState(np.radians([30.0, -100.0, -70.0, 0.0, 40.0, 0.0]))
    for objective in ("throw", "cycle"):
        cycle = tp.plan_cycle(robot, [1.0, 0.5, -0.6], start=here, end=here, objective=objective)
        parts = ", ".join(f"{s.name} {s.t_end_s - s.t_start_s:.3f} s" for s in cycle.segments)
        print(f"{objective:5s} objective: {parts}; cycle {cycle.cycle_time_s:.3f} s, "
              f"feasible and collision-free: {cycle.found}")


if __name__ == "__main__":
    main()
