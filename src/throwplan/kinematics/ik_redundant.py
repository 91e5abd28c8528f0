"""Analytic inverse kinematics of 7R arms given their redundancy parameter, all branches,
batched: the Franka Panda type (parameter q7) and the S-R-S type (parameter the arm
angle psi, the KUKA LBR iiwa).

Both families have a spherical shoulder: axes 1, 2, 3 meet in the shoulder point S (MDH
a_1 = d_2 = a_2 = 0), and the wrist point W, where axes 5 and 6 meet (a_5 = 0), sits at
a fixed place in frame 4. So |W - S| depends on theta_4 only,
``A cos(theta_4) + B sin(theta_4) = K``: two elbow branches. Given theta_4 the vector
W - S is known in frame 3 as u_3, and the rotations R_03 that carry it onto the pose's
w = W - S are one family, R_03(phi) = Rot(w, phi) R_a, phi the rotation of the whole
arm about the shoulder-wrist line: the self-motion.

* **Panda type** (He & Liu, 2021: axes 1-3 meet, axes 5 and 6 meet, q7 given): q7 fixes
  frame 6, so W and axis 6 are known. Axis 5 must make the MDH twist alpha_5 with axis 6:
  ``(R_03(phi) z_5^(3)) . z_6 = cos(alpha_5)``, linear in cos(phi), sin(phi): two branches.
* **S-R-S** (axes 5, 6, 7 meet in W as well: a_6 = d_6 = 0): phi is the arm angle
  itself. psi is the angle of the elbow point E (frame 4's origin) about the line S -> W,
  zero in the vertical plane through that line on the side of the base's +z axis (where
  the line is vertical the base's +x axis takes +z's place, flagged SHOULDER_SINGULAR),
  positive by the right-hand rule about S -> W.

R_03 then gives theta_1..theta_3 and the remaining rotation the wrist angles, each an
Euler-type triple Rz Rx(alpha) Rz Rx(alpha') Rz (or the pair Rz Rx(alpha) Rz of the
Panda's joints 5-6) with two branches: 8 branches in all, in the slot order (elbow, self
motion or Euler shoulder, Euler) of :attr:`RedundantIK.branch_labels`.

Everything is numpy on whole batches. Nothing here returns NaN: unreachable branches
carry zeros and the UNREACHABLE flag; flags are those of the 6R solvers
(:mod:`throwplan.kinematics.ik_common`).
"""

from __future__ import annotations

import math

import numpy as np

from throwplan._arrays import as_batch
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.kinematics.ik_common import (
    ELBOW_SINGULAR,
    IKSolutions,
    LIMIT_TOL_RAD,
    OUT_OF_LIMITS,
    REACH_TOL,
    SHOULDER_SINGULAR,
    SINGULAR_TOL,
    TWO_PI,
    UNREACHABLE,
    WRIST_SINGULAR,
    KinematicFamily,
)
from throwplan.kinematics.mdh import link_frames
from throwplan.robot import Robot
from throwplan.robot.mdh_fit import rounding_hint

_GEOMETRY_TOL_M = 1e-12  # an MDH length below this is zero
_PARALLEL_TOL = 1e-9  # a twist sine below this makes two axes parallel
N_BRANCHES = 8


def panda_type_misfit(robot: Robot) -> str | None:
    """Why rows 1-6 of the arm are not a spherical shoulder (axes 1-3 meeting) with axes 5
    and 6 meeting, or None when they are: the Panda type, and the 6R arm a Panda leaves
    with joint 7 held (:mod:`throwplan.kinematics.ik_shoulder`)."""
    alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
    for label, value in (("a_0 (row 1 a_m)", a[0]), ("a_1 (row 2 a_m)", a[1]),
                         ("d_2 (row 2 d_m)", d[1]), ("a_2 (row 3 a_m)", a[2])):
        if abs(value) > _GEOMETRY_TOL_M:
            return (f"{label} = {value} m (a spherical shoulder needs a_0 = a_1 = d_2 = "
                    "a_2 = 0)")
    for label, value in (("alpha_1 (row 2)", alpha[1]), ("alpha_2 (row 3)", alpha[2])):
        if abs(math.sin(value)) < _PARALLEL_TOL:
            return f"{label} = {math.degrees(value)} deg makes shoulder axes parallel"
    if abs(a[5]) > _GEOMETRY_TOL_M:
        return f"a_5 (row 6 a_m) = {a[5]} m (axes 5 and 6 must meet)"
    if abs(math.sin(alpha[5])) < _PARALLEL_TOL:
        return f"alpha_5 (row 6) = {math.degrees(alpha[5])} deg makes axes 5 and 6 parallel"
    return None


