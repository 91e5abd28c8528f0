"""The built-in arm against the paper's tables, and the printed Table I's rank deficiency."""

import math
import re

import numpy as np
import pytest

from tests import fixtures
from tests.helpers import default_description_mapping, random_configurations
from throwplan.errors import UnsupportedKinematicsError
from throwplan.kinematics import AnalyticIK, ball_jacobian
from throwplan.robot import robot_from_mapping


def _printed_table_robot():
    data = default_description_mapping()
    for joint, (alpha, a, d, lo, hi) in zip(data["joints"], fixtures.TABLE_I_PRINTED):
        joint["mdh"] = {"alpha_deg": alpha, "a_m": a, "d_m": d, "theta_offset_deg": 0.0}
        joint["position_limits_deg"] = [lo, hi]
    return robot_from_mapping(data)


def test_tables_ii_iii_and_eq11(robot):
    deg = np.radians
    np.testing.assert_allclose(robot.velocity_limit_rad_s, deg(fixtures.TABLE_II_VELOCITY_DEG_S))
    np.testing.assert_allclose(robot.acceleration_limit_rad_s2,
                               deg(fixtures.TABLE_II_ACCELERATION_DEG_S2))
    np.testing.assert_allclose(robot.motor_current_limit_a, fixtures.TABLE_II_CURRENT_A)
    np.testing.assert_allclose(robot.k_b_a_s_per_rad, fixtures.TABLE_III_K_B)
    np.testing.assert_allclose(robot.k_m_a_per_nm, fixtures.TABLE_III_K_M)
    np.testing.assert_allclose(robot.acceleration_command_limit_rad_s2, fixtures.EQ11_V_MAX_RAD_S2)
    np.testing.assert_allclose(robot.supply_current_limit_a, fixtures.SUPPLY_CURRENT_A)
    torques = [j.motor.torque_limit_nm for j in robot.description.joints]
    np.testing.assert_allclose(torques, fixtures.TABLE_II_TORQUE_NM)


def test_eq11_matches_table_ii_wrist_accelerations(robot):
    # The PW-070 assignment of joints 5 and 6 is what makes eq. (11) agree with Table II:
    # 992 and 1280 deg/s^2 are 17.3 and 22.3 rad/s^2 against eq. (11)'s 16.6 and 22.3.
    np.testing.assert_allclose(robot.acceleration_limit_rad_s2, fixtures.EQ11_V_MAX_RAD_S2,
                               rtol=0.05)


def test_corrected_table_i_differs_only_in_a1_a2(robot):
    for i, (alpha, a, d, lo, hi) in enumerate(fixtures.TABLE_I_PRINTED):
        assert math.degrees(robot.mdh_alpha_rad[i]) == pytest.approx(alpha)
        assert robot.mdh_d_m[i] == pytest.approx(d)
        assert math.degrees(robot.position_lower_rad[i]) == pytest.approx(lo)
        assert math.degrees(robot.position_upper_rad[i]) == pytest.approx(hi)
        if i not in (1, 2):
            assert robot.mdh_a_m[i] == pytest.approx(a)
    assert robot.mdh_a_m[1] == 0.0 and robot.mdh_a_m[2] == pytest.approx(0.29)


def test_printed_table_is_rank_deficient_everywhere():
    printed = _printed_table_robot()
    q = random_configurations(printed, 500, seed=1)
    sigma = np.linalg.svd(ball_jacobian(printed, q), compute_uv=False)
    assert np.all(sigma[:, 5] < 1e-12), "printed Table I: joints 2 and 3 are coaxial"
    assert np.all(sigma[:, 4] > 1e-6)
    with pytest.raises(UnsupportedKinematicsError, match="a_1 = 0.29"):
        AnalyticIK(printed)


def test_corrected_table_is_generically_full_rank(robot):
    q = random_configurations(robot, 500, seed=2)
    sigma = np.linalg.svd(ball_jacobian(robot, q), compute_uv=False)
    assert np.median(sigma[:, 5]) > 1e-2


def test_summary_lists_every_joint(robot):
    lines = robot.summary().splitlines()
    joint_lines = [line for line in lines if re.match(r"^ [1-6]  ", line)]
    assert len(joint_lines) == 6
    assert " supply supply1: 30.0 A feeds motors [1, 2]" in lines
