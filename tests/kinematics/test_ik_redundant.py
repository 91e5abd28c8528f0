"""7R IK given the redundancy parameter (Panda: q7, iiwa: the arm angle), against
Pinocchio's forward kinematics of the arms' URDFs: 10^5 random poses per arm, every
branch reproducing its pose, the generating configuration among the branches."""

import math

import numpy as np
import pytest
import yaml

import throwplan as tp
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.kinematics import ball_pose
from throwplan.kinematics.ik_common import INVALID, OUT_OF_LIMITS, UNREACHABLE
from throwplan.robot.description import Pose, RobotDescription
from throwplan.robot.robot import Robot

from tests.helpers import SEVEN_JOINT_ARMS, overlay_path, seven_joint_urdf

pin = pytest.importorskip("pinocchio")

POSES = 100_000
POSE_TOL = 1e-9  # every reachable branch reproduces its pose (rotation and metres)
RECOVERY_TOL_RAD = 1e-6  # the generating configuration is a branch (as for the 6R tests)
PARAMETER_TOL_RAD = 1e-9

def _overlay(name):
    return yaml.safe_load(overlay_path(name).read_text())


def _pinocchio_poses(name, q):
    """Ball poses of q by Pinocchio's model of the URDF: the tip link's frame in the base
    link's, times the overlay's ball pose, the locked joints at the overlay's values."""
    _, base, tip = SEVEN_JOINT_ARMS[name]
    overlay = _overlay(name)
    model = pin.buildModelFromUrdf(str(seven_joint_urdf(name)))
    data = model.createData()
    ball_in_tip = Pose(**overlay["transform_ball_to_tip"]).matrix()
    full = np.zeros(model.nq)
    for joint, value in overlay.get("locked_joints", {}).items():
        full[model.idx_qs[model.getJointId(joint)]] = value
    index = [model.idx_qs[model.getJointId(j)] for j in overlay["joints"]]
    base_id, tip_id = model.getFrameId(base), model.getFrameId(tip)
    poses = np.empty((len(q), 4, 4))
    for k in range(len(q)):
        full[index] = q[k]
        pin.forwardKinematics(model, data, full)
        pin.updateFramePlacements(model, data)
        poses[k] = (np.linalg.inv(data.oMf[base_id].homogeneous) @ data.oMf[tip_id].homogeneous
                    @ ball_in_tip)
    return poses


@pytest.fixture(scope="module", params=sorted(SEVEN_JOINT_ARMS))
def arm(request):
    name = request.param
    robot = tp.load_robot(name)
    rng = np.random.default_rng(21)
    q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(POSES, 7))
    return name, robot, q, _pinocchio_poses(name, q)


def _wrapped(x):
    return np.abs((x + math.pi) % (2.0 * math.pi) - math.pi)


def test_the_builtin_7r_arms_are_classified(arm):
    name, robot, _, _ = arm
    expected = {"panda": tp.KinematicFamily.SPHERICAL_SHOULDER, "iiwa14": tp.KinematicFamily.SRS}
    assert tp.kinematic_family(robot) is expected[name]
    assert tp.RedundantIK(robot).parameter_name == {"panda": "q7_rad",
                                                    "iiwa14": "arm_angle_rad"}[name]


def test_ball_pose_of_the_7r_arms_equals_pinocchio(arm):
    name, robot, q, poses = arm
    assert np.abs(ball_pose(robot, q[:5000]) - poses[:5000]).max() < 1e-12


def test_every_branch_reproduces_its_pose_on_1e5_pinocchio_poses(arm):
    name, robot, q, poses = arm
    ik = tp.RedundantIK(robot)
    solutions = ik.solve(poses, ik.parameter_of(q))
    assert solutions.q_rad.shape == (POSES, 8, 7)
    assert np.all(np.isfinite(solutions.q_rad))
    reached = (solutions.flags & UNREACHABLE) == 0
    assert reached.any(axis=1).all()  # every generated pose is reachable
    assert np.all(solutions.reach_margin >= 0.0)
    candidates = solutions.q_rad[reached]
    expected = np.repeat(poses[:, None], 8, axis=1)[reached]
    assert np.abs(ball_pose(robot, candidates) - expected).max() < POSE_TOL
    # The flag says exactly which branches leave the joint ranges.
    outside = np.any((candidates < robot.position_lower_rad - 1e-12)
                     | (candidates > robot.position_upper_rad + 1e-12), axis=1)
    assert np.array_equal(outside, (solutions.flags[reached] & OUT_OF_LIMITS) != 0)


