"""Inverse kinematics of any 6R arm, all solutions, batched: the elimination of Raghavan
and Roth (1993) as an eigenvalue problem (Manocha and Canny, 1994).

The loop closure of a 6R arm, T = K_0 Rz(theta_1) K_1 ... Rz(theta_6) K_6 with K_i the
constant transforms between the joint rotations (MDH rows, the ball frame) and T the ball
pose, is read as a cycle Rz(theta_1) C_1 Rz(theta_2) C_2 ... Rz(theta_6) C_6 = I (C_6 =
K_6 T^-1 K_0) and split after three joints:

    Rz_d C_d Rz_e C_e Rz_f C_f  =  C_c^-1 Rz_c^-1 C_b^-1 Rz_b^-1 C_a^-1 Rz_a^-1,

(a..f six consecutive joints of the cycle, or of the reversed cycle). Applied to the origin
and the z axis (which Rz_a^-1 leaves alone) both sides give a point p and a direction l,
and with them the 14 quantities p, l, p.p, p.l, p x l, (p.p) l - 2 (p.l) p. A rigid motion
maps these 14 (and a constant 1) linearly into themselves (:func:`invariant_map`), so
each side is multilinear in (1, cos, sin) of its joints: the right side is linear in the
8 products of joints b and c, the left side in the 9 of joints e and f with coefficients
linear in joint d. Eliminating the 8 products (the left null space of their 14 x 8
coefficients) leaves 6 equations in theta_d, theta_e, theta_f; with tangent half-angles
and a second copy multiplied by x_e they become M(x_d) v = 0, M a 12 x 12 matrix quadratic
in x_d and v the 12 monomials x_e^i x_f^j (i <= 3, j <= 2). The real eigenvalues of its
24 x 24 companion are the x_d of every solution (the polynomial det M has degree 16 once
its spurious factors (1 + x_d^2) are removed: at most 16 solutions); the eigenvector gives
x_e and x_f, the 14 equations theta_b and theta_c, and the loop theta_a. Each candidate
is refined by Gauss-Newton steps on the full forward kinematics and kept only if it
reproduces the pose.

Special geometries (intersecting or parallel axes) can make one split degenerate: the 14 x 8
coefficients lose rank or M's leading coefficient is singular. The constructor tries all
12 splits on seeded random configurations of the arm and keeps those that recover every
one; a pose whose primary split fails the per-pose completeness test (every near-real
eigenvalue reproduces the pose, an even number of solutions unless one is singular) is
solved again by the next split, and a pose that no split passes is reported incomplete
(:attr:`GeneralIKSolutions.complete`), never silently short.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from throwplan._arrays import as_batch
from throwplan.errors import UnsupportedKinematicsError
from throwplan.kinematics.ik_common import (
    JACOBIAN_SINGULAR,
    LIMIT_TOL_RAD,
    OUT_OF_LIMITS,
    SINGULAR_TOL,
    TWO_PI,
    UNREACHABLE,
    IKSolutions,
    shift_counts,
)
from throwplan.robot import Robot

MAX_SOLUTIONS = 16
"""A 6R arm has at most 16 IK solutions for a pose (the degree of the eliminant)."""
POSE_TOL = 1e-10
"""A candidate is a solution when it reproduces the pose to this (m, and rotation-matrix
entries), after refinement."""
DUPLICATE_TOL_RAD = 1e-6
"""Two solutions closer than this in every joint (wrapped) are one."""
NEAR_REAL_TOL = 1e-5
"""Eigenvalues whose angle 2 atan(x) has an imaginary part below this are tried as
solutions (a double root, where two solutions merge, splits into a pair this close)."""
REAL_TOL = 1e-9
"""An eigenvalue this close to real must give a solution, or the split failed the pose."""
_REFINE_STEPS = 5
PHASES_RAD = ((0.3709, 1.1317, 2.2063), (2.5018, 0.2131, 1.7029), (1.0443, 2.0371, 0.5147),
              (2.9034, 1.6012, 0.9127))
"""Shifts of the three half-angle variables, x = tan((theta - phase) / 2), tried in turn: an
arm with special axes makes the eliminant's degree drop below 16, and how well the
companion matrix's leftover (infinite) eigenvalues stay apart from the finite ones then
depends on the phases."""
_GEOMETRY_TOL_M = 1e-12
_PARALLEL_TOL = 1e-9
_QUALIFY_POSES = 24
_QUALIFY_SEED = 20261218


def _rotation_z(theta: np.ndarray) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    m = np.zeros(np.shape(theta) + (4, 4))
    m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1] = c, -s, s, c
    m[..., 2, 2] = m[..., 3, 3] = 1.0
    return m


def _rotation_x(alpha: float) -> np.ndarray:
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _translation(x: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[0, 3], m[2, 3] = x, z
    return m


def invariant_map(transform: np.ndarray) -> np.ndarray:
    """The linear map a rigid motion X (p -> R p + t, l -> R l) makes of the 15 quantities
    s = [p, l, p.p, p.l, p x l, (p.p) l - 2 (p.l) p, 1].

    Args:
        transform: Homogeneous transforms, array (..., 4, 4).

    Returns:
        Array (..., 15, 15): s' = map @ s.
    """
    r, t = transform[..., :3, :3], transform[..., :3, 3]
    shape = transform.shape[:-2]
    m = np.zeros(shape + (15, 15))
    tt = np.einsum("...i,...i->...", t, t)
    t_r = np.einsum("...i,...ij->...j", t, r)
    cross = np.zeros(shape + (3, 3))
    cross[..., 0, 1], cross[..., 0, 2] = -t[..., 2], t[..., 1]
    cross[..., 1, 0], cross[..., 1, 2] = t[..., 2], -t[..., 0]
    cross[..., 2, 0], cross[..., 2, 1] = -t[..., 1], t[..., 0]
    cross_r = cross @ r
    m[..., 0:3, 0:3], m[..., 0:3, 14] = r, t                       # p' = R p + t
    m[..., 3:6, 3:6] = r                                           # l' = R l
    m[..., 6, 6], m[..., 6, 0:3], m[..., 6, 14] = 1.0, 2.0 * t_r, tt  # p'.p'
    m[..., 7, 7], m[..., 7, 3:6] = 1.0, t_r                        # p'.l'
    m[..., 8:11, 8:11], m[..., 8:11, 3:6] = r, cross_r             # p' x l'
    # W' = R W - 2 t x (R (p x l)) + |t|^2 R l - 2 (p.l) t - 2 t (t . R l)
    m[..., 11:14, 11:14] = r
    m[..., 11:14, 8:11] = -2.0 * cross_r
    m[..., 11:14, 3:6] = tt[..., None, None] * r - 2.0 * t[..., :, None] * t_r[..., None, :]
    m[..., 11:14, 7] = -2.0 * t
    m[..., 14, 14] = 1.0
    return m


def invariants(point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The 15 quantities of :func:`invariant_map` of a point and a direction (..., 3)."""
    s = np.zeros(point.shape[:-1] + (15,))
    s[..., 0:3], s[..., 3:6] = point, direction
    s[..., 6] = np.einsum("...i,...i->...", point, point)
    s[..., 7] = np.einsum("...i,...i->...", point, direction)
    s[..., 8:11] = np.cross(point, direction)
    s[..., 11:14] = s[..., 6, None] * direction - 2.0 * s[..., 7, None] * point
    s[..., 14] = 1.0
    return s


