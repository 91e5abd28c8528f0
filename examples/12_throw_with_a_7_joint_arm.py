"""Throw with a 7-joint arm: the KUKA LBR iiwa 14 (`iiwa14`), whose elbow can swing about
the shoulder-wrist line. Its throws hold joint 3 still and choose where, against holding
it at mid-range as is common; then the Franka Panda (`panda`), which holds q7.

Run:  python examples/12_throw_with_a_7_joint_arm.py
"""

import math

import numpy as np

import throwplan as tp


def main() -> None:
    iiwa = tp.load_robot("iiwa14")
    print(f"{iiwa.name}: {tp.kinematic_family(iiwa).describe()}")
    target = [1.0, 1.0, -1.0]
    plan = tp.plan_throw(iiwa, target)
    held = plan.held_joint
    print(f"optimised: {plan.status}, J = {plan.objective.total:.4f}, joint 3 held at "
          f"{math.degrees(held.position_rad):.1f} deg (best of {len(held.tried_rad)} tried), "
          f"its peak torque {held.peak_torque_nm:.1f} N m")
    mid = tp.plan_held(iiwa, target, lambda arm, warm, caps: tp.plan_throw(arm, target),
                       held_at_rad=0.0)
    print(f"joint 3 held at mid-range (0 deg): {mid.status}"
          + (f", J = {mid.objective.total:.4f}" if mid.found else
             f", failing {', '.join(mid.failing[:3])}"))
    check = tp.check_plan(plan)
    print(f"dense re-check: {'PASSED' if check.passed else 'VIOLATED'}, landing error "
          f"{1e3 * check.landing_error_m:.4f} mm, held joint torque margin "
          f"{check.worst_margins['held_joint_torque'][0]:.3f}")

    panda = tp.load_robot("panda")
    ik = tp.RedundantIK(panda)
    pose = tp.ball_pose(panda, np.radians([0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]))
    counts = [int(ik.solve(pose, math.radians(q7)).n_valid[0]) for q7 in (-90, 45, 120)]
    print(f"panda: one ball pose has {counts} IK solutions at q7 = -90, 45, 120 deg")
    plan = tp.plan_throw(panda, target)
    print(f"panda: {plan.status}, J = {plan.objective.total:.4f}, q7 held at "
          f"{math.degrees(plan.held_joint.position_rad):.1f} deg")


if __name__ == "__main__":
    main()