def elbow_is_degenerate(robot: Robot) -> bool:
    """Whether joint 4 leaves |W - S| unchanged (the position sub-problem of a spherical
    shoulder is then rank deficient): the coefficients of cos and sin theta_4 vanish."""
    alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
    v = (a[4], -math.sin(alpha[4]) * d[4], math.cos(alpha[4]) * d[4] + d[3])
    c = (a[3], math.sin(alpha[3]) * d[2])  # Rx(alpha_3)^T (a_3, 0, d_2), x and y
    return math.hypot(c[0] * v[0] + c[1] * v[1], c[1] * v[0] - c[0] * v[1]) < 1e-9


def _family_misfits(robot: Robot) -> dict[KinematicFamily, str | None]:
    """Why each 7R family's solver cannot take the arm (None where it can)."""
    alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
    panda = panda_type_misfit(robot)
    srs = panda
    for label, value in (("d_6 (row 6 d_m)", d[5]), ("a_6 (row 7 a_m)", a[6])):
        if srs is None and abs(value) > _GEOMETRY_TOL_M:
            srs = f"{label} = {value} m (a spherical wrist needs a_5 = d_6 = a_6 = 0)"
    if srs is None and abs(math.sin(alpha[6])) < _PARALLEL_TOL:
        srs = f"alpha_6 (row 7) = {math.degrees(alpha[6])} deg makes axes 6 and 7 parallel"
    return {KinematicFamily.SRS: srs, KinematicFamily.SPHERICAL_SHOULDER: panda}


def redundant_family(robot: Robot) -> KinematicFamily:
    """The 7R arm's geometry class: S-R-S (parameter the arm angle), a spherical shoulder
    with axes 5 and 6 meeting (parameter q7, the Panda), or a general 7R."""
    misfits = _family_misfits(robot)
    for family in (KinematicFamily.SRS, KinematicFamily.SPHERICAL_SHOULDER):
        if misfits[family] is None:
            return family
    return KinematicFamily.GENERAL_7R


def _rx(alpha: float) -> np.ndarray:
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(theta: np.ndarray) -> np.ndarray:
    """Rz of every angle, (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros(np.shape(theta) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def _rotation_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues' rotation about unit axes (..., 3) by angles (...), (..., 3, 3)."""
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    skew = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * skew + (1.0 - c) * (skew @ skew)


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """v / |v| (the x axis where |v| vanishes) and |v|."""
    norm = np.linalg.norm(v, axis=-1)
    safe = np.where(norm > 1e-300, norm, 1.0)[..., None]
    unit = np.where(norm[..., None] > 1e-300, v / safe, np.array([1.0, 0.0, 0.0]))
    return unit, norm


