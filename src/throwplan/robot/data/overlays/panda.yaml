# Overlay of the Franka Emika Panda: what its URDF lacks, for `throwplan robot import`.
# The built-in robot `panda` is this overlay applied to example-robot-data's
# robots/panda_description/urdf/panda.urdf (upstream: frankaemika/franka_ros
# franka_description), chain panda_link0 -> panda_hand_tcp
# (tests/robot/test_urdf.py regenerates it and compares).
#
# Sources, per value:
#   [U]  the URDF: kinematics, link masses and inertias, position, velocity and effort
#        limits (87 N m for joints 1-4, 12 N m for joints 5-7).
#   [F]  Franka's published joint limits ("Robot and interface specifications" of the
#        Franka Control Interface documentation): accelerations 15, 7.5, 10, 12.5, 15,
#        20, 20 rad/s^2 and jerks 7500, 3750, 5000, 6250, 7500, 10000, 10000 rad/s^3.
#   [S]  the SRDF that comes with the URDF (panda_description/srdf/panda.srdf).
#   [A]  an assumption of throwplan, with its reasoning beside it; change freely.
#
# [A] Eq. (11)'s bound on the tracking controller's acceleration command: the
# acceleration limit (in rad/s^2), as the paper's Table II / eq. (11) pairs them.
# [A] The fingers hold a 60 mm ball: each finger is locked 30 mm open (of its 0-40 mm),
# so the fingers' masses ride on the hand where they grip.
name: panda
summary: Franka Emika Panda (7 joints), joint torques from the URDF efforts
sources:
  - "[F] acceleration and jerk limits: Franka Control Interface documentation, Robot and interface specifications (joint space limits)"
  - "[A] command bounds, locked fingers, ball pose, named poses: see robot/data/overlays/panda.yaml"
  - "[S] named pose 'ready': the SRDF's default group state (panda_description/srdf/panda.srdf)"
joints:
  panda_joint1: {acceleration_limit_deg_s2: 859.4366926962348, jerk_limit_deg_s3: 429718.3463481174,
                 acceleration_command_limit_rad_s2: 15.0}
  panda_joint2: {acceleration_limit_deg_s2: 429.7183463481174, jerk_limit_deg_s3: 214859.1731740587,
                 acceleration_command_limit_rad_s2: 7.5}
  panda_joint3: {acceleration_limit_deg_s2: 572.9577951308232, jerk_limit_deg_s3: 286478.8975654116,
                 acceleration_command_limit_rad_s2: 10.0}
  panda_joint4: {acceleration_limit_deg_s2: 716.1972439135291, jerk_limit_deg_s3: 358098.6219567645,
                 acceleration_command_limit_rad_s2: 12.5}
  panda_joint5: {acceleration_limit_deg_s2: 859.4366926962348, jerk_limit_deg_s3: 429718.3463481174,
                 acceleration_command_limit_rad_s2: 15.0}
  panda_joint6: {acceleration_limit_deg_s2: 1145.9155902616465, jerk_limit_deg_s3: 572957.7951308232,
                 acceleration_command_limit_rad_s2: 20.0}
  panda_joint7: {acceleration_limit_deg_s2: 1145.9155902616465, jerk_limit_deg_s3: 572957.7951308232,
                 acceleration_command_limit_rad_s2: 20.0}
locked_joints:
  panda_finger_joint1: 0.03
  panda_finger_joint2: 0.03
# [A] The ball centre at the hand's tool centre point, between the fingertips.
transform_ball_to_tip: {translation_m: [0.0, 0.0, 0.0]}
ball_radius_m: 0.03
# [S] ready: the SRDF's default state (joints 2, 4, 6, 7 at -45, -135, 90, 45 deg).
named_poses_deg:
  home: [0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]
