"""The planning IK of 6R arms without a closed form: damped Gauss-Newton steps from eight
seed configurations, compiled and allocation-free, so that the throw kernel plans these
arms as it plans the others.

The eight seeds take the eight candidate slots of the closed forms (slot g holds what
Newton's method reaches from seed g, and its 2 pi shifts within the limits). They are the
solutions :class:`~throwplan.kinematics.GeneralIK` finds at the ball pose of the arm's
mid-range configuration, the mid-range configuration first, completed by seeded random
configurations within the limits. What a slot holds is a function of the pose (the
basin of attraction its seed lies in), so a plan stores and re-checks its slot as for the
closed forms; unlike them a slot is not all of one solution branch, and the eight slots
are not every solution of the pose: :class:`~throwplan.kinematics.GeneralIK` gives all.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numba as nb
import numpy as np

from throwplan._jit import NO_RUNTIME
from throwplan.errors import UnsupportedKinematicsError
from throwplan.kinematics.ik_common import (
    JACOBIAN_SINGULAR,
    TWO_PI,
    flange_of,
    place_angle,
    twist_table,
    write_branch,
    write_unreachable,
)
from throwplan.kinematics.ik_general import GeneralIK
from throwplan.kinematics.mdh import _chain_frames, ball_pose
from throwplan.robot import Robot, robot_from_mapping

N_SEEDS = 8
"""Seeds, one per candidate slot group (the closed forms' eight branches)."""
STAGES = 4
"""The goal moves from the seed's pose to the target in this many stages."""
STAGE_STEPS = 5
"""Gauss-Newton steps of an intermediate stage at most."""
STAGE_TOL = 1e-4
"""An intermediate stage stops once its goal is met to this."""
MAX_STEPS = 30
"""Gauss-Newton steps of the last stage (the target itself) at most."""
STEP_LIMIT_RAD = 0.5
"""The largest joint change of one step (a damped step far from the solution)."""
CONVERGED = 1e-13
"""Steps stop once the flange pose is met to this (m and rotation-matrix entries)."""
REACHED = 1e-10
"""A seed's end point is a solution when it meets the pose to this."""
_DAMPING = 1e-12  # Levenberg term of the normal equations: keeps singular steps finite
_SEED_RNG = 20261218


@nb.njit(cache=True, inline="always")
def _solve_normal(system, det_out):
    """Solve the 6 x 6 symmetric positive system in system[:, :6] with right-hand side
    system[:, 6] in place (Gaussian elimination); det_out[0] gets its determinant."""
    det = 1.0
    for k in range(6):
        pivot = system[k, k]
        det *= pivot
        for i in range(k + 1, 6):
            factor = system[i, k] / pivot
            for j in range(k, 7):
                system[i, j] -= factor * system[k, j]
    for k in range(5, -1, -1):
        value = system[k, 6]
        for j in range(k + 1, 6):
            value -= system[k, j] * system[j, 6]
        system[k, 6] = value / system[k, k]
    det_out[0] = det


@nb.njit(cache=True, inline="always")
def _newton(q, goal, steps, tol, ca, sa, a, d, offset, frames, jac, system, det):
    """Damped Gauss-Newton steps moving q (6,) towards the flange pose ``goal`` (3, 4),
    until the pose is met to ``tol`` or ``steps`` are taken; returns the pose error and
    leaves det(J^T J) of the last configuration in det[0]."""
    error = np.inf
    for _ in range(steps):
        _chain_frames(q, ca, sa, a, d, offset, frames)
        tip = frames[5]
        error = 0.0
        for r in range(3):
            for c in range(4):
                error = max(error, abs(tip[r, c] - goal[r, c]))
        e0, e1, e2 = goal[0, 3] - tip[0, 3], goal[1, 3] - tip[1, 3], goal[2, 3] - tip[2, 3]
        e3 = e4 = e5 = 0.0
        for c in range(3):  # 0.5 sum_c (R[:, c] x R_goal[:, c])
            x0, x1, x2 = tip[0, c], tip[1, c], tip[2, c]
            y0, y1, y2 = goal[0, c], goal[1, c], goal[2, c]
            e3 += 0.5 * (x1 * y2 - x2 * y1)
            e4 += 0.5 * (x2 * y0 - x0 * y2)
            e5 += 0.5 * (x0 * y1 - x1 * y0)
        for i in range(6):  # the geometric Jacobian at the flange
            zx, zy, zz = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
            rx = tip[0, 3] - frames[i, 0, 3]
            ry = tip[1, 3] - frames[i, 1, 3]
            rz = tip[2, 3] - frames[i, 2, 3]
            jac[0, i] = zy * rz - zz * ry
            jac[1, i] = zz * rx - zx * rz
            jac[2, i] = zx * ry - zy * rx
            jac[3, i], jac[4, i], jac[5, i] = zx, zy, zz
        for i in range(6):  # normal equations J^T J dq = J^T e
            system[i, 6] = (jac[0, i] * e0 + jac[1, i] * e1 + jac[2, i] * e2
                            + jac[3, i] * e3 + jac[4, i] * e4 + jac[5, i] * e5)
            for j in range(6):
                acc = _DAMPING if i == j else 0.0
                for r in range(6):
                    acc += jac[r, i] * jac[r, j]
                system[i, j] = acc
        _solve_normal(system, det)
        if error < tol:
            break
        largest = 0.0
        for j in range(6):
            largest = max(largest, abs(system[j, 6]))
        scale = STEP_LIMIT_RAD / largest if largest > STEP_LIMIT_RAD else 1.0
        for j in range(6):
            q[j] += scale * system[j, 6]
    return error


@nb.njit(cache=True, inline="always", error_model="numpy")
def _rotation_log(r):
    """Unit axis and angle of the rotation r (row-major 9-tuple), angle in [0, pi]."""
    cos_angle = min(1.0, max(-1.0, 0.5 * (r[0] + r[4] + r[8] - 1.0)))
    angle = math.acos(cos_angle)
    wx, wy, wz = r[7] - r[5], r[2] - r[6], r[3] - r[1]
    norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    if norm > 1e-6:
        return wx / norm, wy / norm, wz / norm, angle
    if cos_angle > 0.0:
        return 1.0, 0.0, 0.0, 0.0
    # Near pi: the axis from the largest diagonal entry of (r + I) / 2 = w w^T.
    xx, yy, zz = (r[0] + 1.0) / 2.0, (r[4] + 1.0) / 2.0, (r[8] + 1.0) / 2.0
    if xx >= yy and xx >= zz:
        x = math.sqrt(max(xx, 0.0))
        return x, (r[1] + r[3]) / (4.0 * x), (r[2] + r[6]) / (4.0 * x), angle
    if yy >= zz:
        y = math.sqrt(max(yy, 0.0))
        return (r[1] + r[3]) / (4.0 * y), y, (r[5] + r[7]) / (4.0 * y), angle
    z = math.sqrt(max(zz, 0.0))
    return (r[2] + r[6]) / (4.0 * z), (r[5] + r[7]) / (4.0 * z), z, angle


@nb.njit(cache=True, error_model="numpy", **NO_RUNTIME)
def _ik_seeded_kernel(t_ball, pinned, ik, q_out, flags_out, reach_out, workspace):
    """What Newton's method reaches from each seed for every ball pose (N, 4, 4), into q_out
    (N, S, 6), flags_out (N, S) and reach_out (N,): the best slot's margin, or with
    ``pinned[n] >= 0`` only that slot's group, solved, and its margin. A margin is
    |det J|^(1/6) (at most 1) where the seed reached the pose, minus the pose error where
    it did not. From each seed the goal moves to the pose in STAGES steps (position on the
    line, rotation about the fixed axis between them), a few Newton steps each: path
    following reaches poses that Newton's method from the seed alone stalls short of."""
    n_shift = q_out.shape[1] // 8
    t_ball_inv, a, d, offset = ik.t_ball_inv, ik.a, ik.d, ik.offset
    lower, upper, nrep, seeds = ik.lower, ik.upper, ik.nrep, ik.seeds
    ca, sa = twist_table(ik.alpha, workspace.twist)
    goal, angles, frames = workspace.flange, workspace.block, workspace.frames
    system, q, det, jac = workspace.system, workspace.q, workspace.det, workspace.jac
    # Frame j + 1's origin is |(a_j, d_j)| from frame j's (MDH row j), so no flange farther
    # from frame 1's origin (fixed on axis 1) than rows 2-6 add up to is reachable: such
    # poses are answered at once, their margin minus the excess.
    o1x, o1y, o1z = a[0], -sa[0] * d[0], ca[0] * d[0]
    reach = 0.0
    for j in range(1, 6):
        reach += math.sqrt(a[j] * a[j] + d[j] * d[j])
    for n in range(t_ball.shape[0]):
        f = flange_of(t_ball[n], t_ball_inv, goal)
        pinned_group = pinned[n] // n_shift if pinned[n] >= 0 else -1
        far = math.sqrt((f[9] - o1x) ** 2 + (f[10] - o1y) ** 2 + (f[11] - o1z) ** 2) - reach
        if far > 0.0:
            write_unreachable(q_out, flags_out, n, 0, q_out.shape[1])
            reach_out[n] = -far
            continue
        best = -np.inf
        pinned_reach = -np.inf
        for g in range(N_SEEDS):
            base = g * n_shift
            if pinned_group >= 0 and g != pinned_group:
                write_unreachable(q_out, flags_out, n, base, base + n_shift)
                continue
            for j in range(6):
                q[j] = seeds[g, j]
            _chain_frames(q, ca, sa, a, d, offset, frames)
            s0 = frames[5]
            r0 = (s0[0, 0], s0[0, 1], s0[0, 2], s0[1, 0], s0[1, 1], s0[1, 2], s0[2, 0],
                  s0[2, 1], s0[2, 2])
            p0 = (s0[0, 3], s0[1, 3], s0[2, 3])
            # R0^T R_target, row-major
            rel = (r0[0] * f[0] + r0[3] * f[3] + r0[6] * f[6],
                   r0[0] * f[1] + r0[3] * f[4] + r0[6] * f[7],
                   r0[0] * f[2] + r0[3] * f[5] + r0[6] * f[8],
                   r0[1] * f[0] + r0[4] * f[3] + r0[7] * f[6],
                   r0[1] * f[1] + r0[4] * f[4] + r0[7] * f[7],
                   r0[1] * f[2] + r0[4] * f[5] + r0[7] * f[8],
                   r0[2] * f[0] + r0[5] * f[3] + r0[8] * f[6],
                   r0[2] * f[1] + r0[5] * f[4] + r0[8] * f[7],
                   r0[2] * f[2] + r0[5] * f[5] + r0[8] * f[8])
            wx, wy, wz, angle = _rotation_log(rel)
            error = np.inf
            for stage in range(1, STAGES + 1):
                last = stage == STAGES
                share = stage / STAGES
                c, s = math.cos(share * angle), math.sin(share * angle)
                t = 1.0 - c
                step = (c + t * wx * wx, t * wx * wy - s * wz, t * wx * wz + s * wy,
                        t * wx * wy + s * wz, c + t * wy * wy, t * wy * wz - s * wx,
                        t * wx * wz - s * wy, t * wy * wz + s * wx, c + t * wz * wz)
                for r in range(3):
                    for k in range(3):
                        goal[r, k] = (f[3 * r + k] if last else
                                      r0[3 * r] * step[k] + r0[3 * r + 1] * step[3 + k]
                                      + r0[3 * r + 2] * step[6 + k])
                    goal[r, 3] = f[9 + r] if last else p0[r] + share * (f[9 + r] - p0[r])
                error = _newton(q, goal, MAX_STEPS if last else STAGE_STEPS,
                                CONVERGED if last else STAGE_TOL, ca, sa, a, d, offset,
                                frames, jac, system, det)
            if not error < REACHED:
                write_unreachable(q_out, flags_out, n, base, base + n_shift)
                margin = -error if error == error else -np.inf
            else:
                det_j = math.sqrt(max(det[0], 0.0))
                margin = min(1.0, det_j ** (1.0 / 6.0))
                row = 6 * g
                for j in range(6):
                    angles[row + j] = place_angle(q[j] + offset[j], offset[j], lower[j])
                flag = JACOBIAN_SINGULAR if margin < 1e-6 else np.uint8(0)
                write_branch(angles, row, flag, upper, nrep, q_out, flags_out, n, base)
            best = max(best, margin)
            if g == pinned_group:
                pinned_reach = margin
        reach_out[n] = pinned_reach if pinned_group >= 0 else best


def planning_seeds(robot: Robot) -> np.ndarray:
    """The eight seed configurations of :func:`_ik_seeded_kernel` (module docstring),
    array (8, 6); computed once per robot description (the elimination's set-up takes a
    fraction of a second, and every ThrowProblem of the arm asks)."""
    key = robot.description.model_dump_json(exclude={"visual_meshes", "named_poses_deg"})
    return _seeds_of(key).copy()


@lru_cache(maxsize=16)
def _seeds_of(description_json: str) -> np.ndarray:
    robot = robot_from_mapping(json.loads(description_json))
    lower, upper = robot.position_lower_rad, robot.position_upper_rad
    middle = (lower + upper) / 2.0
    seeds = [middle]
    try:
        solutions = GeneralIK(robot).solve(ball_pose(robot, middle))
    except UnsupportedKinematicsError:
        solutions = None
    if solutions is not None:
        for q in solutions.q_rad[0][solutions.valid[0]]:
            gap = np.abs((np.array(seeds) - q + math.pi) % TWO_PI - math.pi).max(axis=1)
            if gap.min() > 1e-6 and len(seeds) < N_SEEDS:
                seeds.append(q)
    rng = np.random.default_rng(_SEED_RNG)
    while len(seeds) < N_SEEDS:
        seeds.append(rng.uniform(lower, upper))
    return np.array(seeds)
