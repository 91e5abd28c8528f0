"""Inverse dynamics against Pinocchio's RNEA on the same description."""

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import random_configurations
from throwplan.dynamics import inverse_dynamics
from throwplan.errors import InputError


def test_rnea_matches_pinocchio_at_1000_states(robot, pin_robot):
    model, data = pin_robot
    rng = np.random.default_rng(40)
    q = random_configurations(robot, 1000, seed=41)
    qd = rng.normal(0.0, 3.0, size=(1000, 6))
    qdd = rng.normal(0.0, 20.0, size=(1000, 6))
    tau = inverse_dynamics(robot, q, qd, qdd)
    reference = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(1000)])
    np.testing.assert_allclose(tau, reference, rtol=0, atol=1e-9)


def test_gravity_torque_matches_pinocchio(robot, pin_robot):
    model, data = pin_robot
    q = random_configurations(robot, 200, seed=42)
    zero = np.zeros_like(q)
    reference = np.array([pin.computeGeneralizedGravity(model, data, qk) for qk in q])
    np.testing.assert_allclose(inverse_dynamics(robot, q, zero, zero), reference, atol=1e-10)


def test_custom_gravity(robot):
    q = random_configurations(robot, 10, seed=43)
    zero = np.zeros_like(q)
    np.testing.assert_allclose(inverse_dynamics(robot, q, zero, zero, gravity_m_s2=[0, 0, 0]),
                               0.0, atol=1e-14)


def test_mismatched_shapes_are_rejected(robot):
    with pytest.raises(InputError, match="same shape"):
        inverse_dynamics(robot, np.zeros((3, 6)), np.zeros((2, 6)), np.zeros((3, 6)))
