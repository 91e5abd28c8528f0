"""The robot description file format: a validated schema for a serial 6R or 7R arm.

The schema mirrors what the paper's algorithm needs (Section IV, "predefined robot
specific constraints") and keeps the units in the field names. Angles are in degrees
where the paper's tables use degrees (MDH angles, joint limits, Table II rates); the
acceleration command bound of eq. (11) stays in rad/s^2 as printed. Everything is
converted to SI radians once, in :class:`throwplan.robot.Robot`.

A description is plain data (pydantic models); validation raises
:class:`throwplan.errors.RobotDescriptionError` naming the field, the bad value and the
allowed range.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

SCHEMA_VERSION = 1
NUM_JOINTS = 6
"""Joints of the arms the throw planner takes (6R)."""
MAX_JOINTS = 7
"""Joints a description may have: 7R arms (one redundant joint) are described, imported
and solved by :class:`throwplan.kinematics.RedundantIK`; planning needs 6R."""

MAX_LENGTH_M = 1000.0
"""Largest magnitude of a length in a description or a scene: a kilometre, beyond any robot
cell (a link offset of 1e300 m overflowed the kinematics instead of being refused)."""

MAX_RANGE_ROUNDOFF_DEG = 1e-10
"""How far a joint range may exceed two turns (720 deg): round-off, below the IK's own
tolerance on counting 2 pi shifts (1e-12 of a turn, 3.6e-10 deg)."""

PositiveFloat = Annotated[float, Field(gt=0.0)]
NonNegativeFloat = Annotated[float, Field(ge=0.0)]
Length = Annotated[float, Field(ge=-MAX_LENGTH_M, le=MAX_LENGTH_M)]
PositiveLength = Annotated[float, Field(gt=0.0, le=MAX_LENGTH_M)]
Vector3 = Annotated[list[Length], Field(min_length=3, max_length=3)]
"""A point or offset in metres."""
Angles3 = Annotated[list[float], Field(min_length=3, max_length=3)]
JointVector = Annotated[list[float], Field(min_length=NUM_JOINTS, max_length=MAX_JOINTS)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class MDHRow(_Strict):
    """One modified Denavit-Hartenberg row after Craig: T = Rx(alpha) Tx(a) Rz(theta) Tz(d).

    theta = q + theta_offset, where q is the joint coordinate the limits apply to.
    """

    alpha_deg: float = Field(description="alpha_{i-1}, twist about x_{i-1}, degrees")
    a_m: Length = Field(description="a_{i-1}, offset along x_{i-1}, metres")
    d_m: Length = Field(description="d_i, offset along z_i, metres")
    theta_offset_deg: float = Field(default=0.0, description="theta_i - q_i, degrees")


class Motor(_Strict):
    """Actuator data of eq. (9) and Tables II-III."""

    model: str = Field(default="", description="free-text module type, e.g. PR-090")
    current_limit_a: PositiveFloat = Field(description="C_max of eq. (7), amperes")
    k_b_a_s_per_rad: NonNegativeFloat = Field(description="K_B of eq. (9), A*s/rad")
    k_m_a_per_nm: NonNegativeFloat = Field(description="K_M of eq. (9), A/(N*m)")
    torque_limit_nm: PositiveFloat | None = Field(default=None, description="rated output torque")


class LinkInertia(_Strict):
    """Rigid-body parameters of the link moved by this joint, in that joint's MDH frame."""

    mass_kg: NonNegativeFloat
    com_m: Vector3 = Field(description="centre of mass in the link frame, metres")
    inertia_kg_m2: Annotated[list[float], Field(min_length=6, max_length=6)] = Field(
        description="[Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the centre of mass, link-frame axes"
    )

    @model_validator(mode="after")
    def _physically_consistent(self) -> LinkInertia:
        inertia = inertia_matrix(self.inertia_kg_m2)
        eig = np.linalg.eigvalsh(inertia)
        if self.mass_kg == 0.0:
            if np.any(np.abs(eig) > 0.0):
                raise ValueError(f"a massless link must have zero inertia, got {self.inertia_kg_m2}")
            return self
        if eig[0] <= 0.0:
            raise ValueError(
                f"inertia_kg_m2 {self.inertia_kg_m2} must be positive definite "
                f"(principal moments {eig.tolist()})"
            )
        # Principal moments of a real body satisfy the triangle inequality.
        if eig[0] + eig[1] < eig[2] * (1.0 - 1e-9):
            raise ValueError(
                f"inertia_kg_m2 {self.inertia_kg_m2} violates the triangle inequality "
                f"I1 + I2 >= I3 (principal moments {eig.tolist()})"
            )
        return self


