"""Kinematics of MDH chains: forward kinematics, the ball Jacobian, analytic IK (6R, and
7R given the redundancy parameter), and any 6R arm by elimination."""

from throwplan.kinematics.ik import (
    AnalyticIK,
    IKSolutions,
    SeededIK,
    kinematic_family,
    planning_ik,
)
from throwplan.kinematics.ik_common import KinematicFamily
from throwplan.kinematics.ik_general import GeneralIK, GeneralIKSolutions
from throwplan.kinematics.ik_redundant import RedundantIK, redundant_family
from throwplan.kinematics.jacobian import ball_jacobian, ball_pose_and_jacobian
from throwplan.kinematics.mdh import ball_pose, link_frames

__all__ = [
    "AnalyticIK",
    "GeneralIK",
    "GeneralIKSolutions",
    "IKSolutions",
    "KinematicFamily",
    "RedundantIK",
    "SeededIK",
    "ball_jacobian",
    "ball_pose",
    "kinematic_family",
    "ball_pose_and_jacobian",
    "link_frames",
    "planning_ik",
    "redundant_family",
]