# Rz(theta)'s map is A + B cos(theta) + C sin(theta): its parts on the monomials (1, c, s).
_M_0, _M_PI, _M_HALF = (invariant_map(_rotation_z(np.float64(t))) for t in (0.0, math.pi,
                                                                          math.pi / 2))
_RZ_PARTS = np.stack([(_M_0 + _M_PI) / 2, (_M_0 - _M_PI) / 2, _M_HALF - (_M_0 + _M_PI) / 2])
_ORIGIN_AND_Z = invariants(np.zeros(3), np.array([0.0, 0.0, 1.0]))


def _rz_parts(sign: float) -> np.ndarray:
    """Rz(sign theta)'s map on the monomials (1, cos theta, sin theta), (3, 15, 15)."""
    return _RZ_PARTS * np.array([1.0, 1.0, sign])[:, None, None]


def _half_angle(phase: float) -> np.ndarray:
    """(1 + x^2) (1, cos theta, sin theta) in powers (1, x, x^2) of x = tan((theta -
    phase) / 2): rows the monomials, columns the powers."""
    c, s = math.cos(phase), math.sin(phase)
    return np.array([[1.0, 0.0, 1.0], [c, -2.0 * s, -c], [s, 2.0 * c, -s]])


class Split(NamedTuple):
    """One way of splitting the loop (module docstring), with its half-angle phases.

    Attributes:
        joints: The joints a..f (0-based), in loop order: a eliminated, b and c on the
            right side, d (the eigenvalue) e and f on the left.
        sign: +1 for the arm's cycle, -1 for the reversed cycle (rotations Rz(-theta)).
        phases_rad: The half-angle phases of joints d, e, f (one of PHASES_RAD).
    """

    joints: tuple[int, int, int, int, int, int]
    sign: float
    phases_rad: tuple[float, float, float] = PHASES_RAD[0]


