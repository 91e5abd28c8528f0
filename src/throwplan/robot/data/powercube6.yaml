# powercube6: the 6-DOF arm of SCHUNK PowerCube modules of Lombai & Szederkenyi.
#
# Sources, per value:
#   [T1]  the paper's Table I (MDH parameters after Craig, joint limits)
#   [T2]  Table II (velocity, acceleration, current, torque per module type)
#   [T3]  Table III (K_B, K_M of eq. (9))
#   [E11] eq. (11) (acceleration command bound of the tracking controller)
#   [A]   an assumption of throwplan, with its reasoning beside it; change freely.
#
# Correction to Table I [T1]: as printed, row 2 has a_1 = 0.29 m and row 3 a_2 = 0, so with
# alpha_2 = 180 deg and d_3 = 0 the axes of joints 2 and 3 coincide and the Jacobian has
# rank 5 everywhere (tests/robot/test_powercube6.py shows it). The 0.29 m upper arm belongs
# to a_2 (a_1 = 0): joint 2 is the shoulder pitch, joint 3 the elbow, 0.29 m apart.
#
# Module assignment [T2]: joints 1-3 are PR-090 (Table III gives them one K_B), joint 4 is
# PR-070, joints 5 and 6 are the two axes of the PW-070 wrist (248 and 320 deg/s, 992 and
# 1280 deg/s^2, which is what eq. (11) gives: 16.6 and 22.3 rad/s^2).
#
# Link masses [A]: the paper gives none. Each link carries the housing of the next module
# (approximate catalogue masses of the PowerCube series: PR-090 about 1.8 kg, PR-070 about
# 0.9 kg, PW-070 about 1.8 kg, split 1.2 / 0.6 kg between its two moving bodies) plus its
# polyamide tube (density about 1.15 g/cm^3, 2-3 mm wall: 0.25 kg for the upper arm,
# 0.4 kg for the forearm). Inertias are those of solid boxes and cylinders of the module
# dimensions, combined by the parallel-axis theorem, about each link's centre of mass.
schema_version: 1
name: powercube6
summary: 6R SCHUNK PowerCube arm of Lombai & Szederkenyi (corrected Table I)

# [A] The spherical release coordinates (theta, phi, r) are centred on the shoulder,
# the frame-1 origin 0.27 m above the base: with the corrected table the paper's
# reported optimum is then kinematically reachable, centred on the base origin it is not.
release_centre_m: [0.0, 0.0, 0.27]

# [A] T_ball: the ball frame's axes are the flange's (its z axis is joint 6's axis, so
# the spin omega of the release frame is joint-6 rotation) and the ball centre sits
# 0.05 m beyond the flange along z, the middle of a short gripper's fingers.
transform_ball_to_flange:
  translation_m: [0.0, 0.0, 0.05]
  rpy_deg: [0.0, 0.0, 0.0]

