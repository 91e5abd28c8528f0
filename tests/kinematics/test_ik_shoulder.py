"""The compiled spherical-shoulder 6R IK (a Panda with joint 7 held) against the numpy 7R
solver given q7 and against Pinocchio's forward kinematics of the reduced URDF."""

import numpy as np
import pytest

import throwplan as tp
from throwplan.kinematics import ball_pose
from throwplan.kinematics.ik_common import UNREACHABLE

from tests.helpers import seven_joint_urdf

pin = pytest.importorskip("pinocchio")

POSES = 20_000
POSE_TOL = 1e-9
RECOVERY_TOL_RAD = 1e-6


def _wrapped(x):
    return np.abs((x + np.pi) % (2.0 * np.pi) - np.pi)


@pytest.mark.parametrize("q7", [-2.0, 0.3, 1.9])
def test_the_held_panda_is_solved_as_the_7r_solver_solves_it(q7):
    panda = tp.load_robot("panda")
    held = tp.lock_joint(panda, 7, q7)
    assert tp.kinematic_family(held) is tp.KinematicFamily.SPHERICAL_SHOULDER_6R
    ik = tp.AnalyticIK(held)
    rng = np.random.default_rng(60)
    q = rng.uniform(held.position_lower_rad, held.position_upper_rad, size=(POSES, 6))
    poses = ball_pose(held, q)
    ours = ik.solve(poses)
    # Every reached branch reproduces its pose; the generating configuration is found.
    reached = (ours.flags & UNREACHABLE) == 0
    error = np.abs(ball_pose(held, ours.q_rad[reached])
                   - np.repeat(poses[:, None], ik.n_candidates, axis=1)[reached]).max()
    assert error < POSE_TOL
    assert _wrapped(ours.q_rad - q[:, None]).max(axis=2).min(axis=1).max() < RECOVERY_TOL_RAD
    # The 7R solver at the same q7 finds the same branches (as sets: the refitted frames
    # may order them differently).
    oracle = tp.RedundantIK(panda).solve(poses, q7)
    theirs = (oracle.flags & UNREACHABLE) == 0
    gap = _wrapped(ours.q_rad[:, :, None, :] - oracle.q_rad[:, None, :, :6]).max(axis=3)
    assert np.where(reached, np.where(theirs[:, None, :], gap, np.inf).min(axis=2), 0.0).max() < 1e-9
    assert np.where(theirs, np.where(reached[:, :, None], gap, np.inf).min(axis=1), 0.0).max() < 1e-9
    assert np.array_equal(ours.reach_margin >= 0.0, oracle.reach_margin >= 0.0)


def test_the_held_panda_reproduces_pinocchios_reduced_model():
    panda = tp.load_robot("panda")
    held = tp.lock_joint(panda, 7, 0.7)
    model = pin.buildModelFromUrdf(str(seven_joint_urdf("panda")))
    locked = {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.03, "panda_joint7": 0.7}
    q = pin.neutral(model)
    for name, value in locked.items():
        q[model.idx_qs[model.getJointId(name)]] = value
    reduced = pin.buildReducedModel(model, [model.getJointId(n) for n in locked], q)
    data = reduced.createData()
    rng = np.random.default_rng(61)
    configurations = rng.uniform(held.position_lower_rad, held.position_upper_rad, size=(300, 6))
    tip = reduced.getFrameId("panda_hand_tcp")
    poses = np.empty((300, 4, 4))
    for k, c in enumerate(configurations):
        pin.forwardKinematics(reduced, data, c)
        pin.updateFramePlacements(reduced, data)
        poses[k] = data.oMf[tip].homogeneous  # the ball sits at the TCP (the overlay)
    solutions = tp.AnalyticIK(held).solve(poses)
    gap = _wrapped(solutions.q_rad - configurations[:, None]).max(axis=2).min(axis=1)
    assert gap.max() < RECOVERY_TOL_RAD


def test_unreachable_poses_are_flagged_without_nan():
    held = tp.lock_joint(tp.load_robot("panda"), 7, 0.0)
    poses = np.repeat(np.eye(4)[None], 20, axis=0)
    poses[:, 0, 3] = np.linspace(1.5, 3.0, 20)
    solutions = tp.AnalyticIK(held).solve(poses)
    assert np.all(solutions.flags == UNREACHABLE)
    assert np.all(solutions.q_rad == 0.0) and np.all(solutions.reach_margin < 0.0)