SPLITS = tuple(
    Split(tuple(((e + k) if sign > 0 else (5 - e - k)) % 6 for k in range(6)), sign, phases)
    for phases in PHASES_RAD for sign in (1.0, -1.0) for e in range(6))
"""The 48 splits: each joint eliminated, in the cycle and the reversed cycle, with each
set of phases."""


@dataclass(frozen=True)
class GeneralIKSolutions(IKSolutions):
    """:class:`IKSolutions` of :class:`GeneralIK`, with the completeness test's verdict.

    Attributes:
        complete: Whether every solution of the pose is known to be among the candidates
            (the completeness test passed with some split), bool (N,).
        n_solutions: Distinct solutions of each pose (limits ignored), int (N,).
    """

    complete: np.ndarray
    n_solutions: np.ndarray


class _SplitResult(NamedTuple):
    theta: np.ndarray      # (N, 16, 6) joint angles theta = q + offset of the solutions
    count: np.ndarray      # (N,) distinct solutions
    passed: np.ndarray     # (N,) the completeness test
    margin: np.ndarray     # (N,) reach margin
    singular: np.ndarray   # (N, 16) bool


class GeneralIK:
    """All IK solutions of any 6R arm (Raghavan-Roth elimination, module docstring);
    construct once, solve many batches. Slower than the closed forms of
    :class:`~throwplan.kinematics.AnalyticIK` (an eigenvalue problem per pose), for the arms
    they do not cover.

    Args:
        robot: A 6R arm.

    Raises:
        UnsupportedKinematicsError: when no split of the loop recovers the arm's own
            random configurations (a degenerate arm: e.g. five parallel axes).
    """

    def __init__(self, robot: Robot):
        robot.require_six_joints("the general 6R IK (GeneralIK)")
        self.robot = robot
        alpha, a, d = robot.mdh_alpha_rad, robot.mdh_a_m, robot.mdh_d_m
        k = [_rotation_x(alpha[0]) @ _translation(a[0], 0.0)]
        for i in range(1, 6):
            k.append(_translation(0.0, d[i - 1]) @ _rotation_x(alpha[i]) @ _translation(a[i], 0.0))
        k.append(_translation(0.0, d[5]) @ robot.transform_ball_to_flange)
        self._k = np.array(k)
        self._nrep = shift_counts(robot)
        self.n_candidates = MAX_SOLUTIONS * int(np.prod(self._nrep))
        refuse_degenerate(robot)
        self.splits = self._qualified_splits()
        if not self.splits:
            raise UnsupportedKinematicsError(
                f"robot '{robot.name}': the elimination degenerates in every split of the "
                "loop for this geometry (none recovers the arm's own random "
                "configurations); arms with this many special axes are solved in closed "
                "form by AnalyticIK", field="mdh", value=robot.name,
                allowed="an arm for which some split of the loop is not degenerate")

    # --- the loop --------------------------------------------------------------------

    def forward(self, theta: np.ndarray) -> np.ndarray:
        """Ball poses of joint angles theta = q + offset, (..., 6) -> (..., 4, 4)."""
        t = np.broadcast_to(self._k[0], theta.shape[:-1] + (4, 4))
        for i in range(6):
            t = t @ _rotation_z(theta[..., i]) @ self._k[i + 1]
        return t

    def _cycle(self, pose: np.ndarray, split: Split) -> list[np.ndarray]:
        """The constant after each joint of the split's cycle, by joint: (N, 4, 4) each."""
        n = pose.shape[0]
        after = [np.broadcast_to(self._k[j + 1], (n, 4, 4)) for j in range(5)]
        after.append(self._k[6] @ np.linalg.inv(pose) @ self._k[0])
        if split.sign > 0:
            return after
        # Reversed cycle: Rz(-theta_j) is followed by the inverse of the constant before
        # joint j in the forward cycle.
        inverse = np.linalg.inv(np.array(after))
        return [inverse[(j - 1) % 6] for j in range(6)]

    def _solve_split(self, pose: np.ndarray, split: Split) -> _SplitResult:
        n = pose.shape[0]
        ja, jb, jc, jd, je, jf = split.joints
        after = self._cycle(pose, split)
        rz = _rz_parts(split.sign)
        rz_inv = _rz_parts(-split.sign)
        # Left side: Rz_d C_d Rz_e C_e Rz_f C_f (origin, z): (N, 3d, 3e, 3f, 15).
        s = np.einsum("nij,j->ni", invariant_map(after[jf]), _ORIGIN_AND_Z)
        s = np.einsum("cij,nj->nci", rz, s)
        s = np.einsum("nij,ncj->nci", invariant_map(after[je]), s)
        s = np.einsum("bij,ncj->nbci", rz, s)
        s = np.einsum("nij,nbcj->nbci", invariant_map(after[jd]), s)
        left = np.einsum("aij,nbcj->nabci", rz, s)
        # Right side: C_c^-1 Rz_c^-1 C_b^-1 Rz_b^-1 C_a^-1 (origin, z): (N, 3b, 3c, 15).
        inv = np.linalg.inv
        r = np.einsum("nij,j->ni", invariant_map(inv(after[ja])), _ORIGIN_AND_Z)
        r = np.einsum("bij,nj->nbi", rz_inv, r)
        r = np.einsum("nij,nbj->nbi", invariant_map(inv(after[jb])), r)
        r = np.einsum("cij,nbj->nbci", rz_inv, r)
        right = np.einsum("nij,nbcj->nbci", invariant_map(inv(after[jc])), r)
        right = right[..., :14].reshape(n, 9, 14)
        products = np.transpose(right[:, 1:], (0, 2, 1))            # (N, 14, 8)
        lhs = np.transpose(left[..., :14], (0, 4, 1, 2, 3)).copy()   # (N, 14, 3d, 3e, 3f)
        lhs[:, :, 0, 0, 0] -= right[:, 0]
        u, sv, vt = np.linalg.svd(products)
        null = np.transpose(u[:, :, 8:], (0, 2, 1))                 # (N, 6, 14)
        six = np.einsum("nrk,nkabc->nrabc", null, lhs)
        h_d, h_e, h_f = (_half_angle(p) for p in split.phases_rad)
        poly = np.einsum("nrabc,ai,bj,ck->nrijk", six, h_d, h_e, h_f,
                         optimize=True)                              # (N, 6, x_d, x_e, x_f)
        mat = np.zeros((n, 3, 12, 12))
        for i in range(3):
            for j in range(3):
                block = np.transpose(poly[:, :, :, i, j], (0, 2, 1))   # (N, x_d, 6)
                mat[:, :, 0:6, 3 * i + j] = block
                mat[:, :, 6:12, 3 * (i + 1) + j] = block
        lead = mat[:, 2]
        ok = (sv[:, 7] > 1e-10 * sv[:, 0]) & (np.linalg.cond(lead) < 1e12)
        safe_lead = np.where(ok[:, None, None], lead, np.eye(12))
        companion = np.zeros((n, 24, 24))
        companion[:, :12, 12:] = np.eye(12)
        companion[:, 12:, :12] = -np.linalg.solve(safe_lead, mat[:, 0])
        companion[:, 12:, 12:] = -np.linalg.solve(safe_lead, mat[:, 1])
        companion[~ok] = 0.0
        eigenvalues, vectors = np.linalg.eig(companion)
        angle_imag = np.abs(np.arctan(eigenvalues).imag) * 2.0  # Im(2 atan x); inf at +-i
        angle_imag = np.where(np.isfinite(angle_imag), angle_imag, np.inf)
        pose_k, eig_k = np.nonzero((angle_imag < NEAR_REAL_TOL) & ok[:, None])
        x_d = eigenvalues[pose_k, eig_k].real
        vec = vectors[pose_k, :, eig_k]
        mono = np.where((np.abs(x_d) <= 1.0)[:, None], vec[:, :12], vec[:, 12:])
        grid = mono.reshape(-1, 4, 3)                               # [x_e power, x_f power]
        theta = np.zeros((len(x_d), 6))
        phase_d, phase_e, phase_f = split.phases_rad
        theta[:, jd] = 2.0 * np.arctan(x_d) + phase_d
        theta[:, je] = _ratio_angle(grid) + phase_e
        theta[:, jf] = _ratio_angle(np.transpose(grid, (0, 2, 1))) + phase_f
        mono_d, mono_e, mono_f = (_monomials(theta[:, j]) for j in (jd, je, jf))
        rhs = np.einsum("mkabc,ma,mb,mc->mk", lhs[pose_k], mono_d, mono_e, mono_f,
                        optimize=True)
        # The 8 products by least squares (the pseudo-inverse from the same SVD).
        coef = np.einsum("mki,mk->mi", u[pose_k, :, :8], rhs) / sv[pose_k]
        found = np.einsum("mji,mj->mi", vt[pose_k], coef)  # (c_c, s_c, c_b, ., ., s_b, ...)
        theta[:, jc] = np.arctan2(found[:, 1], found[:, 0])
        theta[:, jb] = np.arctan2(found[:, 5], found[:, 2])
        rest = np.array(after)[:, pose_k] if len(pose_k) else np.zeros((6, 0, 4, 4))
        x = rest[ja]
        for j in (jb, jc, jd, je, jf):
            x = x @ _rotation_z(split.sign * theta[:, j]) @ rest[j]
        theta[:, ja] = split.sign * np.arctan2(x[:, 0, 1], x[:, 0, 0])
        theta, sigma = self._refine(theta, pose[pose_k])
        good = _pose_error(self.forward(theta), pose[pose_k]) < POSE_TOL
        must = angle_imag[pose_k, eig_k] < REAL_TOL
        failed = np.zeros(n, dtype=bool)
        np.logical_or.at(failed, pose_k[must & ~good], True)
        return self._collect(n, pose_k[good], theta[good], sigma[good], failed | ~ok,
                             angle_imag)

    def _refine(self, theta: np.ndarray, pose: np.ndarray):
        """Gauss-Newton steps on the ball pose; returns theta and the smallest singular
        value of the 6 x 6 ball Jacobian at it."""
        sigma = np.zeros(len(theta))
        for step in range(_REFINE_STEPS + 1):
            jac, ball = self._jacobian(theta)
            if step == _REFINE_STEPS:
                sigma = np.linalg.svd(jac, compute_uv=False)[:, -1] if len(theta) else sigma
                break
            e_p = pose[:, :3, 3] - ball[:, :3, 3]
            e_w = 0.5 * sum(np.cross(ball[:, :3, c], pose[:, :3, c]) for c in range(3))
            err = np.concatenate([e_p, e_w], axis=1)
            theta = theta + _solve_ls(jac, err)
        return theta, sigma

    def _jacobian(self, theta: np.ndarray):
        t = np.broadcast_to(self._k[0], theta.shape[:-1] + (4, 4))
        axes, origins = [], []
        for i in range(6):
            t = t @ _rotation_z(theta[..., i])
            axes.append(t[..., :3, 2])
            origins.append(t[..., :3, 3])
            t = t @ self._k[i + 1]
        jac = np.zeros(theta.shape[:-1] + (6, 6))
        for i in range(6):
            jac[..., :3, i] = np.cross(axes[i], t[..., :3, 3] - origins[i])
            jac[..., 3:, i] = axes[i]
        return jac, t

    def _collect(self, n, pose_k, theta, sigma, failed, angle_imag) -> _SplitResult:
        """Distinct solutions per pose, sorted by theta_1 then theta_2, and the test."""
        wrapped = (theta + math.pi) % TWO_PI - math.pi
        order = np.lexsort((wrapped[:, 1], wrapped[:, 0], pose_k))
        pose_k, wrapped, sigma = pose_k[order], wrapped[order], sigma[order]
        # Equal candidates (a double root found twice) sort next to each other.
        gap = np.abs((wrapped[1:] - wrapped[:-1] + math.pi) % TWO_PI - math.pi).max(axis=1)
        repeat = np.concatenate([np.zeros(min(1, len(pose_k)), dtype=bool),
                                 (gap < DUPLICATE_TOL_RAD) & (pose_k[1:] == pose_k[:-1])])
        pose_k, wrapped, sigma = pose_k[~repeat], wrapped[~repeat], sigma[~repeat]
        count = np.bincount(pose_k, minlength=n)
        first = np.concatenate([[0], np.cumsum(count)[:-1]])
        rank = np.arange(len(pose_k)) - first[pose_k]
        fits = rank < MAX_SOLUTIONS
        out = np.zeros((n, MAX_SOLUTIONS, 6))
        sig = np.full((n, MAX_SOLUTIONS), -np.inf)
        out[pose_k[fits], rank[fits]] = wrapped[fits]
        sig[pose_k[fits], rank[fits]] = sigma[fits]
        overflow = count > MAX_SOLUTIONS
        count = np.minimum(count, MAX_SOLUTIONS)
        exists = np.arange(MAX_SOLUTIONS)[None] < count[:, None]
        singular = exists & (sig < SINGULAR_TOL)
        odd = (count % 2 == 1) & ~singular.any(axis=1)
        passed = ~(failed | odd | overflow)
        margin = np.where(count > 0, sig.max(axis=1), -np.min(angle_imag, axis=1))
        return _SplitResult(out, count, passed, margin, singular)

    def _qualified_splits(self) -> tuple[Split, ...]:
        """The splits that recover every one of seeded random configurations of the arm."""
        rng = np.random.default_rng(_QUALIFY_SEED)
        theta = rng.uniform(-math.pi, math.pi, (_QUALIFY_POSES, 6))
        poses = self.forward(theta)
        keep = []
        for split in SPLITS:
            with np.errstate(all="ignore"):
                result = self._solve_split(poses, split)
            if not result.passed.all():
                continue
            gap = np.abs((result.theta - theta[:, None] + math.pi) % TWO_PI - math.pi).max(axis=2)
            gap[np.arange(MAX_SOLUTIONS)[None] >= result.count[:, None]] = np.inf
            if np.all(gap.min(axis=1) < 1e-7):
                keep.append(split)
        return tuple(keep)

    # --- the public solve ------------------------------------------------------------

    def solve(self, transform_ball_to_world: np.ndarray) -> GeneralIKSolutions:
        """IK for ball-frame poses (flange @ T_ball), array (N, 4, 4) or (4, 4).

        Returns:
            GeneralIKSolutions with N rows: slot k holds the k-th distinct solution
            (sorted by theta_1, then theta_2) and its 2 pi shifts within the limits;
            unused slots are zeros flagged UNREACHABLE.
        """
        t, _ = as_batch(transform_ball_to_world, (4, 4), "transform_ball_to_world")
        n = t.shape[0]
        with np.errstate(all="ignore"):
            result = self._solve_split(t, self.splits[0])
            for split in self.splits[1:]:
                retry = np.nonzero(~result.passed)[0]
                if not len(retry):
                    break
                again = self._solve_split(t[retry], split)
                better = again.passed
                for field in _SplitResult._fields:
                    getattr(result, field)[retry[better]] = getattr(again, field)[better]
        return self._slots(result, n)

    def _slots(self, result: _SplitResult, n: int) -> GeneralIKSolutions:
        robot = self.robot
        lower, upper = robot.position_lower_rad, robot.position_upper_rad
        n_shift = self.n_candidates // MAX_SOLUTIONS
        q = result.theta - robot.mdh_theta_offset_rad
        placed = lower + (q - lower + LIMIT_TOL_RAD) % TWO_PI - LIMIT_TOL_RAD
        q_out = np.zeros((n, self.n_candidates, 6))
        flags = np.full((n, self.n_candidates), UNREACHABLE, dtype=np.uint8)
        exists = np.arange(MAX_SOLUTIONS)[None] < result.count[:, None]
        for k in range(n_shift):
            rem, shifted = k, placed.copy()
            for j in range(6):
                shifted[..., j] += TWO_PI * (rem % self._nrep[j])
                rem //= self._nrep[j]
            outside = np.any(shifted > upper + LIMIT_TOL_RAD, axis=2)
            flag = (np.where(outside, OUT_OF_LIMITS, 0)
                    | np.where(result.singular, JACOBIAN_SINGULAR, 0)).astype(np.uint8)
            slots = np.arange(MAX_SOLUTIONS) * n_shift + k
            q_out[:, slots] = np.where(exists[..., None], np.where(outside[..., None], placed,
                                                                   shifted), 0.0)
            flags[:, slots] = np.where(exists, flag, UNREACHABLE)
        return GeneralIKSolutions(q_rad=q_out, flags=flags, reach_margin=result.margin,
                                  complete=result.passed.copy(), n_solutions=result.count)


