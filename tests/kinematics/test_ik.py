"""Analytic IK: round trips at scale, branch completeness, limits, unreachable poses."""

import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers import default_description_mapping, random_configurations
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.kinematics import AnalyticIK, ball_pose
from throwplan.kinematics.ik import (
    ELBOW_SINGULAR,
    OUT_OF_LIMITS,
    SHOULDER_SINGULAR,
    UNREACHABLE,
    WRIST_SINGULAR,
    solver_of_tag,
    solver_tag,
)
from throwplan.kinematics.ik_common import IKSolver
from throwplan.robot import robot_from_mapping

SINGULAR = SHOULDER_SINGULAR | ELBOW_SINGULAR | WRIST_SINGULAR
POSE_TOL = 1e-9
SINGULAR_POSE_TOL = 1e-6  # candidates flagged singular lose digits (see ik._SINGULAR_TOL)
RECOVERY_TOL_RAD = 1e-7


def _pose_error(robot, solutions, poses):
    n, s, _ = solutions.q_rad.shape
    reproduced = ball_pose(robot, solutions.q_rad.reshape(-1, 6)).reshape(n, s, 4, 4)
    return np.abs(reproduced - poses[:, None]).max(axis=(2, 3))


def test_round_trip_10k_configurations(robot):
    q = random_configurations(robot, 10_000, seed=30)
    poses = ball_pose(robot, q)
    solutions = AnalyticIK(robot).solve(poses)
    valid = solutions.valid
    assert np.all(solutions.reachable)
    error = _pose_error(robot, solutions, poses)
    regular_candidates = valid & ~solutions.singular
    assert error[regular_candidates].max() < POSE_TOL
    assert error[solutions.singular].max(initial=0.0) < SINGULAR_POSE_TOL
    inside = (solutions.q_rad >= robot.position_lower_rad - 1e-12) & (
        solutions.q_rad <= robot.position_upper_rad + 1e-12
    )
    assert np.all(inside[valid])
    distance = np.abs(solutions.q_rad - q[:, None, :]).max(axis=2)
    distance[~valid] = np.inf
    # At a singularity the generating q is one of a continuum; compare regular poses only.
    regular = ~solutions.singular.any(axis=1)
    assert regular.mean() > 0.999
    assert np.all(distance.min(axis=1)[regular] < RECOVERY_TOL_RAD)


def test_eight_distinct_branches_without_limits():
    data = default_description_mapping()
    for joint in data["joints"]:
        joint["position_limits_deg"] = [-180.0, 180.0]
    wide = robot_from_mapping(data)
    q = random_configurations(wide, 2000, seed=31)
    solutions = AnalyticIK(wide).solve(ball_pose(wide, q))
    counts = solutions.n_valid
    assert np.mean(counts == 8) > 0.999
    # The branches are distinct configurations of the same pose.
    first = solutions.q_rad[0][solutions.valid[0]]
    gaps = np.abs(first[:, None, :] - first[None, :, :]).max(axis=2) + np.eye(len(first)) * 9
    assert gaps.min() > 1e-3


def test_two_pi_shifted_equivalents_are_returned(robot):
    data = default_description_mapping()
    data["joints"][5]["position_limits_deg"] = [-360.0, 360.0]
    wide = robot_from_mapping(data)
    ik = AnalyticIK(wide)
    assert ik.n_candidates == 16
    q = random_configurations(robot, 500, seed=32)
    poses = ball_pose(robot, q)
    solutions = ik.solve(poses)
    # Joint 6 over [-360, 360] deg holds every angle twice, the other ranges are unchanged.
    assert np.array_equal(solutions.n_valid, 2 * AnalyticIK(robot).solve(poses).n_valid)
    assert _pose_error(wide, solutions, poses)[solutions.valid].max() < POSE_TOL
    for k in range(20):
        q6 = solutions.q_rad[k][solutions.valid[k]][:, 5]
        twins = np.where(q6 < 0, q6 + 2 * np.pi, q6 - 2 * np.pi)
        assert np.abs(q6[None, :] - twins[:, None]).min(axis=1).max() < 1e-9


def test_joint_range_not_containing_pi_interval(robot):
    # Joint 2's range [-240, 60] deg: solutions below -180 deg must be found by shifting.
    q = random_configurations(robot, 3000, seed=33)
    q[:, 1] = np.radians(-220.0)
    solutions = AnalyticIK(robot).solve(ball_pose(robot, q))
    assert np.any(solutions.q_rad[solutions.valid][:, 1] < -np.pi)
    distance = np.abs(solutions.q_rad - q[:, None, :]).max(axis=2)
    distance[~solutions.valid] = np.inf
    assert np.all(distance.min(axis=1) < RECOVERY_TOL_RAD)