class Joint(_Strict):
    """A revolute joint: its MDH row, kinematic limits, motor and the link it moves."""

    name: str
    mdh: MDHRow
    position_limits_deg: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        description="[Pc_min, Pc_max] of eqs. (2)-(3), degrees"
    )
    velocity_limit_deg_s: PositiveFloat = Field(description="Vc of eq. (4), deg/s")
    acceleration_limit_deg_s2: PositiveFloat = Field(description="Ac of eq. (5), deg/s^2")
    jerk_limit_deg_s3: PositiveFloat = Field(description="Jc of eq. (6), deg/s^3")
    acceleration_command_limit_rad_s2: PositiveFloat = Field(
        description="|v| bound of the tracking controller, eq. (11), rad/s^2"
    )
    motor: Motor | None = Field(
        default=None, description="the actuator of eq. (9); absent: a torque-limited joint")
    torque_limit_nm: PositiveFloat | None = Field(
        default=None, description="|tau| bound of a joint without a motor model (URDF effort)")
    link: LinkInertia

    @model_validator(mode="after")
    def _one_drive_model(self) -> Joint:
        if self.motor is None and self.torque_limit_nm is None:
            raise ValueError(f"joint '{self.name}' needs a motor (eq. (9)) or a torque_limit_nm")
        if self.motor is not None and self.torque_limit_nm is not None:
            raise ValueError(f"joint '{self.name}' has both a motor and a torque_limit_nm; the "
                             "motor's torque_limit_nm is its rated torque, give one drive model")
        return self

    @field_validator("position_limits_deg")
    @classmethod
    def _ordered(cls, value: list[float]) -> list[float]:
        lower, upper = value
        if not lower < upper:
            raise ValueError(f"min {lower} must be smaller than max {upper}")
        # Two turns, and the round-off of a URDF's +-2 pi to 11 digits (UR3's 6.28318530718:
        # 4.7e-11 deg over), which the IK's count of 2 pi shifts also absorbs.
        if upper - lower > 720.0 + MAX_RANGE_ROUNDOFF_DEG:
            raise ValueError(f"range {upper - lower} deg exceeds the supported 720 deg "
                             "(narrow it; for a URDF, in the overlay's position_limits_deg)")
        return value


class PowerSupply(_Strict):
    """A power supply of eq. (8): its current limit Cc_k and the motors it feeds."""

    name: str
    current_limit_a: PositiveFloat = Field(description="Cc_k of eq. (8), amperes")
    motors: Annotated[list[int], Field(min_length=1)] = Field(
        description="1-based joint numbers of the motors this supply feeds"
    )


class Pose(_Strict):
    """A rigid transform as translation and roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll)."""

    translation_m: Vector3
    rpy_deg: Angles3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])

    def matrix(self) -> np.ndarray:
        """Homogeneous 4x4 matrix of this pose."""
        roll, pitch, yaw = (math.radians(v) for v in self.rpy_deg)
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        rot = np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )
        out = np.eye(4)
        out[:3, :3] = rot
        out[:3, 3] = self.translation_m
        return out


class CollisionBox(_Strict):
    """An oriented bounding box fixed to a link (0 = base/support), pose in that link's frame."""

    name: str
    link: Annotated[int, Field(ge=0, le=MAX_JOINTS)]
    pose: Pose
    half_extents_m: Annotated[list[PositiveLength], Field(min_length=3, max_length=3)]


class VisualMesh(_Strict):
    """A mesh that draws a link in the viewer (a URDF's ``<visual>``); planning ignores it.

    ``mesh`` is the reference as the URDF wrote it (``package://NAME/REST``, ``file://``
    or a path), resolved when the robot is viewed; ``pose`` places the mesh's frame in
    the link's (MDH) frame, ``scale`` its coordinates.
    """

    link: Annotated[int, Field(ge=0, le=MAX_JOINTS)]
    mesh: Annotated[str, Field(min_length=1, max_length=4096)]
    pose: Pose
    scale: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [1.0, 1.0, 1.0])