def refuse_degenerate(robot: Robot) -> None:
    """Raise UnsupportedKinematicsError naming the axes when :func:`degenerate_axes` finds
    the arm degenerate."""
    why = degenerate_axes(robot)
    if why:
        raise UnsupportedKinematicsError(
            f"robot '{robot.name}': its joints cannot place the ball in 6 degrees of "
            f"freedom: {why}", field="mdh", value=robot.name,
            allowed="no two consecutive axes on one line, at most three consecutive axes "
            "parallel")


def degenerate_axes(robot: Robot) -> str | None:
    """Why the arm's joints cannot span the ball's 6 degrees of freedom (two consecutive
    axes on one line, or four consecutive axes parallel), or None."""
    alpha, a = robot.mdh_alpha_rad, robot.mdh_a_m
    parallel = np.abs(np.sin(alpha)) < _PARALLEL_TOL
    for j in range(1, 6):
        if parallel[j] and abs(a[j]) <= _GEOMETRY_TOL_M:
            return (f"axes {j} and {j + 1} are one line (row {j + 1}: alpha = "
                    f"{math.degrees(alpha[j]):g} deg, a = {a[j]:g} m)")
    for j in range(1, 4):
        if parallel[j:j + 3].all():
            return f"axes {j} to {j + 3} are parallel (rows {j + 1}-{j + 3}: alpha 0 or 180 deg)"
    return None


