# Overlay of the KUKA LBR iiwa 14 R820: what its URDF lacks, for `throwplan robot import`.
# The built-in robot `iiwa14` is this overlay applied to robot/data/urdf/iiwa14.urdf
# (written from published values; its header names them), chain iiwa_link_0 ->
# iiwa_link_ee (tests/robot/test_urdf.py regenerates it and compares).
#
# Sources, per value:
#   [U]  the URDF: kinematics, link masses and inertias, position, velocity and effort
#        limits, collision cylinders (see its header).
#   [L]  accelerations 8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72 rad/s^2: measured on
#        the arm, C. Larsen, "Including a Collaborative Robot in Digital Twin
#        Manufacturing Systems", Chalmers 2019, Table 4 (as Drake's iiwa model uses them).
#   [A]  an assumption of throwplan, with its reasoning beside it; change freely.
#
# [A] Jerk limits: 20 times the acceleration limit per second (the full acceleration in
# 50 ms), as for powercube6 and the UR arms.
# [A] Eq. (11)'s bound on the tracking controller's acceleration command: the
# acceleration limit (in rad/s^2).
name: iiwa14
summary: KUKA LBR iiwa 14 R820 (7 joints), joint torques from the URDF efforts
sources:
  - "[L] acceleration limits: C. Larsen, Chalmers 2019, Table 4 (measured)"
  - "[A] jerk and command bounds, ball pose, named poses: see robot/data/overlays/iiwa14.yaml"
joints:
  iiwa_joint_1: {acceleration_limit_deg_s2: 491.0248, jerk_limit_deg_s3: 9820.497,
                 acceleration_command_limit_rad_s2: 8.57}
  iiwa_joint_2: {acceleration_limit_deg_s2: 491.0248, jerk_limit_deg_s3: 9820.497,
                 acceleration_command_limit_rad_s2: 8.57}
  iiwa_joint_3: {acceleration_limit_deg_s2: 500.7651, jerk_limit_deg_s3: 10015.302,
                 acceleration_command_limit_rad_s2: 8.74}
  iiwa_joint_4: {acceleration_limit_deg_s2: 650.8801, jerk_limit_deg_s3: 13017.601,
                 acceleration_command_limit_rad_s2: 11.36}
  iiwa_joint_5: {acceleration_limit_deg_s2: 700.7274, jerk_limit_deg_s3: 14014.548,
                 acceleration_command_limit_rad_s2: 12.23}
  iiwa_joint_6: {acceleration_limit_deg_s2: 900.6897, jerk_limit_deg_s3: 18013.793,
                 acceleration_command_limit_rad_s2: 15.72}
  iiwa_joint_7: {acceleration_limit_deg_s2: 900.6897, jerk_limit_deg_s3: 18013.793,
                 acceleration_command_limit_rad_s2: 15.72}
# [A] The ball centre 0.1 m beyond the media flange along its z axis, between the fingers
# of a parallel gripper of that length.
transform_ball_to_tip: {translation_m: [0.0, 0.0, 0.1]}
ball_radius_m: 0.03
# [A] home: the upright arm bent at the elbow (joints 2, 4, 6 at 30, -60, 30 deg), within
# every limit; the wrist points up.
named_poses_deg:
  home: [0.0, 30.0, 0.0, -60.0, 0.0, 30.0, 0.0]
