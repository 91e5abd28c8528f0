"""Throw to a target on a conveyor: from the arm's current state (the robot file's home
pose), the ball is caught where the target is when it gets there, the approach included;
then replay the whole cycle in the tracking simulation.

Run:  python examples/11_throw_to_a_moving_target.py   (needs the cycle extra: ruckig)
"""

import numpy as np

import throwplan as tp


def main() -> None:
    robot = tp.load_robot("powercube6")
    home = tp.JointState(robot.named_pose_rad("home"))
    conveyor = np.array([0.0, 0.25, 0.0])  # m/s
    cycle = tp.plan_cycle(robot, [1.0, 0.2, -0.8], start=home, target_velocity_m_s=conveyor)
    if not cycle.found:
        raise SystemExit(f"no cycle: {cycle.throw.reason}")
    throw = cycle.throw
    print(f"target at {throw.target_at_start_m.tolist()} m at t = 0, caught at "
          f"{np.round(throw.target_m, 3).tolist()} m at t = {throw.catch_time_s:.3f} s "
          f"(the approach takes {cycle.segments[0].t_end_s:.3f} s)")
    motion = tp.JointMotion.of_cycle(cycle)
    tracked = tp.simulate_tracking(throw, tp.design_tracking(throw), motion=motion)
    print(f"tracked from home: released at t = {tracked.release_t_s:.3f} s, the ball lands "
          f"{1000 * tracked.landing_error_m:.2f} mm from where the target then is")


if __name__ == "__main__":
    main()
