"""The compiled robot: a description turned into SI, radian, read-only numpy arrays.

Kernels (kinematics, dynamics, the throw model) read only :class:`Robot`; the file
schema lives in :mod:`throwplan.robot.description`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.robot.description import NUM_JOINTS, RobotDescription, inertia_matrix


class DriveModel(StrEnum):
    """What limits a joint's effort: the name of the sixth per-joint margin group."""

    MOTOR_CURRENT = "motor_current"
    """Motors and supplies of eqs. (7)-(9): I_j = K_B |qd_j| + K_M |tau_j| <= C_max."""
    TORQUE = "torque"
    """No motor model (a URDF arm): |tau_j| <= tau_max,j, the URDF effort."""


class DriveLoad(NamedTuple):
    """The per-joint load L_j = rate |qd_j| + torque |tau_j| <= limit_j the planner bounds:
    the motor current (A) for motors, |tau_j| (N m) for torque-limited joints."""

    rate_coefficient: np.ndarray
    torque_coefficient: np.ndarray
    limit: np.ndarray
    unit: str


def shoulder_point_m(description: RobotDescription) -> np.ndarray:
    """The shoulder: the point midway between the closest points of joint axes 1 and 2 at
    q = 0 (their intersection when they meet; frame 1's origin when they are parallel),
    in the base frame."""
    frames = [np.eye(4)]
    for joint in description.joints[:2]:
        row = joint.mdh
        alpha, theta = math.radians(row.alpha_deg), math.radians(row.theta_offset_deg)
        ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
        link = np.array([[ct, -st, 0.0, row.a_m], [st * ca, ct * ca, -sa, -sa * row.d_m],
                         [st * sa, ct * sa, ca, ca * row.d_m], [0.0, 0.0, 0.0, 1.0]])
        frames.append(frames[-1] @ link)
    p1, u1 = frames[1][:3, 3], frames[1][:3, 2]
    p2, u2 = frames[2][:3, 3], frames[2][:3, 2]
    b, w = float(u1 @ u2), p1 - p2
    denominator = 1.0 - b * b
    if denominator < 1e-12:
        return p1
    s1 = (b * float(u2 @ w) - float(u1 @ w)) / denominator
    s2 = (float(u2 @ w) - b * float(u1 @ w)) / denominator
    return (p1 + s1 * u1 + p2 + s2 * u2) / 2.0


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(array, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Robot:
    """A serial 6R (or 7R) arm in SI units and radians.

    Attributes:
        name: Robot name from the description.
        joint_names: Joint names, n entries (n = 6, or 7 on a redundant arm).
        mdh_alpha_rad: alpha_{i-1} of each MDH row, array (n,).
        mdh_a_m: a_{i-1} of each MDH row, array (n,).
        mdh_d_m: d_i of each MDH row, array (n,).
        mdh_theta_offset_rad: theta_i - q_i, array (n,).
        position_lower_rad: Pc_min, array (n,).
        position_upper_rad: Pc_max, array (n,).
        velocity_limit_rad_s: Vc, array (n,).
        acceleration_limit_rad_s2: Ac, array (n,).
        jerk_limit_rad_s3: Jc, array (n,).
        acceleration_command_limit_rad_s2: eq. (11) bound on the commanded acceleration, (n,).
        drive: Whether motors (eq. (9)) or joint torques limit the effort.
        motor_current_limit_a: C_max, array (n,); zeros without motors.
        k_b_a_s_per_rad: K_B of eq. (9), array (n,); zeros without motors.
        k_m_a_per_nm: K_M of eq. (9), array (n,); zeros without motors.
        joint_torque_limit_nm: tau_max: the rated torque of each motor, or the URDF
            effort of a torque-limited joint, array (n,).
        supply_current_limit_a: Cc_k, array (n_supplies,) (no supplies without motors).
        supply_feeds_motor: True where supply k feeds motor j, bool array (n_supplies, n).
        link_mass_kg: array (n,).
        link_com_m: centre of mass of link i in frame i, array (n, 3).
        link_inertia_kg_m2: inertia about the centre of mass, frame-i axes, array (n, 3, 3).
        transform_ball_to_flange: T_ball, the ball frame in the flange frame, array (4, 4).
        release_centre_m: origin of the spherical release coordinates, base frame, (3,).
        description: The validated description this robot was built from.
    """

    name: str
    joint_names: tuple[str, ...]
    mdh_alpha_rad: np.ndarray
    mdh_a_m: np.ndarray
    mdh_d_m: np.ndarray
    mdh_theta_offset_rad: np.ndarray
    position_lower_rad: np.ndarray
    position_upper_rad: np.ndarray
    velocity_limit_rad_s: np.ndarray
    acceleration_limit_rad_s2: np.ndarray
    jerk_limit_rad_s3: np.ndarray
    acceleration_command_limit_rad_s2: np.ndarray
    drive: DriveModel
    motor_current_limit_a: np.ndarray
    k_b_a_s_per_rad: np.ndarray
    k_m_a_per_nm: np.ndarray
    joint_torque_limit_nm: np.ndarray
    supply_current_limit_a: np.ndarray
    supply_feeds_motor: np.ndarray
    link_mass_kg: np.ndarray
    link_com_m: np.ndarray
    link_inertia_kg_m2: np.ndarray
    transform_ball_to_flange: np.ndarray
    release_centre_m: np.ndarray
    description: RobotDescription = field(repr=False)

    @classmethod
    def from_description(cls, description: RobotDescription) -> Robot:
        """Compile a validated description into arrays."""
        joints = description.joints
        deg = math.radians
        feeds = np.zeros((len(description.power_supplies), len(joints)), dtype=bool)
        for k, supply in enumerate(description.power_supplies):
            for motor in supply.motors:
                feeds[k, motor - 1] = True
        feeds.setflags(write=False)
        motors = [j.motor for j in joints]
        has_motors = motors[0] is not None
        torque_limits = [(m.torque_limit_nm or math.inf) if m is not None else j.torque_limit_nm
                         for m, j in zip(motors, joints)]
        return cls(
            name=description.name,
            joint_names=tuple(j.name for j in joints),
            mdh_alpha_rad=_frozen([deg(j.mdh.alpha_deg) for j in joints]),
            mdh_a_m=_frozen([j.mdh.a_m for j in joints]),
            mdh_d_m=_frozen([j.mdh.d_m for j in joints]),
            mdh_theta_offset_rad=_frozen([deg(j.mdh.theta_offset_deg) for j in joints]),
            position_lower_rad=_frozen([deg(j.position_limits_deg[0]) for j in joints]),
            position_upper_rad=_frozen([deg(j.position_limits_deg[1]) for j in joints]),
            velocity_limit_rad_s=_frozen([deg(j.velocity_limit_deg_s) for j in joints]),
            acceleration_limit_rad_s2=_frozen([deg(j.acceleration_limit_deg_s2) for j in joints]),
            jerk_limit_rad_s3=_frozen([deg(j.jerk_limit_deg_s3) for j in joints]),
            acceleration_command_limit_rad_s2=_frozen(
                [j.acceleration_command_limit_rad_s2 for j in joints]
            ),
            drive=DriveModel.MOTOR_CURRENT if has_motors else DriveModel.TORQUE,
            motor_current_limit_a=_frozen([m.current_limit_a if m else 0.0 for m in motors]),
            k_b_a_s_per_rad=_frozen([m.k_b_a_s_per_rad if m else 0.0 for m in motors]),
            k_m_a_per_nm=_frozen([m.k_m_a_per_nm if m else 0.0 for m in motors]),
            joint_torque_limit_nm=_frozen(torque_limits),
            supply_current_limit_a=_frozen([s.current_limit_a for s in description.power_supplies]),
            supply_feeds_motor=feeds,
            link_mass_kg=_frozen([j.link.mass_kg for j in joints]),
            link_com_m=_frozen([j.link.com_m for j in joints]),
            link_inertia_kg_m2=_frozen([inertia_matrix(j.link.inertia_kg_m2) for j in joints]),
            transform_ball_to_flange=_frozen(description.transform_ball_to_flange.matrix()),
            release_centre_m=_frozen(description.release_centre_m
                                     if description.release_centre_m is not None
                                     else shoulder_point_m(description)),
            description=description,
        )

    @property
    def n_joints(self) -> int:
        """The number of joints: 6, or 7 on a redundant arm."""
        return len(self.joint_names)

    @cached_property
    def description_json(self) -> str:
        """The whole description as JSON (computed once per Robot): the key of what is
        derived from all of it, such as a held arm (:mod:`throwplan.plan.redundant`)."""
        return self.description.model_dump_json()

    @cached_property
    def description_mapping(self) -> dict:
        """``description.model_dump()``, computed once per Robot and shared by every caller:
        for serialisers (:func:`~throwplan.plan.io.plan_to_dict` with ``arrays=True``, the
        planning service's answers), not to be edited."""
        return self.description.model_dump()

    @cached_property
    def throw_description_json(self) -> str:
        """The description as JSON without its visual meshes and named poses, which mean
        nothing to a throw: the key of what is built once per arm (collision models, box
        pair proofs). Computed once per Robot (a 7R throw builds a held arm per value)."""
        return self.description.model_dump_json(exclude={"visual_meshes", "named_poses_deg"})

    @property
    def redundant(self) -> bool:
        """Whether the arm has a redundant (seventh) joint."""
        return self.n_joints > NUM_JOINTS

    def require_six_joints(self, purpose: str) -> None:
        """Refuse a 7R arm where only 6R arms are handled.

        Raises:
            UnsupportedKinematicsError: naming the arm, its joint count and ``purpose``.
        """
        if self.n_joints != NUM_JOINTS:
            raise UnsupportedKinematicsError(
                f"robot '{self.name}' has {self.n_joints} joints; {purpose} takes 6R arms only "
                f"(7R arms so far: the description, forward kinematics and the IK given the "
                "redundancy parameter, throwplan.RedundantIK)",
                field="joints", value=self.n_joints, allowed=str(NUM_JOINTS))

    def named_pose_rad(self, name: str) -> np.ndarray:
        """The joint configuration the robot file names ``name`` (e.g. ``home``), rad (n,).

        Raises:
            InputError: for a name the file does not define, listing those it does.
        """
        poses = self.description.named_poses_deg
        if name not in poses:
            raise InputError(f"robot '{self.name}' has no named pose '{name}'; it names: "
                             f"{', '.join(sorted(poses)) or 'none (add named_poses_deg)'}",
                             field="named_poses_deg", value=name, allowed=sorted(poses))
        return np.radians(np.asarray(poses[name], dtype=float))

    @property
    def drive_load(self) -> DriveLoad:
        """The per-joint effort bound of the sixth margin group, for this drive model."""
        if self.drive is DriveModel.MOTOR_CURRENT:
            return DriveLoad(self.k_b_a_s_per_rad, self.k_m_a_per_nm,
                             self.motor_current_limit_a, "A")
        return DriveLoad(np.zeros(self.n_joints), np.ones(self.n_joints),
                         self.joint_torque_limit_nm, "N m")

    def drive_load_of(self, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """L_j(t) of :attr:`drive_load` for joint rates and torques (..., 6)."""
        load = self.drive_load
        return load.rate_coefficient * np.abs(qd) + load.torque_coefficient * np.abs(tau)

    def summary(self) -> str:
        """A human-readable table of the arm: MDH rows, limits and motors."""
        lines = [f"robot {self.name}: {self.description.summary}".rstrip(": ")]
        motors = self.drive is DriveModel.MOTOR_CURRENT
        lines.append(
            " j  alpha[deg]  a[m]    d[m]    off[deg]  q range [deg]      "
            "v[deg/s]  a[deg/s2]  " + ("Cmax[A]  KB     KM" if motors else "tau_max[N m]")
        )
        for i in range(self.n_joints):
            drive = (f"{self.motor_current_limit_a[i]:7.1f}  {self.k_b_a_s_per_rad[i]:.4f} "
                     f"{self.k_m_a_per_nm[i]:.4f}" if motors
                     else f"{self.joint_torque_limit_nm[i]:12.1f}")
            lines.append(
                f" {i + 1}  {math.degrees(self.mdh_alpha_rad[i]):9.1f}  {self.mdh_a_m[i]:6.3f}  "
                f"{self.mdh_d_m[i]:6.3f}  {math.degrees(self.mdh_theta_offset_rad[i]):8.1f}  "
                f"[{math.degrees(self.position_lower_rad[i]):7.1f}, "
                f"{math.degrees(self.position_upper_rad[i]):6.1f}]  "
                f"{math.degrees(self.velocity_limit_rad_s[i]):8.1f}  "
                f"{math.degrees(self.acceleration_limit_rad_s2[i]):9.1f}  " + drive
            )
        for k, supply in enumerate(self.description.power_supplies):
            lines.append(
                f" supply {supply.name}: {self.supply_current_limit_a[k]:.1f} A feeds motors "
                f"{supply.motors}"
            )
        lines.append(f" release centre [m]: {np.round(self.release_centre_m, 4).tolist()}")
        lines.append(
            " ball in flange [m]: "
            f"{np.round(self.transform_ball_to_flange[:3, 3], 4).tolist()}"
        )
        return "\n".join(lines)