def test_the_generating_configuration_is_recovered_with_its_parameter(arm):
    name, robot, q, poses = arm
    ik = tp.RedundantIK(robot)
    parameter = ik.parameter_of(q)
    solutions = ik.solve(poses, parameter)
    distance = _wrapped(solutions.q_rad - q[:, None, :]).max(axis=2)
    best = distance.argmin(axis=1)
    assert distance[np.arange(POSES), best].max() < RECOVERY_TOL_RAD
    assert np.all((solutions.flags[np.arange(POSES), best] & INVALID) == 0)
    # Every reached branch lies on the same self-motion: it has the given parameter.
    reached = (solutions.flags & UNREACHABLE) == 0
    of_branches = ik.parameter_of(solutions.q_rad[reached])
    given = np.repeat(parameter[:, None], 8, axis=1)[reached]
    assert _wrapped(of_branches - given).max() < PARAMETER_TOL_RAD


def _variant(robot: Robot, rng, family) -> Robot:
    """A random arm of the same family: every MDH length the family leaves free perturbed
    (the elbow and wrist offsets), the twists kept at +/-90 deg."""
    mapping = robot.description.model_dump(mode="json")
    free = {tp.KinematicFamily.SRS: {"a_m": (3, 4), "d_m": (2, 3, 4)},
            tp.KinematicFamily.SPHERICAL_SHOULDER: {"a_m": (3, 4, 6), "d_m": (2, 3, 4, 6)}}
    for key, rows in free[family].items():
        for row in rows:
            mapping["joints"][row]["mdh"][key] = float(rng.uniform(-0.3, 0.3))
    for row in range(1, 7):
        mapping["joints"][row]["mdh"]["alpha_deg"] = float(rng.choice([-90.0, 90.0]))
        mapping["joints"][row]["mdh"]["theta_offset_deg"] = float(rng.uniform(-180, 180))
    return Robot.from_description(RobotDescription.model_validate(mapping))


@pytest.mark.parametrize("name", sorted(SEVEN_JOINT_ARMS))
def test_random_arms_of_each_family_are_solved_exactly(name):
    base = tp.load_robot(name)
    rng = np.random.default_rng(22)
    for case in range(20):
        robot = _variant(base, rng, tp.kinematic_family(base))
        if tp.kinematic_family(robot) is not tp.kinematic_family(base):
            continue  # an offset landed on a structural zero of the stricter class
        ik = tp.RedundantIK(robot)
        q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(2000, 7))
        poses = ball_pose(robot, q)
        solutions = ik.solve(poses, ik.parameter_of(q))
        distance = _wrapped(solutions.q_rad - q[:, None, :]).max(axis=2).min(axis=1)
        assert distance.max() < RECOVERY_TOL_RAD, case
        reached = (solutions.flags & UNREACHABLE) == 0
        error = np.abs(ball_pose(robot, solutions.q_rad[reached])
                       - np.repeat(poses[:, None], 8, axis=1)[reached]).max()
        assert error < POSE_TOL, case


@pytest.mark.parametrize("name", sorted(SEVEN_JOINT_ARMS))
def test_poses_out_of_reach_are_flagged_with_a_negative_margin_and_no_nan(name):
    robot = tp.load_robot(name)
    ik = tp.RedundantIK(robot)
    poses = np.repeat(np.eye(4)[None], 50, axis=0)
    poses[:, :3, 3] = np.random.default_rng(23).normal(size=(50, 3))
    poses[:, :3, 3] *= (3.0 / np.linalg.norm(poses[:, :3, 3], axis=1))[:, None]
    low, high = ik.parameter_bounds_rad
    solutions = ik.solve(poses, (low + high) / 2.0)
    assert np.all(solutions.flags == UNREACHABLE)
    assert np.all(solutions.q_rad == 0.0)
    assert np.all(solutions.reach_margin < 0.0)