def _monomials(theta: np.ndarray) -> np.ndarray:
    return np.stack([np.ones_like(theta), np.cos(theta), np.sin(theta)], axis=-1)


def _ratio_angle(grid: np.ndarray) -> np.ndarray:
    """2 atan(x) of a rank-one grid whose rows go as powers of x (rows 0..3), from the
    ratios of consecutive rows: atan2(num, den) with the denominator of the better
    conditioned direction (x or 1 / x)."""
    num = np.sum((grid[:, 1:] * np.conj(grid[:, :-1])).real, axis=(1, 2))
    low = np.sum(np.abs(grid[:, :-1]) ** 2, axis=(1, 2))
    high = np.sum(np.abs(grid[:, 1:]) ** 2, axis=(1, 2))
    return 2.0 * np.where(low >= high, np.arctan2(num, low), np.arctan2(high, num))


def _solve_ls(jac: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Least-squares steps of a batch of 6 x 6 systems (damped where singular)."""
    jt = np.transpose(jac, (0, 2, 1))
    normal = jt @ jac + 1e-14 * np.eye(6)
    return np.linalg.solve(normal, np.einsum("nij,nj->ni", jt, err)[..., None])[..., 0]


def _pose_error(reached: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return np.abs(reached[..., :3, :] - pose[..., :3, :]).max(axis=(-2, -1))
