# Overlay of the UR5 (CB3): what its URDF lacks, for `throwplan robot import`.
# The built-in robot `ur5` is this overlay applied to example-robot-data's
# robots/ur_description/urdf/ur5_robot.urdf, chain base_link -> tool0
# (tests/robot/test_builtin_urdf_arms.py regenerates it and compares).
#
# Sources, per value:
#   [U]  the URDF: kinematics, link masses and inertias, position, velocity and effort
#        limits (150 N m for joints 1-3, 28 N m for the wrists: UR's rated joint torques).
#   [S]  the SRDF that comes with the URDF (MoveIt's disabled collision pairs).
#   [A]  an assumption of throwplan, with its reasoning beside it; change freely.
#
# [A] Position limits: the UR5's joints turn +/-360 deg (the URDF's range). A throw needs
# no more than one turn per joint, and one turn keeps the IK at 8 candidates per pose
# instead of 8 * 2^6: each joint's throwing range is [-180, 180] deg. The elbow keeps
# the URDF's [-180, 180].
# [A] Accelerations: Universal Robots publish no joint acceleration limit. The rated
# torques less gravity accelerate joint 2 of the stretched arm (the worst case) by
# 23 rad/s^2 (this URDF's inertias): joints 1-3 get 15 rad/s^2 (859 deg/s^2), the
# wrists, which carry little, 25 rad/s^2 (1432 deg/s^2). The torque limits bound what the
# dynamics allow on top of these.
# [A] Jerk limits: 20 times the acceleration limit per second (the full acceleration in
# 50 ms), as for powercube6.
# [A] Eq. (11)'s bound on the tracking controller's acceleration command: the
# acceleration limit (in rad/s^2), as the paper's Table II / eq. (11) pairs them.
name: ur5
summary: Universal Robots UR5 (CB3), joint torques from the URDF efforts
sources:
  - "[A] acceleration, jerk, command bounds, one-turn throwing ranges, ball pose, collision boxes: see robot/data/overlays/ur5.yaml"
  - "[S] disabled collision pairs: the link pairs ur_description/srdf/ur5.srdf disables (example-robot-data)"
joints:
  shoulder_pan_joint:  {acceleration_limit_deg_s2: 859.0, jerk_limit_deg_s3: 17180.0,
                        acceleration_command_limit_rad_s2: 15.0, position_limits_deg: [-180.0, 180.0]}
  shoulder_lift_joint: {acceleration_limit_deg_s2: 859.0, jerk_limit_deg_s3: 17180.0,
                        acceleration_command_limit_rad_s2: 15.0, position_limits_deg: [-180.0, 180.0]}
  elbow_joint:         {acceleration_limit_deg_s2: 859.0, jerk_limit_deg_s3: 17180.0,
                        acceleration_command_limit_rad_s2: 15.0}
  wrist_1_joint:       {acceleration_limit_deg_s2: 1432.0, jerk_limit_deg_s3: 28640.0,
                        acceleration_command_limit_rad_s2: 25.0, position_limits_deg: [-180.0, 180.0]}
  wrist_2_joint:       {acceleration_limit_deg_s2: 1432.0, jerk_limit_deg_s3: 28640.0,
                        acceleration_command_limit_rad_s2: 25.0, position_limits_deg: [-180.0, 180.0]}
  wrist_3_joint:       {acceleration_limit_deg_s2: 1432.0, jerk_limit_deg_s3: 28640.0,
                        acceleration_command_limit_rad_s2: 25.0, position_limits_deg: [-180.0, 180.0]}