class RobotDescription(_Strict):
    """The whole robot description file."""

    schema_version: int = Field(default=SCHEMA_VERSION)
    name: str
    summary: str = ""
    sources: list[str] = Field(default_factory=list,
                               description="where the values come from (files, datasheets)")
    joints: Annotated[list[Joint], Field(min_length=NUM_JOINTS, max_length=MAX_JOINTS)]
    power_supplies: list[PowerSupply] = Field(
        default_factory=list, description="the supplies of eq. (8); none without motors")
    transform_ball_to_flange: Pose = Field(
        description="T_ball: the ball (release) frame expressed in the flange (the last "
                    "joint's frame, 6 or 7)"
    )
    release_centre_m: Vector3 | None = Field(
        default=None,
        description="origin of the spherical release coordinates (theta, phi, r), base frame; "
                    "default: the shoulder point (closest point between axes 1 and 2)")
    collision_boxes: list[CollisionBox] = Field(default_factory=list)
    disabled_collision_pairs: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = (
        Field(default_factory=list,
              description="pairs of box names never checked against each other (e.g. the "
                          "link pairs a robot's SRDF disables), with their source in `sources`"))
    ball_radius_m: PositiveLength = Field(default=0.03,
                                          description="radius of the thrown ball")
    visual_meshes: list[VisualMesh] = Field(
        default_factory=list, description="meshes the viewer draws the links with (from a "
        "URDF's visuals); links without one are drawn as their collision boxes")
    named_poses_deg: dict[Annotated[str, Field(min_length=1, max_length=64)], JointVector] = Field(
        default_factory=dict, description="named joint configurations, deg (e.g. 'home', "
        "which `plan --start-q home` starts the cycle from), each with its source in `sources`")

    @field_validator("named_poses_deg")
    @classmethod
    def _poses_finite(cls, value: dict[str, list[float]]) -> dict[str, list[float]]:
        for name, pose in value.items():
            if not all(math.isfinite(v) for v in pose):
                raise ValueError(f"named pose '{name}' holds a value that is not finite")
        return value

    @field_validator("schema_version")
    @classmethod
    def _known_version(cls, value: int) -> int:
        if value != SCHEMA_VERSION:
            raise ValueError(f"unsupported schema_version {value}; this throwplan reads {SCHEMA_VERSION}")
        return value

    @model_validator(mode="after")
    def _sizes_match_the_joints(self) -> RobotDescription:
        n = len(self.joints)
        for name, pose in self.named_poses_deg.items():
            if len(pose) != n:
                raise ValueError(f"named pose '{name}' has {len(pose)} angles; the arm has {n} "
                                 "joints")
        for kind, items in (("collision box", self.collision_boxes),
                            ("visual mesh", self.visual_meshes)):
            for item in items:
                if item.link > n:
                    raise ValueError(f"{kind} {getattr(item, 'name', item.link)!r} is on link "
                                     f"{item.link}; links are 0..{n}")
        return self

    @model_validator(mode="after")
    def _disabled_pairs_name_boxes(self) -> RobotDescription:
        names = [b.name for b in self.collision_boxes]
        if len(set(names)) != len(names):
            duplicates = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"collision box names must be unique; {duplicates} repeat")
        for first, second in self.disabled_collision_pairs:
            for name in (first, second):
                if name not in names:
                    raise ValueError(f"disabled_collision_pairs names box '{name}', which is not "
                                     f"one of the collision_boxes {names}")
            if first == second:
                raise ValueError(f"disabled_collision_pairs pairs box '{first}' with itself")
        return self

    @model_validator(mode="after")
    def _supplies_cover_motors(self) -> RobotDescription:
        with_motor = [j.motor is not None for j in self.joints]
        if any(with_motor) and not all(with_motor):
            bare = [j.name for j in self.joints if j.motor is None]
            raise ValueError(f"joints {bare} have no motor while others do; give every joint "
                             "a motor (current limits, eqs. (7)-(9)) or none (torque limits)")
        if not any(with_motor):
            if self.power_supplies:
                raise ValueError("power_supplies are given but no joint has a motor; supplies "
                                 "feed motors (eq. (8)), remove them or add the motors")
            return self
        if not self.power_supplies:
            raise ValueError("joints with motors need at least one power supply (eq. (8))")
        seen: dict[int, str] = {}
        for supply in self.power_supplies:
            for motor in supply.motors:
                if not 1 <= motor <= len(self.joints):
                    raise ValueError(f"power supply '{supply.name}' lists motor {motor}; motors "
                                     f"are 1..{len(self.joints)}")
                if motor in seen:
                    raise ValueError(
                        f"motor {motor} is fed by both '{seen[motor]}' and '{supply.name}'; "
                        "each motor must be on exactly one supply"
                    )
                seen[motor] = supply.name
        missing = sorted(set(range(1, len(self.joints) + 1)) - set(seen))
        if missing:
            raise ValueError(f"motors {missing} are fed by no power supply; each motor needs one")
        return self


def inertia_matrix(components: list[float]) -> np.ndarray:
    """Symmetric 3x3 inertia from [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]."""
    ixx, iyy, izz, ixy, ixz, iyz = components
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
