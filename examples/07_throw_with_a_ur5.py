"""Throw with a Universal Robots UR5: the built-in `ur5` (kinematics, inertias and limits
from its URDF, torque-limited joints), its plan's torque margins, and the URScript program
that runs the throw on the arm.

Run:  python examples/07_throw_with_a_ur5.py
"""

import tempfile
from pathlib import Path

import numpy as np

import throwplan as tp


def main() -> None:
    robot = tp.load_robot("ur5")
    print(f"{robot.name}: {tp.kinematic_family(robot).describe()}, drive {robot.drive}")
    plan = tp.plan_throw(robot, [1.0, -0.3, -0.6])
    print(plan)
    torque = plan.margins.torque
    print(f"torque margins: {np.round(torque, 3).tolist()} (1 - peak |tau| / URDF effort)")
    print(f"peak |tau| [N m]: {np.round(plan.peak_drive_load, 1).tolist()}")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "throw.script"
        program = tp.write_urscript(plan, path, tp.URScriptOptions(gripper_delay_ms=20.0))
        lines = path.read_text().splitlines()
    print(f"URScript: {len(lines)} lines, {len(program.t_s)} servoj samples at 125 Hz; the "
          f"gripper opens after sample {program.release_sample} "
          f"(release at t = {plan.release.t_s:.3f} s, 20 ms gripper delay)")


if __name__ == "__main__":
    main()