def test_unreachable_pose_is_flagged_without_nan(robot):
    pose = np.eye(4)
    pose[:3, 3] = [3.0, 0.0, 0.27]
    solutions = AnalyticIK(robot).solve(pose)
    assert not solutions.reachable[0]
    assert np.all(solutions.flags[0] & UNREACHABLE)
    assert np.all(np.isfinite(solutions.q_rad)) and np.all(solutions.q_rad == 0.0)
    assert solutions.n_valid[0] == 0


def test_out_of_limit_branches_are_flagged(robot):
    q = random_configurations(robot, 1000, seed=34)
    solutions = AnalyticIK(robot).solve(ball_pose(robot, q))
    out = (solutions.flags & OUT_OF_LIMITS) != 0
    assert out.any()
    below = solutions.q_rad < robot.position_lower_rad - 1e-12
    above = solutions.q_rad > robot.position_upper_rad + 1e-12
    reachable = (solutions.flags & UNREACHABLE) == 0
    assert np.all((below | above).any(axis=2)[out & reachable])


def test_wrist_singular_pose_is_flagged_and_exact(robot):
    q = random_configurations(robot, 50, seed=35)
    q[:, 4] = 0.0
    poses = ball_pose(robot, q)
    solutions = AnalyticIK(robot).solve(poses)
    assert np.all(np.any((solutions.flags & WRIST_SINGULAR) != 0, axis=1))
    error = _pose_error(robot, solutions, poses)
    assert error[solutions.valid].max() < POSE_TOL


def test_non_spherical_wrist_is_rejected():
    data = default_description_mapping()
    data["joints"][4]["mdh"]["a_m"] = 0.02
    with pytest.raises(UnsupportedKinematicsError, match="spherical wrist"):
        AnalyticIK(robot_from_mapping(data))


def test_bad_pose_is_rejected(robot):
    pose = np.eye(4)
    pose[0, 3] = np.nan
    with pytest.raises(InputError, match="transform_ball_to_world must be finite"):
        AnalyticIK(robot).solve(pose)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6))
def test_property_fk_of_ik_is_identity(robot, unit):
    q = robot.position_lower_rad + np.array(unit) * (robot.position_upper_rad - robot.position_lower_rad)
    pose = ball_pose(robot, q)
    solutions = AnalyticIK(robot).solve(pose)
    assert solutions.reachable[0]
    singular_pose = np.any((solutions.flags & SINGULAR) != 0)
    # At a singularity, the angles lose half their digits: a q exactly on a limit may then
    # land just outside it. Elsewhere the generating q is always among the valid ones.
    assert singular_pose or solutions.n_valid[0] >= 1
    error = _pose_error(robot, solutions, pose[None])
    assert error[solutions.valid & ~solutions.singular].max(initial=0.0) < POSE_TOL
    assert error[solutions.singular].max(initial=0.0) < SINGULAR_POSE_TOL


def test_reach_margin_sign_matches_reachability_and_is_continuous(robot):
    ik = AnalyticIK(robot)
    radii = np.linspace(0.2, 1.4, 241)
    poses = np.tile(np.eye(4), (len(radii), 1, 1))
    poses[:, 0, 3] = radii
    poses[:, 2, 3] = 0.27
    solutions = ik.solve(poses)
    margin = solutions.reach_margin
    assert np.array_equal(margin >= -1e-12, solutions.reachable)
    assert solutions.reachable.any() and not solutions.reachable.all()
    assert np.max(np.abs(np.diff(margin))) < 0.05


def test_solver_tag_names_every_solver_and_back():
    tags = {solver: solver_tag(solver) for solver in IKSolver}
    assert len(set(map(len, tags.values()))) == len(IKSolver)  # one type per solver
    assert all(solver_of_tag(tag) is solver for solver, tag in tags.items())


CHOSEN_SOLVER_ONLY = """
import numpy as np
from throwplan import load_robot
from throwplan.kinematics import AnalyticIK, ball_pose
from throwplan.kinematics import ik, ik_opw, ik_parallel, ik_seeded, ik_shoulder

robot = load_robot("powercube6")
q = (robot.position_lower_rad + robot.position_upper_rad) / 2.0
AnalyticIK(robot).solve(ball_pose(robot, q))
print(len(ik._ik_spherical_kernel.signatures), len(ik_parallel._ik_parallel_kernel.signatures),
      len(ik_opw._ik_opw_kernel.signatures), len(ik_shoulder._ik_shoulder_kernel.signatures),
      len(ik_seeded._ik_seeded_kernel.signatures))
"""


def test_solving_one_arm_compiles_none_of_the_other_solvers(tmp_path):
    # The solver reaches the kernels as a type (solver_tag), so a process compiles only
    # the solver of the arm it solves. An empty cache makes the process compile what it
    # uses (a cached caller would load its callees' code without their dispatchers).
    result = subprocess.run([sys.executable, "-c", CHOSEN_SOLVER_ONLY], capture_output=True,
                            text=True, timeout=600, check=True,
                            env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path)))
    assert result.stdout.split() == ["1", "0", "0", "0", "0"]
