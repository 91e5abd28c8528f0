"""Plan the paper's throw: the default robot (powercube6), target [1, 1, -1] m, the
paper's weights and bounds, and the default scene (a floor at z = -1 m).

Run:  python examples/01_plan_the_papers_throw.py
"""

import numpy as np

import throwplan as tp


def main() -> None:
    robot = tp.load_robot("powercube6")
    plan = tp.plan_throw(robot, tp.PAPER_TARGET_M)
    print(plan)
    print("h:", ", ".join(f"{name} {value:.4f}" for name, value in plan.h.as_dict().items()))
    o = plan.objective
    print(f"J = {o.total:.3f} = time {o.time:.3f} + deceleration {o.deceleration:.3f} "
          f"+ jerk {o.jerk:.3f}")
    release = plan.release
    print(f"release at t = {release.t_s:.3f} s from "
          f"{np.round(release.ball_position_m, 3).tolist()} m at "
          f"{np.linalg.norm(release.ball_velocity_m_s):.2f} m/s")
    print(f"active constraints: {', '.join(plan.active)}")
    ratio = plan.peak_motor_current_a / robot.motor_current_limit_a
    print(f"peak motor current / limit: {np.round(ratio, 3).tolist()}")
    print(f"closest approach: {1000 * plan.collision.min_clearance_m:.1f} mm "
          f"({plan.collision.closest.first} / {plan.collision.closest.second})")


if __name__ == "__main__":
    main()
