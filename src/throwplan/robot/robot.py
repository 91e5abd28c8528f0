"""The compiled robot: a description turned into SI, radian, read-only numpy arrays.

Kernels (kinematics, dynamics, the throw model) read only :class:`Robot`; the file
schema lives in :mod:`throwplan.robot.description`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from throwplan.robot.description import NUM_JOINTS, RobotDescription, inertia_matrix


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(array, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Robot:
    """A serial 6R arm in SI units and radians.

    Attributes:
        name: Robot name from the description.
        joint_names: Joint names, 6 entries.
        mdh_alpha_rad: alpha_{i-1} of each MDH row, array (6,).
        mdh_a_m: a_{i-1} of each MDH row, array (6,).
        mdh_d_m: d_i of each MDH row, array (6,).
        mdh_theta_offset_rad: theta_i - q_i, array (6,).
        position_lower_rad: Pc_min, array (6,).
        position_upper_rad: Pc_max, array (6,).
        velocity_limit_rad_s: Vc, array (6,).
        acceleration_limit_rad_s2: Ac, array (6,).
        jerk_limit_rad_s3: Jc, array (6,).
        acceleration_command_limit_rad_s2: eq. (11) bound on the commanded acceleration, (6,).
        motor_current_limit_a: C_max, array (6,).
        k_b_a_s_per_rad: K_B of eq. (9), array (6,).
        k_m_a_per_nm: K_M of eq. (9), array (6,).
        supply_current_limit_a: Cc_k, array (n_supplies,).
        supply_feeds_motor: True where supply k feeds motor j, bool array (n_supplies, 6).
        link_mass_kg: array (6,).
        link_com_m: centre of mass of link i in frame i, array (6, 3).
        link_inertia_kg_m2: inertia about the centre of mass, frame-i axes, array (6, 3, 3).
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
    motor_current_limit_a: np.ndarray
    k_b_a_s_per_rad: np.ndarray
    k_m_a_per_nm: np.ndarray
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
        feeds = np.zeros((len(description.power_supplies), NUM_JOINTS), dtype=bool)
        for k, supply in enumerate(description.power_supplies):
            for motor in supply.motors:
                feeds[k, motor - 1] = True
        feeds.setflags(write=False)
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
            motor_current_limit_a=_frozen([j.motor.current_limit_a for j in joints]),
            k_b_a_s_per_rad=_frozen([j.motor.k_b_a_s_per_rad for j in joints]),
            k_m_a_per_nm=_frozen([j.motor.k_m_a_per_nm for j in joints]),
            supply_current_limit_a=_frozen([s.current_limit_a for s in description.power_supplies]),
            supply_feeds_motor=feeds,
            link_mass_kg=_frozen([j.link.mass_kg for j in joints]),
            link_com_m=_frozen([j.link.com_m for j in joints]),
            link_inertia_kg_m2=_frozen([inertia_matrix(j.link.inertia_kg_m2) for j in joints]),
            transform_ball_to_flange=_frozen(description.transform_ball_to_flange.matrix()),
            release_centre_m=_frozen(description.release_centre_m),
            description=description,
        )

    def summary(self) -> str:
        """A human-readable table of the arm: MDH rows, limits and motors."""
        lines = [f"robot {self.name}: {self.description.summary}".rstrip(": ")]
        lines.append(
            " j  alpha[deg]  a[m]    d[m]    off[deg]  q range [deg]      "
            "v[deg/s]  a[deg/s2]  Cmax[A]  KB     KM"
        )
        for i in range(NUM_JOINTS):
            lines.append(
                f" {i + 1}  {math.degrees(self.mdh_alpha_rad[i]):9.1f}  {self.mdh_a_m[i]:6.3f}  "
                f"{self.mdh_d_m[i]:6.3f}  {math.degrees(self.mdh_theta_offset_rad[i]):8.1f}  "
                f"[{math.degrees(self.position_lower_rad[i]):7.1f}, "
                f"{math.degrees(self.position_upper_rad[i]):6.1f}]  "
                f"{math.degrees(self.velocity_limit_rad_s[i]):8.1f}  "
                f"{math.degrees(self.acceleration_limit_rad_s2[i]):9.1f}  "
                f"{self.motor_current_limit_a[i]:7.1f}  {self.k_b_a_s_per_rad[i]:.4f} "
                f"{self.k_m_a_per_nm[i]:.4f}"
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