# [A] The ball centre 0.05 m beyond the tool flange (tool0) along its z axis, the middle
# of a short gripper's fingers, as for powercube6.
transform_ball_to_tip: {translation_m: [0.0, 0.0, 0.05]}
# [A] A tennis-ball-sized ball.
ball_radius_m: 0.03
# [A] Boxes around UR5's housings (120 mm shoulder and elbow joints, 90 mm wrists,
# 75 mm and 60 mm tubes), in each URDF link's frame (z along the upper arm and the
# forearm). A joint's housing (its motor) is on the link before the joint, as built: the
# wrist-1 housing on the forearm, the wrist-2 one on wrist_1_link, the wrist-3 one on
# wrist_2_link, so that turning a joint does not turn the box around its own motor.
# Along its axis each wrist housing is 80-90 mm long; the wrist-3 housing reaches 30 mm
# behind joint 5's axis towards the wrist-1 housing, which leaves them 23 mm apart
# (UR10: 40 mm) when axes 4 and 6 align. Link base_link carries the base and a 1 m pedestal down to the default
# scene's floor (z = -1 m), as the paper's arm stands on its support: a column as wide
# as the base flange. The base and the column are cylinders of the base flange's radius
# (75 mm); each is covered by a star of four boxes 150 x 80 mm turned by 45 deg
# (the star covers the disc: every point of it is within 22.5 deg of an arm's axis, so
# at most 75 sin 22.5 = 28.7 mm from it, inside the arm's half-width), whose corners
# reach 85 mm from joint 1's axis: a single box would reach 106 mm and meet the upper
# arm, which passes the base 91 mm from the axis.
# [S] Box pairs on link pairs that the arm's SRDF (example-robot-data's
# ur_description/srdf/ur5.srdf: disable_collisions, found by MoveIt's setup assistant never
# to meet with the URDF's meshes) disables: base_link / upper_arm_link, forearm_link /
# wrist_2_link, forearm_link / wrist_3_link, wrist_1_link / wrist_3_link. Their boxes
# overstate the housings' round shapes (a box's corners stand 40 % beyond a cylinder), so
# checked they would refuse throws the arm makes. The column and the gripper are not the
# URDF's and stay checked against everything.
disabled_collision_pairs:
  - [base_1, upper_arm]
  - [base_2, upper_arm]
  - [base_3, upper_arm]
  - [base_4, upper_arm]
  - [forearm, wrist_3_housing]
  - [wrist_1_housing, wrist_3_housing]
  - [forearm, flange]
  - [wrist_1_housing, flange]
  - [wrist_2_housing, flange]
collision_boxes:
  - {name: pedestal_1, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 0.0]}, half_extents_m: [0.075, 0.0398, 0.5]}
  - {name: pedestal_2, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 45.0]}, half_extents_m: [0.075, 0.0398, 0.5]}
  - {name: pedestal_3, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 90.0]}, half_extents_m: [0.075, 0.0398, 0.5]}
  - {name: pedestal_4, link: base_link, pose: {translation_m: [0.0, 0.0, -0.5], rpy_deg: [0.0, 0.0, 135.0]}, half_extents_m: [0.075, 0.0398, 0.5]}
  - {name: base_1, link: base_link, pose: {translation_m: [0.0, 0.0, 0.04], rpy_deg: [0.0, 0.0, 0.0]}, half_extents_m: [0.075, 0.0398, 0.04]}
  - {name: base_2, link: base_link, pose: {translation_m: [0.0, 0.0, 0.04], rpy_deg: [0.0, 0.0, 45.0]}, half_extents_m: [0.075, 0.0398, 0.04]}
  - {name: base_3, link: base_link, pose: {translation_m: [0.0, 0.0, 0.04], rpy_deg: [0.0, 0.0, 90.0]}, half_extents_m: [0.075, 0.0398, 0.04]}
  - {name: base_4, link: base_link, pose: {translation_m: [0.0, 0.0, 0.04], rpy_deg: [0.0, 0.0, 135.0]}, half_extents_m: [0.075, 0.0398, 0.04]}
  - {name: shoulder, link: shoulder_link, pose: {translation_m: [0.0, 0.07, 0.0]}, half_extents_m: [0.06, 0.07, 0.06]}
  - {name: upper_arm, link: upper_arm_link, pose: {translation_m: [0.0, 0.0, 0.2125]}, half_extents_m: [0.045, 0.045, 0.16]}
  - {name: elbow, link: upper_arm_link, pose: {translation_m: [0.0, -0.06, 0.425]}, half_extents_m: [0.06, 0.06, 0.06]}
  - {name: forearm, link: forearm_link, pose: {translation_m: [0.0, 0.0, 0.2]}, half_extents_m: [0.032, 0.032, 0.15]}
  - {name: wrist_1_housing, link: forearm_link, pose: {translation_m: [0.0, 0.0, 0.39225]}, half_extents_m: [0.045, 0.04, 0.045]}
  - {name: wrist_2_housing, link: wrist_1_link, pose: {translation_m: [0.0, 0.093, 0.0]}, half_extents_m: [0.045, 0.045, 0.05]}
  - {name: wrist_3_housing, link: wrist_2_link, pose: {translation_m: [0.0, 0.02, 0.09465]}, half_extents_m: [0.045, 0.05, 0.045]}
  - {name: flange, link: wrist_3_link, pose: {translation_m: [0.0, 0.075, 0.0]}, half_extents_m: [0.032, 0.0075, 0.032]}
  - {name: gripper, link: tool0, pose: {translation_m: [0.0, 0.0, 0.02]}, half_extents_m: [0.04, 0.04, 0.02]}

# [A] home: the arm upright (shoulder lift and wrist 1 at -90 deg), the "straight up" pose
# of ur_description's zero convention; within every limit and collision-free.
named_poses_deg:
  home: [0.0, -90.0, 0.0, -90.0, 0.0, 0.0]
