"""Plan a throw whose ball lands within 2 mm of the target for every release instant within
±5 ms of the planned one (a gripper's jitter), and compare it with the nominal plan.

Run:  python examples/09_throw_robust_to_the_gripper.py
"""

import throwplan as tp


def main() -> None:
    robot, target = tp.load_robot("powercube6"), [1.2, -0.4, -0.5]
    window = tp.ReleaseWindow(jitter_s=0.005, tolerance_m=0.002)
    nominal = tp.plan_throw(robot, target)
    robust = tp.plan_throw(robot, target, options=tp.PlannerOptions(release_window=window))
    print(f"nominal: J = {nominal.objective.total:.3f}, "
          f"{nominal.robustness.timing_mm_per_ms:.2f} mm per ms of late release")
    check = robust.release_window
    print(f"robust:  J = {robust.objective.total:.3f}; over ±5 ms the ball lands within "
          f"{1000 * check.worst_error_m:.2f} mm (tolerance 2 mm: "
          f"{'met' if check.met else 'not met'})")


if __name__ == "__main__":
    main()
