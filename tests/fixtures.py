"""Reference values from the paper (Lombai & Szederkenyi), in one place, as printed."""

import math

# Table I as printed: (alpha_{i-1} deg, a_{i-1} m, d_i m, Pc_min deg, Pc_max deg).
TABLE_I_PRINTED = [
    (0.0, 0.0, 0.27, -180.0, 180.0),
    (-90.0, 0.29, 0.0, -240.0, 60.0),
    (180.0, 0.0, 0.0, -230.0, 50.0),
    (-90.0, 0.0, 0.5, -180.0, 180.0),
    (-90.0, 0.0, 0.0, -115.0, 115.0),
    (90.0, 0.0, 0.217, -180.0, 180.0),
]

# Table II per joint (PR-090 x3, PR-070, PW-070 axis 1, PW-070 axis 2).
TABLE_II_VELOCITY_DEG_S = [149.0, 149.0, 149.0, 149.0, 248.0, 320.0]
TABLE_II_ACCELERATION_DEG_S2 = [596.0, 596.0, 596.0, 596.0, 992.0, 1280.0]
TABLE_II_CURRENT_A = [30.0, 30.0, 30.0, 15.0, 15.0, 15.0]
TABLE_II_TORQUE_NM = [206.0, 206.0, 206.0, 73.0, 54.0, 28.0]

# Table III per joint.
TABLE_III_K_B = [2.9116, 2.9116, 2.9116, 0.7347, 0.4871, 0.1572]
TABLE_III_K_M = [0.1419, 0.1419, 0.1419, 0.0567, 0.013, 0.025]

# eq. (11), rad/s^2.
EQ11_V_MAX_RAD_S2 = [10.4, 10.4, 10.4, 10.4, 16.6, 22.3]

# Section III: two 24 V 30 A supplies.
SUPPLY_CURRENT_A = 30.0

# Section VI.A.
PAPER_TARGET_M = [1.0, 1.0, -1.0]
PAPER_WEIGHTS = (15.0, 20.0, 0.01)  # k_T, k_B, k_J
PAPER_H_MIN = [-math.pi / 2, -math.pi / 2.5, 0.5, -math.pi, -math.pi / 2, 0.3, 0.2, 0.04]
PAPER_H_MAX = [math.pi / 2, math.pi / 2, 1.0, math.pi, math.pi / 2, 3.0, 2.0, 0.4]
PAPER_H_OPTIMUM = [0.493, -0.465, 0.858, 0.583, -1.098, 0.586, 0.920, 0.391]