# [A] Jerk limits: the paper gives none. 20 times the acceleration limit per second (the
# full acceleration reached in 50 ms, well inside the 17 ms-per-command ramp interface).
joints:
  - name: joint1
    mdh: {alpha_deg: 0.0, a_m: 0.0, d_m: 0.27, theta_offset_deg: 0.0}   # [T1]
    position_limits_deg: [-180.0, 180.0]                               # [T1]
    velocity_limit_deg_s: 149.0                                        # [T2] PR-090
    acceleration_limit_deg_s2: 596.0                                   # [T2] PR-090
    jerk_limit_deg_s3: 11920.0                                         # [A]
    acceleration_command_limit_rad_s2: 10.4                            # [E11]
    motor: {model: PR-090, current_limit_a: 30.0, k_b_a_s_per_rad: 2.9116,
            k_m_a_per_nm: 0.1419, torque_limit_nm: 206.0}               # [T2] [T3]
    link:   # [A] PR-090 housing of joint 2 and its bracket, centred on the shoulder
      mass_kg: 2.0
      com_m: [0.0, 0.0, 0.0]
      inertia_kg_m2: [0.004167, 0.004167, 0.0027, 0.0, 0.0, 0.0]        # box 0.09x0.09x0.13 m
  - name: joint2
    mdh: {alpha_deg: -90.0, a_m: 0.0, d_m: 0.0, theta_offset_deg: 0.0}  # [T1], a_1 corrected to 0
    position_limits_deg: [-240.0, 60.0]                                # [T1]
    velocity_limit_deg_s: 149.0                                        # [T2] PR-090
    acceleration_limit_deg_s2: 596.0                                   # [T2] PR-090
    jerk_limit_deg_s3: 11920.0                                         # [A]
    acceleration_command_limit_rad_s2: 10.4                            # [E11]
    motor: {model: PR-090, current_limit_a: 30.0, k_b_a_s_per_rad: 2.9116,
            k_m_a_per_nm: 0.1419, torque_limit_nm: 206.0}               # [T2] [T3]
    link:   # [A] upper-arm tube (0.25 kg) + PR-090 of joint 3 at the elbow (1.8 kg)
      mass_kg: 2.05
      com_m: [0.2723, 0.0, 0.0]
      inertia_kg_m2: [0.00263, 0.010217, 0.010217, 0.0, 0.0, 0.0]
  - name: joint3
    mdh: {alpha_deg: 180.0, a_m: 0.29, d_m: 0.0, theta_offset_deg: 0.0} # [T1], a_2 = 0.29 m corrected
    position_limits_deg: [-230.0, 50.0]                                # [T1]
    velocity_limit_deg_s: 149.0                                        # [T2] PR-090
    acceleration_limit_deg_s2: 596.0                                   # [T2] PR-090
    jerk_limit_deg_s3: 11920.0                                         # [A]
    acceleration_command_limit_rad_s2: 10.4                            # [E11]
    motor: {model: PR-090, current_limit_a: 30.0, k_b_a_s_per_rad: 2.9116,
            k_m_a_per_nm: 0.1419, torque_limit_nm: 206.0}               # [T2] [T3]
    link:   # [A] forearm tube (0.4 kg, along y_3) + PR-070 of joint 4 near the elbow (0.9 kg)
      mass_kg: 1.3
      com_m: [0.0, 0.1462, 0.0]
      inertia_kg_m2: [0.015962, 0.00098, 0.015962, 0.0, 0.0, 0.0]
  - name: joint4
    mdh: {alpha_deg: -90.0, a_m: 0.0, d_m: 0.5, theta_offset_deg: 0.0}  # [T1]
    position_limits_deg: [-180.0, 180.0]                               # [T1]
    velocity_limit_deg_s: 149.0                                        # [T2] PR-070
    acceleration_limit_deg_s2: 596.0                                   # [T2] PR-070
    jerk_limit_deg_s3: 11920.0                                         # [A]
    acceleration_command_limit_rad_s2: 10.4                            # [E11]
    motor: {model: PR-070, current_limit_a: 15.0, k_b_a_s_per_rad: 0.7347,
            k_m_a_per_nm: 0.0567, torque_limit_nm: 73.0}                # [T2] [T3]
    link:   # [A] PW-070 housing (first moving body), just behind the wrist centre
      mass_kg: 1.2
      com_m: [0.0, 0.0, -0.05]
      inertia_kg_m2: [0.00193, 0.00193, 0.00098, 0.0, 0.0, 0.0]         # box 0.07x0.07x0.12 m
  - name: joint5
    mdh: {alpha_deg: -90.0, a_m: 0.0, d_m: 0.0, theta_offset_deg: 0.0}  # [T1]
    position_limits_deg: [-115.0, 115.0]                               # [T1]
    velocity_limit_deg_s: 248.0                                        # [T2] PW-070 axis 1
    acceleration_limit_deg_s2: 992.0                                   # [T2] PW-070 axis 1
    jerk_limit_deg_s3: 19840.0                                         # [A]
    acceleration_command_limit_rad_s2: 16.6                            # [E11]
    motor: {model: PW-070 axis 1, current_limit_a: 15.0, k_b_a_s_per_rad: 0.4871,
            k_m_a_per_nm: 0.013, torque_limit_nm: 54.0}                 # [T2] [T3] (K_M from manufacturer)
    link:   # [A] PW-070 pitch body, centred on the wrist
      mass_kg: 0.6
      com_m: [0.0, 0.0, 0.0]
      inertia_kg_m2: [0.00049, 0.00049, 0.00049, 0.0, 0.0, 0.0]         # box 0.07 m cube
  - name: joint6
    mdh: {alpha_deg: 90.0, a_m: 0.0, d_m: 0.217, theta_offset_deg: 0.0} # [T1]
    position_limits_deg: [-180.0, 180.0]                               # [T1]
    velocity_limit_deg_s: 320.0                                        # [T2] PW-070 axis 2
    acceleration_limit_deg_s2: 1280.0                                  # [T2] PW-070 axis 2
    jerk_limit_deg_s3: 25600.0                                         # [A]
    acceleration_command_limit_rad_s2: 22.3                            # [E11]
    motor: {model: PW-070 axis 2, current_limit_a: 15.0, k_b_a_s_per_rad: 0.1572,
            k_m_a_per_nm: 0.025, torque_limit_nm: 28.0}                 # [T2] [T3] (K_M from manufacturer)
    link:   # [A] flange, light gripper and ball (ball mass neglected, as in the paper)
      mass_kg: 0.5
      com_m: [0.0, 0.0, 0.03]
      inertia_kg_m2: [0.000617, 0.000617, 0.0004, 0.0, 0.0, 0.0]        # cylinder r 0.04, l 0.1 m

