# Overlay of the UR10 (CB3): what its URDF lacks, for `throwplan robot import`.
# The built-in robot `ur10` is this overlay applied to example-robot-data's
# robots/ur_description/urdf/ur10_robot.urdf, chain base_link -> tool0
# (tests/robot/test_builtin_urdf_arms.py regenerates it and compares).
#
# Sources, per value:
#   [U]  the URDF: kinematics, link masses and inertias, position, velocity and effort
#        limits (330 N m for joints 1-2, 150 N m for the elbow, 54 N m for the wrists: UR's
#        rated joint torques).
#   [A]  an assumption of throwplan, with its reasoning beside it; change freely.
#
# [A] Position limits: the UR10's joints turn +/-360 deg (the URDF's range). A throw needs
# no more than one turn per joint, and one turn keeps the IK at 8 candidates per pose
# instead of 8 * 2^6: each joint's throwing range is [-180, 180] deg. The elbow keeps
# the URDF's [-180, 180].
# [A] Accelerations: Universal Robots publish no joint acceleration limit. 340 deg/s^2
# (6 rad/s^2) for joints 1-3 and 690 deg/s^2 (12 rad/s^2) for the wrists: the UR10's
# longer, heavier links get less than the UR5's, within the 40 rad/s^2 that URScript's
# movej accepts.
# [A] Jerk limits: 20 times the acceleration limit per second (the full acceleration in
# 50 ms), as for powercube6.
# [A] Eq. (11)'s bound on the tracking controller's acceleration command: the
# acceleration limit (in rad/s^2), as the paper's Table II / eq. (11) pairs them.
name: ur10
summary: Universal Robots UR10 (CB3), joint torques from the URDF efforts
sources:
  - "[A] acceleration, jerk, command bounds, one-turn throwing ranges, ball pose, collision boxes: see robot/data/overlays/ur10.yaml"
joints:
  shoulder_pan_joint:  {acceleration_limit_deg_s2: 340.0, jerk_limit_deg_s3: 6800.0,
                        acceleration_command_limit_rad_s2: 6.0, position_limits_deg: [-180.0, 180.0]}
  shoulder_lift_joint: {acceleration_limit_deg_s2: 340.0, jerk_limit_deg_s3: 6800.0,
                        acceleration_command_limit_rad_s2: 6.0, position_limits_deg: [-180.0, 180.0]}
  elbow_joint:         {acceleration_limit_deg_s2: 340.0, jerk_limit_deg_s3: 6800.0,
                        acceleration_command_limit_rad_s2: 6.0}
  wrist_1_joint:       {acceleration_limit_deg_s2: 690.0, jerk_limit_deg_s3: 13800.0,
                        acceleration_command_limit_rad_s2: 12.0, position_limits_deg: [-180.0, 180.0]}
  wrist_2_joint:       {acceleration_limit_deg_s2: 690.0, jerk_limit_deg_s3: 13800.0,
                        acceleration_command_limit_rad_s2: 12.0, position_limits_deg: [-180.0, 180.0]}
  wrist_3_joint:       {acceleration_limit_deg_s2: 690.0, jerk_limit_deg_s3: 13800.0,
                        acceleration_command_limit_rad_s2: 12.0, position_limits_deg: [-180.0, 180.0]}
# [A] The ball centre 0.05 m beyond the tool flange (tool0) along its z axis, the middle
# of a short gripper's fingers, as for powercube6.
transform_ball_to_tip: {translation_m: [0.0, 0.0, 0.05]}
# [A] A tennis-ball-sized ball.
ball_radius_m: 0.03
# [A] Boxes around UR10's housings (150 mm shoulder and elbow joints, 90 mm wrists,
# 90 mm and 75 mm tubes), in each URDF link's frame (z along the upper arm and the
# forearm). Link base_link carries the base and a 1 m pedestal down to the default
# scene's floor (z = -1 m), as the paper's arm stands on its support: a column as wide
# as the base flange. The base and the column are cylinders of the base flange's radius
# (95 mm); each is covered by a star of four boxes 190 x 101 mm turned by 45 deg
# (the star covers the disc: every point of it is within 22.5 deg of an arm's axis, so
# at most 95 sin 22.5 = 36.4 mm from it, inside the arm's half-width), whose corners
# reach 108 mm from joint 1's axis, 13 mm beyond the cylinder (a single box: 39 mm).
collision_boxes:
  - {name: pedestal_1, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 0.0]}, half_extents_m: [0.095, 0.0504, 0.5]}
  - {name: pedestal_2, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 45.0]}, half_extents_m: [0.095, 0.0504, 0.5]}
  - {name: pedestal_3, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 90.0]}, half_extents_m: [0.095, 0.0504, 0.5]}
  - {name: pedestal_4, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 135.0]}, half_extents_m: [0.095, 0.0504, 0.5]}
  - {name: base_1, link: base_link, pose: {translation_m: [0.0, 0.0, 0.05], rpy_deg: [0.0, 0.0, 0.0]}, half_extents_m: [0.095, 0.0504, 0.05]}
  - {name: base_2, link: base_link, pose: {translation_m: [0.0, 0.0, 0.05], rpy_deg: [0.0, 0.0, 45.0]}, half_extents_m: [0.095, 0.0504, 0.05]}
  - {name: base_3, link: base_link, pose: {translation_m: [0.0, 0.0, 0.05], rpy_deg: [0.0, 0.0, 90.0]}, half_extents_m: [0.095, 0.0504, 0.05]}
  - {name: base_4, link: base_link, pose: {translation_m: [0.0, 0.0, 0.05], rpy_deg: [0.0, 0.0, 135.0]}, half_extents_m: [0.095, 0.0504, 0.05]}
  - {name: shoulder, link: shoulder_link, pose: {translation_m: [0.0, 0.11, 0.0]}, half_extents_m: [0.075, 0.11, 0.075]}
  - {name: upper_arm, link: upper_arm_link, pose: {translation_m: [0.0, 0.0, 0.306]}, half_extents_m: [0.055, 0.055, 0.23]}
  - {name: elbow, link: upper_arm_link, pose: {translation_m: [0.0, -0.085, 0.612]}, half_extents_m: [0.075, 0.085, 0.075]}
  - {name: forearm, link: forearm_link, pose: {translation_m: [0.0, 0.0, 0.29]}, half_extents_m: [0.045, 0.045, 0.22]}
  - {name: wrist_1, link: wrist_1_link, pose: {translation_m: [0.0, 0.0, 0.0]}, half_extents_m: [0.05, 0.05, 0.06]}
  - {name: wrist_2, link: wrist_2_link, pose: {translation_m: [0.0, 0.0, 0.0]}, half_extents_m: [0.05, 0.05, 0.05]}
  - {name: wrist_3, link: wrist_3_link, pose: {translation_m: [0.0, 0.07, 0.0]}, half_extents_m: [0.045, 0.022, 0.045]}
  - {name: gripper, link: tool0, pose: {translation_m: [0.0, 0.0, 0.02]}, half_extents_m: [0.04, 0.04, 0.02]}
