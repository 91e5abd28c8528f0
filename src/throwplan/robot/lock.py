"""A joint held at a position: the arm with one joint fewer, exactly.

With joint j held at q_j, link j is rigidly part of link j - 1 and the arm is a serial
chain of the other joints. :func:`lock_joint` builds that chain's description: MDH frames
fitted to the remaining joint axes (as the URDF import fits them,
:mod:`throwplan.robot.mdh_fit`) at q = 0 with q_j held, every link's mass, centre of mass and
inertia carried into its new frame (links j - 1 and j merged about their joint centre of
mass), collision boxes and visual meshes carried to their bodies, the ball pose into the
new flange frame. A 7R arm with a joint held is then a 6R arm that the throw planner
takes; ``tests/robot/test_lock.py`` compares it with Pinocchio's reduced model
(``buildReducedModel``) of the same URDF.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from throwplan.errors import InputError, RobotDescriptionError
from throwplan.kinematics.mdh import link_frames
from throwplan.robot.description import RobotDescription
from throwplan.robot.robot import Robot
from throwplan.robot.mdh_fit import fit_mdh_frames, mdh_row, pose_mapping


class LockedJoint(NamedTuple):
    """Which joint of which arm is held where."""

    robot: str
    """The name of the arm the joint belongs to (e.g. ``iiwa14``)."""
    joint: int
    """The held joint, 1-based."""
    position_rad: float


def _components(inertia: np.ndarray) -> list[float]:
    return [float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]),
            float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])]


def lock_joint(robot: Robot, joint: int, position_rad: float) -> Robot:
    """``robot`` with joint ``joint`` (1-based) held at ``position_rad``.

    Args:
        robot: A torque-limited arm (a held motor's currents are not modelled).
        joint: The joint to hold, 1..n.
        position_rad: Where it is held, within its limits.

    Returns:
        The arm of the other joints (its name says which joint is held where).

    Raises:
        InputError: for a joint out of 1..n, a position outside its limits or not finite,
            or a motor-driven arm.
    """
    n = robot.n_joints
    if not isinstance(joint, (int, np.integer)) or not 1 <= joint <= n:
        raise InputError(f"joint = {joint!r}; allowed: 1..{n}", field="joint", value=joint,
                         allowed=f"1..{n}")
    j = int(joint) - 1
    lower, upper = float(robot.position_lower_rad[j]), float(robot.position_upper_rad[j])
    if not (math.isfinite(position_rad) and lower <= position_rad <= upper):
        raise InputError(f"joint {joint} ('{robot.joint_names[j]}') held at {position_rad} rad; "
                         f"its limits are [{lower}, {upper}]", field="position_rad",
                         value=position_rad, allowed=f"[{lower}, {upper}]")
    if robot.description.power_supplies:
        raise InputError(f"robot '{robot.name}' is motor-driven; holding a motor's joint "
                         "would leave its holding current out of eqs. (7)-(9)",
                         field="joint", value=joint)
    q0 = np.zeros(n)
    q0[j] = position_rad
    old = np.concatenate([np.eye(4)[None], link_frames(robot, q0)])  # frames 0..n
    keep = [i for i in range(n) if i != j]
    points = np.array([old[i + 1][:3, 3] for i in keep])
    axes = np.array([old[i + 1][:3, 2] for i in keep])
    first_axis, first_point = axes[0], points[0]
    if abs(abs(first_axis[2]) - 1.0) > 1e-9 or np.hypot(first_point[0], first_point[1]) > 1e-9:
        raise InputError(f"holding joint {joint} of '{robot.name}' leaves joint {keep[0] + 1} "
                         "first, whose axis is not the base's z axis (the MDH base frame needs "
                         "it); hold another joint", field="joint", value=joint)
    new = fit_mdh_frames(points, axes, old[n][:3, 3])  # frames 0..n-1
    # Each old body (0 = base, i = link i) belongs to a new body.
    body_of = [0] + [keep.index(i) + 1 if i in keep else j for i in range(n)]
    description = robot.description
    groups: dict[int, list[tuple[float, np.ndarray, np.ndarray]]] = {}
    for i in range(n):
        mass = float(robot.link_mass_kg[i])
        com_world = old[i + 1][:3, :3] @ robot.link_com_m[i] + old[i + 1][:3, 3]
        inertia_world = old[i + 1][:3, :3] @ robot.link_inertia_kg_m2[i] @ old[i + 1][:3, :3].T
        groups.setdefault(body_of[i + 1], []).append((mass, com_world, inertia_world))
    joints = []
    for k, i in enumerate(keep):
        frame = new[k + 1]
        parts = groups.get(k + 1, [])
        mass = sum(m for m, _, _ in parts)
        com_world = (sum(m * c for m, c, _ in parts) / mass if mass > 0.0
                     else frame[:3, 3].copy())
        inertia_world = np.zeros((3, 3))
        for m, c, inertia in parts:
            r = c - com_world
            inertia_world += inertia + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
        rotation = frame[:3, :3]
        inertia_local = rotation.T @ inertia_world @ rotation
        inertia_local = (inertia_local + inertia_local.T) / 2.0
        com_local = rotation.T @ (com_world - frame[:3, 3])
        source = description.joints[i].model_dump()
        source["mdh"] = mdh_row(new[k], frame)
        source["link"] = {"mass_kg": mass, "com_m": [float(v) for v in com_local],
                          "inertia_kg_m2": _components(inertia_local)}
        joints.append(source)
    to_new = [np.linalg.inv(new[body_of[i]]) @ old[i] for i in range(n + 1)]

    def carried(items) -> list[dict]:
        """Boxes or meshes moved to their new body, poses in its new frame."""
        out = []
        for item in items:
            mapping = item.model_dump()
            mapping["link"] = body_of[item.link]
            mapping["pose"] = pose_mapping(to_new[item.link] @ item.pose.matrix())
            out.append(mapping)
        return out

    boxes, visuals = carried(description.collision_boxes), carried(description.visual_meshes)
    ball = np.linalg.inv(new[n - 1]) @ old[n] @ robot.transform_ball_to_flange
    held_deg = math.degrees(position_rad)
    poses = {name: [v for k, v in enumerate(pose) if k != j]
             for name, pose in description.named_poses_deg.items()
             if abs(pose[j] - held_deg) <= 1e-9}
    mapping = description.model_dump()
    mapping.update({
        "name": f"{robot.name}[{robot.joint_names[j]}={held_deg:.6g}deg]",
        "summary": (f"{description.summary}; joint {joint} ('{robot.joint_names[j]}') held at "
                    f"{held_deg:.6g} deg"),
        "sources": list(description.sources) + [
            f"joint {joint} of {robot.name} held at {position_rad!r} rad "
            "(throwplan.robot.lock_joint: frames refitted, links merged)"],
        "joints": joints, "collision_boxes": boxes, "visual_meshes": visuals,
        "transform_ball_to_flange": pose_mapping(ball),
        "release_centre_m": [float(v) for v in robot.release_centre_m],
        "named_poses_deg": poses,
    })
    try:
        return Robot.from_description(RobotDescription.model_validate(mapping))
    except ValueError as error:
        raise RobotDescriptionError(f"holding joint {joint} of '{robot.name}': {error}") from None