# Two 24 V, 30 A supplies (Section III). [A] The paper does not say which motor is on
# which; this split balances the velocity currents K_B * Vc (15.1 A vs 12.5 A).
power_supplies:
  - {name: supply1, current_limit_a: 30.0, motors: [1, 2]}
  - {name: supply2, current_limit_a: 30.0, motors: [3, 4, 5, 6]}

# [A] Oriented boxes after the paper's Fig. 1 (3-5 per link is the paper's count; we use
# 1-2 per body), sized from the module envelopes (PR-090: 90 mm square, PR-070: 70 mm,
# PW-070: 70 mm) and 60 mm polyamide tubes. Poses are in each link's MDH frame at the
# corrected Table I: frame 2's x axis runs along the upper arm to the elbow (0.29 m),
# frame 3's y axis along the forearm to the wrist centre (0.5 m), frame 5's -y axis from
# the wrist centre to the flange (0.217 m). Link 0 is the base: the joint-1 module and the
# steel support (plate and tube) the paper's robot stands on, down to the floor at -1 m.
collision_boxes:
  - {name: support_tube, link: 0, pose: {translation_m: [0.0, 0.0, -0.55]}, half_extents_m: [0.06, 0.06, 0.45]}
  - {name: support_plate, link: 0, pose: {translation_m: [0.0, 0.0, -0.05]}, half_extents_m: [0.15, 0.15, 0.05]}
  - {name: joint1_module, link: 0, pose: {translation_m: [0.0, 0.0, 0.1]}, half_extents_m: [0.045, 0.045, 0.1]}
  - {name: joint2_module, link: 1, pose: {translation_m: [0.0, 0.0, 0.0]}, half_extents_m: [0.045, 0.075, 0.045]}
  - {name: upper_arm_tube, link: 2, pose: {translation_m: [0.145, 0.0, 0.0]}, half_extents_m: [0.095, 0.03, 0.03]}
  - {name: joint3_module, link: 2, pose: {translation_m: [0.29, 0.0, 0.0]}, half_extents_m: [0.045, 0.045, 0.075]}
  - {name: joint4_module, link: 3, pose: {translation_m: [0.0, 0.12, 0.0]}, half_extents_m: [0.035, 0.06, 0.035]}
  - {name: forearm_tube, link: 3, pose: {translation_m: [0.0, 0.30, 0.0]}, half_extents_m: [0.03, 0.12, 0.03]}
  - {name: wrist_housing, link: 4, pose: {translation_m: [0.0, 0.0, -0.04]}, half_extents_m: [0.035, 0.035, 0.04]}
  - {name: wrist_body, link: 5, pose: {translation_m: [0.0, -0.10, 0.0]}, half_extents_m: [0.03, 0.09, 0.03]}
  - {name: gripper, link: 6, pose: {translation_m: [0.0, 0.0, 0.015]}, half_extents_m: [0.04, 0.04, 0.015]}

# [A] A tennis-ball-sized ball.
ball_radius_m: 0.03

# [A] home: the zero configuration of Table I's MDH frames (within every joint's limits,
# clear of the support tube and the floor); the pose `plan --start-q home` starts from.
named_poses_deg:
  home: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