def _carry(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """A rotation taking unit vectors u onto unit vectors w, (..., 3, 3): the frames
    [u, p, u x p] onto [w, p', w x p'] with p, p' perpendicular completions."""
    def frame(v):
        helper = np.where(np.abs(v[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]),
                          np.array([0.0, 1.0, 0.0]))
        p = _unit(np.cross(v, helper))[0]
        return np.stack([v, p, np.cross(v, p)], -1)
    return frame(w) @ np.swapaxes(frame(u), -1, -2)


def _two_angles(a: np.ndarray, b: np.ndarray, k: np.ndarray):
    """Both solutions of a cos(x) + b sin(x) = k: (x_plus, x_minus, margin, singular)
    with margin = 1 - |k| / hypot(a, b) (< 0: no solution; the argument is clamped)."""
    rho = np.hypot(a, b)
    safe = np.where(rho > 1e-300, rho, 1.0)
    argument = np.where(rho > 1e-300, k / safe, np.where(np.abs(k) < 1e-300, 0.0, np.inf))
    margin = 1.0 - np.abs(argument)
    delta = np.arccos(np.clip(argument, -1.0, 1.0))
    base = np.arctan2(b, a)
    return base + delta, base - delta, margin, np.abs(delta) < SINGULAR_TOL


def _euler_pair(m: np.ndarray, alpha: float):
    """theta_a, theta_b of M = Rz(theta_a) Rx(alpha) Rz(theta_b) (M of that form):
    (theta_a, theta_b, singular). Singular where the two z axes align."""
    sa = math.sin(alpha)
    v, u = m[..., :, 2], m[..., 2, :]  # M e_z and M^T e_z
    theta_a = np.arctan2(v[..., 1], v[..., 0]) - math.atan2(-sa, 0.0)
    theta_b = math.atan2(sa, 0.0) - np.arctan2(u[..., 1], u[..., 0])
    singular = np.hypot(v[..., 0], v[..., 1]) < SINGULAR_TOL
    return theta_a, theta_b, singular


def _euler_triple(m: np.ndarray, alpha_a: float, alpha_b: float, sign: float):
    """theta_a, theta_b, theta_c of M = Rz(a) Rx(alpha_a) Rz(b) Rx(alpha_b) Rz(c), the
    branch with sin(theta_b) of ``sign``: (a, b, c, margin, singular)."""
    ca, sa, cb, sb = math.cos(alpha_a), math.sin(alpha_a), math.cos(alpha_b), math.sin(alpha_b)
    v, u = m[..., :, 2], m[..., 2, :]
    cos_b = (ca * cb - v[..., 2]) / (sa * sb)
    margin = 1.0 - np.abs(cos_b)
    theta_b = sign * np.arccos(np.clip(cos_b, -1.0, 1.0))
    sin_b, cos_b = np.sin(theta_b), np.cos(theta_b)
    x, y = sb * sin_b, -sb * ca * cos_b - cb * sa
    theta_a = np.arctan2(v[..., 1], v[..., 0]) - np.arctan2(y, x)
    x2, y2 = sa * sin_b, sa * cos_b * cb + ca * sb
    theta_c = np.arctan2(y2, x2) - np.arctan2(u[..., 1], u[..., 0])
    singular = np.hypot(x, y) < SINGULAR_TOL
    return theta_a, theta_b, theta_c, margin, singular


class RedundantIK:
    """Closed-form IK of a 7R arm given its redundancy parameter, all 8 branches;
    construct once, solve many batches.

    The parameter is q7 (rad) for the Panda type and the arm angle psi (rad) for S-R-S
    arms (:func:`redundant_family`, module docstring). ``parameter_bounds_rad`` gives its
    range: joint 7's limits, or [-pi, pi].

    Args:
        robot: A 7R arm of one of the two families.

    Raises:
        UnsupportedKinematicsError: for a 6R arm, a general 7R (naming the MDH parameter
            that keeps it out of each family), or a joint range of a full turn or more.
    """

    def __init__(self, robot: Robot):
        if robot.n_joints != 7:
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}' has {robot.n_joints} joints; RedundantIK solves 7R arms "
                "(AnalyticIK the 6R ones)", field="joints", value=robot.n_joints, allowed="7")
        self.robot = robot
        self.family = redundant_family(robot)
        if self.family is KinematicFamily.GENERAL_7R:
            misfits = _family_misfits(robot)
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}' is a general 7R arm, which has no closed-form IK here: "
                f"not S-R-S ({misfits[KinematicFamily.SRS]}), not Panda-type "
                f"({misfits[KinematicFamily.SPHERICAL_SHOULDER]})"
                + (f"; {hint}" if (hint := rounding_hint(robot)) else ""))
        width = robot.position_upper_rad - robot.position_lower_rad
        wide = np.flatnonzero(width >= TWO_PI - 1e-12)
        if wide.size:
            j = int(wide[0])
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}': joint {j + 1} ('{robot.joint_names[j]}') spans "
                f"{math.degrees(width[j]):.1f} deg; RedundantIK takes ranges under one turn "
                "(narrow it: a URDF's overlay gives joints.<name>.position_limits_deg)",
                field=f"joints[{j + 1}].position_limits_deg", value=math.degrees(width[j]),
                allowed="< 360 deg")
        self._t_ball_inv = np.linalg.inv(robot.transform_ball_to_flange)
        alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
        # W in frame 4 (the origin of frame 5, on axis 5 whatever theta_5), the elbow
        # point E (frame 4's origin) and S in frame 3.
        v = np.array([a[4], -math.sin(alpha[4]) * d[4], math.cos(alpha[4]) * d[4] + d[3]])
        self._rx3 = _rx(alpha[3])
        self._c3 = np.array([0.0, 0.0, d[2]]) + self._rx3 @ np.array([a[3], 0.0, 0.0])
        self._v4 = v
        self._elbow3 = np.array([0.0, 0.0, d[2]]) + self._rx3 @ np.array([a[3], 0.0, d[3]])
        # S: frame 1's origin, on axis 1 (a_0 = 0).
        self._shoulder = _rx(alpha[0]) @ np.array([0.0, 0.0, d[0]])
        if elbow_is_degenerate(robot):
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}': the elbow (joint 4) does not change the shoulder-wrist "
                "distance, so the position sub-problem is degenerate (rank-deficient arm)")
        self.n_candidates = N_BRANCHES

    @property
    def parameter_name(self) -> str:
        """``"q7_rad"`` or ``"arm_angle_rad"``."""
        return "arm_angle_rad" if self.family is KinematicFamily.SRS else "q7_rad"

    @property
    def parameter_bounds_rad(self) -> tuple[float, float]:
        """The redundancy parameter's range."""
        if self.family is KinematicFamily.SRS:
            return (-math.pi, math.pi)
        return (float(self.robot.position_lower_rad[6]), float(self.robot.position_upper_rad[6]))

    @property
    def branch_labels(self) -> tuple[str, ...]:
        """What tells the 8 slots apart, in slot order."""
        middle = "shoulder" if self.family is KinematicFamily.SRS else "self-motion"
        return tuple(f"elbow {e}, {middle} {m}, wrist {w}" for e in "+-" for m in "+-"
                     for w in "+-")

    # --- geometry shared by both families ---------------------------------------------

    def _shoulder_wrist(self, flange: np.ndarray, parameter: np.ndarray):
        """S, W (base frame, (N, 3)) and, for the Panda type, frame 6 (N, 4, 4)."""
        robot = self.robot
        alpha, a, d, offset = (robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m,
                               robot.mdh_theta_offset_rad)
        shoulder = self._shoulder
        if self.family is KinematicFamily.SRS:
            wrist = flange[:, :3, 3] - d[6] * flange[:, :3, 2]
            return shoulder, wrist, None
        # T_67(theta_7) = Rx(alpha_6) Tx(a_6) Rz(theta_7) Tz(d_7); frame 6 = flange T_67^-1.
        link = np.zeros((len(parameter), 4, 4))
        link[:, :3, :3] = _rx(alpha[6]) @ _rz(parameter + offset[6])
        link[:, :3, 3] = np.array([a[6], 0.0, 0.0]) + link[:, :3, 2] * d[6]
        link[:, 3, 3] = 1.0
        frame6 = flange @ np.linalg.inv(link)
        wrist = frame6[:, :3, 3] - d[5] * frame6[:, :3, 2]
        return shoulder, wrist, frame6

    def _elbow_angles(self, w_norm2: np.ndarray):
        """theta_4's two solutions of |u_3(theta_4)|^2 = |W - S|^2."""
        c = self._rx3.T @ self._c3
        v = self._v4
        a_coef = 2.0 * (c[0] * v[0] + c[1] * v[1])
        b_coef = 2.0 * (c[1] * v[0] - c[0] * v[1])
        k = w_norm2 - self._c3 @ self._c3 - v @ v - 2.0 * c[2] * v[2]
        return _two_angles(np.full_like(w_norm2, a_coef), np.full_like(w_norm2, b_coef), k)

    def _u3(self, theta4: np.ndarray) -> np.ndarray:
        """W - S in frame 3, (..., 3)."""
        return self._c3 + (self._rx3 @ (_rz(theta4) @ self._v4)[..., None])[..., 0]

    def _reference(self, w_unit: np.ndarray):
        """The arm angle's reference directions r, s = w x r and the flag where S -> W is
        vertical (the base's x axis then stands in for z)."""
        up = np.array([0.0, 0.0, 1.0])
        r = up - (w_unit @ up)[:, None] * w_unit
        vertical = np.linalg.norm(r, axis=-1) < SINGULAR_TOL
        x_axis = np.array([1.0, 0.0, 0.0])
        r_x = x_axis - (w_unit @ x_axis)[:, None] * w_unit
        r = _unit(np.where(vertical[:, None], r_x, r))[0]
        return r, np.cross(w_unit, r), vertical

    # --- the solver ---------------------------------------------------------------------

    def solve(self, transform_ball_to_world: np.ndarray, parameter) -> IKSolutions:
        """IK for ball-frame poses at given redundancy parameters.

        Args:
            transform_ball_to_world: Ball poses, array (N, 4, 4) or (4, 4).
            parameter: The redundancy parameter (:attr:`parameter_name`) per pose, (N,),
                or one value for all; inside :attr:`parameter_bounds_rad`.

        Returns:
            IKSolutions with q_rad (N, 8, 7), flags (N, 8) and reach_margin (N,).

        Raises:
            InputError: for a malformed pose array or a parameter that is not finite, of
                the wrong length or outside its bounds.
        """
        t, _ = as_batch(transform_ball_to_world, (4, 4), "transform_ball_to_world")
        n = t.shape[0]
        par = np.asarray(parameter, dtype=float)
        if par.ndim == 0:
            par = np.full(n, float(par))
        lower, upper = self.parameter_bounds_rad
        if par.shape != (n,) or not np.all(np.isfinite(par)):
            raise InputError(f"{self.parameter_name} must be one finite value or {n} of them, "
                             f"got shape {par.shape}", field=self.parameter_name)
        outside = np.flatnonzero((par < lower - LIMIT_TOL_RAD) | (par > upper + LIMIT_TOL_RAD))
        if outside.size:
            raise InputError(f"{self.parameter_name} = {par[outside[0]]} (pose {outside[0]}) is "
                             f"outside [{lower}, {upper}]", field=self.parameter_name,
                             value=float(par[outside[0]]), allowed=f"[{lower}, {upper}]")
        robot = self.robot
        alpha, offset = robot.mdh_alpha_rad, robot.mdh_theta_offset_rad
        flange = t @ self._t_ball_inv
        shoulder, wrist, frame6 = self._shoulder_wrist(flange, par)
        w = wrist - shoulder
        w_unit, w_norm = _unit(w)
        theta = np.zeros((n, N_BRANCHES, 7))
        flags = np.zeros((n, N_BRANCHES), dtype=np.uint8)
        margin = np.full((n, N_BRANCHES), np.inf)
        plus4, minus4, margin4, elbow_singular = self._elbow_angles(w_norm * w_norm)
        stretched = w_norm < SINGULAR_TOL
        rx0_t = _rx(alpha[0]).T
        for e, theta4 in enumerate((plus4, minus4)):
            u3 = self._u3(theta4)
            r_a = _carry(_unit(u3)[0], w_unit)
            if self.family is KinematicFamily.SRS:
                r_ref, s_ref, vertical = self._reference(w_unit)
                g = (r_a @ self._elbow3[:, None])[..., 0]
                g_perp = g - np.sum(g * w_unit, -1)[:, None] * w_unit
                psi_a = np.arctan2(np.sum(g_perp * s_ref, -1), np.sum(g_perp * r_ref, -1))
                phis = (par - psi_a,)
                phi_margins = (np.full(n, np.inf),)
                phi_singular = vertical | (np.linalg.norm(g_perp, axis=-1) < SINGULAR_TOL)
            else:
                # Axis 5 in frame 3, axis 6 in the base: their twist must be alpha_5.
                z5 = self._rx3 @ (_rz(theta4) @ _rx(alpha[4])[:, 2])[..., None]
                c = (r_a @ z5)[..., 0]
                b = frame6[:, :3, 2]
                c_par = np.sum(c * w_unit, -1)
                c_perp = c - c_par[:, None] * w_unit
                p = np.sum(c_perp * b, -1)
                q = np.sum(np.cross(w_unit, c) * b, -1)
                k = math.cos(alpha[5]) - c_par * np.sum(w_unit * b, -1)
                phi_plus, phi_minus, m_phi, phi_singular = _two_angles(p, q, k)
                phis = (phi_plus, phi_minus)
                phi_margins = (m_phi, m_phi)
            for m in range(2):
                phi = phis[min(m, len(phis) - 1)]
                r03 = _rotation_about(w_unit, phi) @ r_a
                for wb in range(2):
                    slot = 4 * e + 2 * m + wb
                    flag = np.where(elbow_singular | stretched, ELBOW_SINGULAR, 0).astype(np.uint8)
                    if self.family is KinematicFamily.SRS:
                        # psi fixes R_03; its two Euler branches are the shoulder's.
                        sign_shoulder = 1.0 if m == 0 else -1.0
                        t1, t2, t3, m_sh, sing_sh = _euler_triple(rx0_t @ r03, alpha[1], alpha[2],
                                                                 sign_shoulder)
                        r04 = r03 @ self._rx3 @ _rz(theta4)
                        m47 = _rx(alpha[4]).T @ np.swapaxes(r04, -1, -2) @ flange[:, :3, :3]
                        t5, t6, t7, m_wr, sing_wr = _euler_triple(m47, alpha[5], alpha[6],
                                                                 1.0 if wb == 0 else -1.0)
                        angles = (t1, t2, t3, theta4, t5, t6, t7)
                        branch_margin = np.minimum(margin4, np.minimum(m_sh, m_wr))
                        flag |= np.where(phi_singular | sing_sh, SHOULDER_SINGULAR, 0).astype(
                            np.uint8)
                        flag |= np.where(sing_wr, WRIST_SINGULAR, 0).astype(np.uint8)
                    else:
                        t1, t2, t3, m_sh, sing_sh = _euler_triple(rx0_t @ r03, alpha[1], alpha[2],
                                                                 1.0 if wb == 0 else -1.0)
                        r04 = r03 @ self._rx3 @ _rz(theta4)
                        m56 = _rx(alpha[4]).T @ np.swapaxes(r04, -1, -2) @ frame6[:, :3, :3]
                        t5, t6, sing_wr = _euler_pair(m56, alpha[5])
                        angles = (t1, t2, t3, theta4, t5, t6, par + offset[6])
                        branch_margin = np.minimum(np.minimum(margin4, phi_margins[m]), m_sh)
                        flag |= np.where(phi_singular, ELBOW_SINGULAR, 0).astype(np.uint8)
                        flag |= np.where(sing_sh, SHOULDER_SINGULAR, 0).astype(np.uint8)
                        flag |= np.where(sing_wr, WRIST_SINGULAR, 0).astype(np.uint8)
                    theta[:, slot] = np.stack(angles, -1)
                    margin[:, slot] = branch_margin
                    flags[:, slot] = flag
        unreachable = margin < -REACH_TOL
        reach = margin.max(axis=1)
        q = theta - offset
        lo = robot.position_lower_rad - LIMIT_TOL_RAD
        q = lo + np.mod(q - lo, TWO_PI)
        q = np.where(q >= lo + TWO_PI, lo, q)
        if self.family is KinematicFamily.SPHERICAL_SHOULDER:
            q[..., 6] = par[:, None]  # given, not placed
        out_of_limits = np.any(q > robot.position_upper_rad + LIMIT_TOL_RAD, axis=-1)
        flags |= np.where(out_of_limits, OUT_OF_LIMITS, 0).astype(np.uint8)
        flags = np.where(unreachable, UNREACHABLE, flags).astype(np.uint8)
        q = np.where(unreachable[..., None], 0.0, q)
        return IKSolutions(q_rad=q, flags=flags, reach_margin=reach)

    def parameter_of(self, q_rad: np.ndarray) -> np.ndarray:
        """The redundancy parameter of configurations (N, 7) (or (7,)): q7, or the arm
        angle of their elbow about the shoulder-wrist line, rad (N,) (or a float)."""
        q, single = as_batch(q_rad, (7,), "q_rad")
        if self.family is KinematicFamily.SPHERICAL_SHOULDER:
            out = q[:, 6].copy()
        else:
            frames = link_frames(self.robot, q)
            shoulder = self._shoulder
            w_unit = _unit(frames[:, 4, :3, 3] - shoulder)[0]
            r_ref, s_ref, _ = self._reference(w_unit)
            g = frames[:, 3, :3, 3] - shoulder
            g_perp = g - np.sum(g * w_unit, -1)[:, None] * w_unit
            out = np.arctan2(np.sum(g_perp * s_ref, -1), np.sum(g_perp * r_ref, -1))
        return float(out[0]) if single else out