def test_the_reach_margin_is_continuous_across_the_workspace_boundary():
    # Poses moved outwards along a ray: the margin falls through zero where the branches
    # stop existing, without a jump.
    robot = tp.load_robot("iiwa14")
    ik = tp.RedundantIK(robot)
    pose = ball_pose(robot, np.radians([10.0, 40.0, 0.0, -30.0, 0.0, 20.0, 0.0]))
    scale = np.linspace(1.0, 1.6, 2001)
    poses = np.repeat(pose[None], len(scale), axis=0)
    poses[:, :3, 3] = pose[:3, 3] * scale[:, None]
    margin = ik.solve(poses, 0.3).reach_margin
    assert margin[0] > 0.0 and margin[-1] < 0.0
    assert np.abs(np.diff(margin)).max() < 0.01
    reachable = ik.solve(poses, 0.3).reachable
    assert np.array_equal(reachable, margin >= -1e-12)


def test_misfits_and_bad_parameters_are_refused_by_name():
    with pytest.raises(UnsupportedKinematicsError, match="has 6 joints"):
        tp.RedundantIK(tp.load_robot("powercube6"))
    mapping = tp.load_robot("panda").description.model_dump(mode="json")
    mapping["joints"][5]["mdh"]["a_m"] = 0.05  # axes 5 and 6 no longer meet
    offset = Robot.from_description(RobotDescription.model_validate(mapping))
    assert tp.kinematic_family(offset) is tp.KinematicFamily.GENERAL_7R
    with pytest.raises(UnsupportedKinematicsError, match=r"a_5 \(row 6 a_m\) = 0.05"):
        tp.RedundantIK(offset)
    ik = tp.RedundantIK(tp.load_robot("panda"))
    pose = ball_pose(ik.robot, np.radians([0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]))
    with pytest.raises(InputError, match="q7_rad = 4.0") as error:
        ik.solve(pose, 4.0)
    assert error.value.field == "q7_rad"
    with pytest.raises(InputError, match="q7_rad must be one finite value"):
        ik.solve(pose, [math.nan])


def test_eaik_with_q7_locked_finds_no_panda_solution_we_miss():
    # eaik (subproblem decomposition) solves the Panda with joint 7 locked at each of 8
    # values; every exact solution it returns must be among our branches at that q7.
    from eaik.IK_HP import HPRobot

    from throwplan.kinematics import link_frames

    robot = tp.load_robot("panda")
    ik = tp.RedundantIK(robot)
    frames = link_frames(robot, np.zeros(7))
    axes = np.array([f[:3, 2] for f in frames])
    points = np.array([f[:3, 3] for f in frames])
    offsets = np.vstack([points[:1], np.diff(points, axis=0), np.zeros((1, 3))])
    rng = np.random.default_rng(24)
    found = missing = 0
    for q7 in np.linspace(robot.position_lower_rad[6] + 0.1, robot.position_upper_rad[6] - 0.1, 8):
        twin = HPRobot(axes, offsets, fixed_axes=[(6, float(q7))])
        end = np.linalg.inv(twin.fwdKin(np.r_[np.zeros(6), q7])) @ link_frames(
            robot, np.r_[np.zeros(6), q7])[6]
        q = rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(300, 7))
        q[:, 6] = q7
        poses = ball_pose(robot, q)
        ours = ik.solve(poses, q7)
        reached = (ours.flags & UNREACHABLE) == 0
        flange = poses @ np.linalg.inv(robot.transform_ball_to_flange)
        for k, result in enumerate(twin.IK_batched(flange @ np.linalg.inv(end), 1)):
            for solution, least_squares in zip(result.Q, result.is_LS):
                if least_squares:
                    continue
                found += 1
                gap = _wrapped(ours.q_rad[k, :, :6] - solution[:6]).max(axis=1)
                gap[~reached[k]] = np.inf
                missing += gap.min() > RECOVERY_TOL_RAD
    assert found > 2000
    assert missing == 0
