"""Release windows: throws whose ball lands within a tolerance E of the target for every
release instant in [h_a - J, h_a + J] (issue 19, item 3).

A gripper opens late or early by a few milliseconds. Released at h_a + delta, the ball
leaves in the hand's state then (the spline's q, qd, through the forward kinematics and
the ball's velocity J(q) qd) and flies drag-free; it lands where it comes down through
the target's height (the plane through the target normal to gravity), displaced by
D(delta) from the target, D(0) = 0.

**The constraint.** On each side of h_a (late: delta in [0, J]; early: [-J, 0]) D is
smooth, and over a few milliseconds a quadratic in delta to far below a millimetre (the
cubic term comes from the spline's jerk). The vector quadratic through D(0) = 0,
D1 = D(J/2) and D2 = D(J) is D(s J) = A s + B s^2 with A = 4 D1 - D2, B = 2 D2 - 4 D1,
s in [0, 1]; its largest norm over the side, M, is the largest of |A + B| (s = 1) and
its values at the roots in (0, 1) of d|D|^2/ds / 2s = |A|^2 + 3 A.B s + 2 |B|^2 s^2.
The kernel adds two columns to U(h), (E - M_late) / (E + M_late) and the same early:
>= 0 exactly when M <= E, continuous, smooth but where the largest norm moves from s = 1
inside, which the SQP follows like any other margin. The form keeps a far miss at a
violation below 1, as the other normalised margins are, so that a tight window does not
outweigh them in the planner's violation sums. M is the window's worst error up to the cubic term; the planner then
checks the window densely (:func:`window_landing_errors`, 0.25 ms steps, the ball from
the sampled state) and reports the worst error it finds.

Drag: the window columns fly drag-free; a drag-aware plan with a window is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
from numba.extending import overload
import numpy as np

from throwplan.errors import InputError
from throwplan.kinematics.mdh import _chain_frames
from throwplan.throw.layout import WINDOW_COLUMNS, WINDOW_NAMES
from throwplan.throw.spline import spline_state

__all__ = ["NO_WINDOW", "WINDOW_COLUMNS", "WINDOW_NAMES", "ReleaseWindow", "WindowCheck",
           "check_window", "margins_of_window", "window_landing_errors", "window_margins",
           "window_scratch"]

MAX_JITTER_S = 0.05
DENSE_STEP_S = 2.5e-4
"""Step of the dense check of a planned window."""
NO_LANDING = -1.0
"""Window margin where a shifted release never comes down through the target's height."""


@dataclass(frozen=True)
class ReleaseWindow:
    """Release within +-``jitter_s`` of h_a must land within ``tolerance_m``.

    Raises:
        InputError: naming the field, for a jitter outside (0, 50 ms] or a tolerance
            outside (0, 1 m].
    """

    jitter_s: float
    tolerance_m: float

    def __post_init__(self) -> None:
        for name, value, high in (("jitter_s", self.jitter_s, MAX_JITTER_S),
                                  ("tolerance_m", self.tolerance_m, 1.0)):
            if not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                           and 0.0 < value <= high):
                raise InputError(f"release window {name} = {value!r}; allowed: a number in "
                                 f"(0, {high:g}]", field=name, value=value,
                                 allowed=f"(0, {high:g}]")

    def kernel_argument(self) -> tuple[float, float]:
        """(J, E) as the throw kernel reads them."""
        return (float(self.jitter_s), float(self.tolerance_m))


NO_WINDOW = ()
"""The kernel's argument without a window (no columns): a type of its own, so the kernels
compiled for problems without a window have no window code in them."""


class WindowCheck(NamedTuple):
    """A plan's window, checked densely.

    Attributes:
        jitter_s, tolerance_m: The window asked for.
        worst_error_m: The largest landing error found over the window.
        worst_offset_s: The release offset at which it is found.
        met: ``worst_error_m <= tolerance_m``.
    """

    jitter_s: float
    tolerance_m: float
    worst_error_m: float
    worst_offset_s: float
    met: bool

    def as_dict(self) -> dict:
        return {"jitter_s": self.jitter_s, "tolerance_m": self.tolerance_m,
                "worst_error_m": self.worst_error_m, "worst_offset_s": self.worst_offset_s,
                "met": self.met}


@nb.njit(cache=True, inline="always", error_model="numpy")
def _displacement(t, q_r, qd_r, h_a, h_b, ca, sa, a, d, offset, t_ball, target, gravity,
                  frames, q, qd, out):
    """D for a release at t: the landing point less the target into out (3,); False when
    the ball never comes down through the target's height."""
    h_s = h_a + h_b
    tc = min(max(t, 0.0), h_s)
    for j in range(6):
        state = spline_state(tc, q_r[j], qd_r[j], h_a, h_b)
        q[j] = state[0]
        qd[j] = state[1] if t < h_s else 0.0
    _chain_frames(q, ca, sa, a, d, offset, frames)
    f6 = frames[5]
    px = f6[0, 0] * t_ball[0, 3] + f6[0, 1] * t_ball[1, 3] + f6[0, 2] * t_ball[2, 3] + f6[0, 3]
    py = f6[1, 0] * t_ball[0, 3] + f6[1, 1] * t_ball[1, 3] + f6[1, 2] * t_ball[2, 3] + f6[1, 3]
    pz = f6[2, 0] * t_ball[0, 3] + f6[2, 1] * t_ball[1, 3] + f6[2, 2] * t_ball[2, 3] + f6[2, 3]
    vx = vy = vz = 0.0
    for j in range(6):
        f = frames[j]
        zx, zy, zz = f[0, 2], f[1, 2], f[2, 2]
        rx, ry, rz = px - f[0, 3], py - f[1, 3], pz - f[2, 3]
        vx += qd[j] * (zy * rz - zz * ry)
        vy += qd[j] * (zz * rx - zx * rz)
        vz += qd[j] * (zx * ry - zy * rx)
    g_norm = math.sqrt(gravity[0] ** 2 + gravity[1] ** 2 + gravity[2] ** 2)
    ux, uy, uz = -gravity[0] / g_norm, -gravity[1] / g_norm, -gravity[2] / g_norm
    height = ux * (px - target[0]) + uy * (py - target[1]) + uz * (pz - target[2])
    rise = ux * vx + uy * vy + uz * vz
    disc = rise * rise + 2.0 * g_norm * height
    if disc < 0.0:
        return False
    tf = (rise + math.sqrt(disc)) / g_norm
    half = 0.5 * tf * tf
    out[0] = px + vx * tf + gravity[0] * half - target[0]
    out[1] = py + vy * tf + gravity[1] * half - target[1]
    out[2] = pz + vz * tf + gravity[2] * half - target[2]
    return True


@nb.njit(cache=True, inline="always", error_model="numpy")
def quadratic_model_max(d1, d2):
    """M: the largest norm over s in [0, 1] of A s + B s^2 through 0, D1 (s = 1/2) and D2
    (s = 1) (module docstring)."""
    aa = ab = bb = 0.0
    for i in range(3):
        a = 4.0 * d1[i] - d2[i]
        b = 2.0 * d2[i] - 4.0 * d1[i]
        aa += a * a
        ab += a * b
        bb += b * b
    best = aa + 2.0 * ab + bb
    disc = 9.0 * ab * ab - 8.0 * bb * aa
    if bb > 0.0 and disc >= 0.0:
        root = math.sqrt(disc)
        for s in ((-3.0 * ab - root) / (4.0 * bb), (-3.0 * ab + root) / (4.0 * bb)):
            if 0.0 < s < 1.0:
                best = max(best, aa * s * s + 2.0 * ab * s ** 3 + bb * s ** 4)
    return math.sqrt(max(best, 0.0))


@nb.njit(cache=True, inline="always", error_model="numpy")
def window_margins(h, q_release, qd_release, status, window, c, target, gravity, scratch,
                   margins, column):
    """The two window margins of each evaluated candidate into ``margins[:, column:]``
    (module docstring); rows not evaluated keep theirs."""
    jitter, tolerance = window[0], window[1]
    frames, q, qd, d1, d2 = scratch
    for n in range(h.shape[0]):
        if status[n] != 0 and status[n] != 2:  # KernelStatus.OK, NO_IK_WITHIN_LIMITS
            continue
        h_s = h[n, 6]
        h_b = h[n, 7] * h_s
        h_a = h_s - h_b
        for side in range(2):
            sign = 1.0 if side == 0 else -1.0
            ok1 = _displacement(h_a + sign * 0.5 * jitter, q_release[n], qd_release[n], h_a,
                                h_b, c.ca, c.sa, c.a, c.d, c.offset, c.t_ball, target,
                                gravity, frames, q, qd, d1)
            ok2 = _displacement(h_a + sign * jitter, q_release[n], qd_release[n], h_a, h_b,
                                c.ca, c.sa, c.a, c.d, c.offset, c.t_ball, target, gravity,
                                frames, q, qd, d2)
            if not (ok1 and ok2):
                margins[n, column + side] = NO_LANDING
                continue
            worst = quadratic_model_max(d1, d2)
            margins[n, column + side] = (tolerance - worst) / (tolerance + worst)


def margins_of_window(h, q_release, qd_release, status, window, c, target, gravity, scratch,
                      margins, column):
    """:func:`window_margins` for a kernel's window argument; nothing for
    :data:`NO_WINDOW`."""
    if len(window) > 0:
        window_margins(h, q_release, qd_release, status, window, c, target, gravity, scratch,
                       margins, column)


@overload(margins_of_window, inline="always")
def _margins_of_window_typed(h, q_release, qd_release, status, window, c, target, gravity,
                             scratch, margins, column):
    if len(window) == 0:
        def no_window(h, q_release, qd_release, status, window, c, target, gravity, scratch,
                      margins, column):
            pass
        return no_window

    def with_window(h, q_release, qd_release, status, window, c, target, gravity, scratch,
                    margins, column):
        window_margins(h, q_release, qd_release, status, window, c, target, gravity,
                       scratch, margins, column)
    return with_window


def window_scratch() -> tuple:
    """Scratch of :func:`window_margins`: frames (6, 4, 4), q, qd (6,), D1, D2 (3,)."""
    return (np.empty((6, 4, 4)), np.empty(6), np.empty(6), np.empty(3), np.empty(3))


def window_landing_errors(robot, spline, target_m, gravity_m_s2, jitter_s: float,
                          step_s: float = DENSE_STEP_S) -> tuple[np.ndarray, np.ndarray]:
    """Offsets delta over [-J, J] in steps of at most ``step_s`` and the landing error
    |D(delta)| at each (drag-free, from the spline's state at h_a + delta), m."""
    from throwplan.kinematics import ball_pose_and_jacobian
    from throwplan.throw.flight import landing_points

    count = 2 * math.ceil(jitter_s / step_s) + 1
    offsets = np.linspace(-jitter_s, jitter_s, count)
    h_a, h_s = float(spline.accel_duration_s[0]), float(spline.duration_s[0])
    t = np.clip(h_a + offsets, 0.0, h_s)
    q, qd, _, _ = spline.sample(t)
    qd = np.where((h_a + offsets >= h_s)[:, None], 0.0, qd[0])
    pose, jacobian = ball_pose_and_jacobian(robot, q[0])
    p0 = pose[:, :3, 3]
    v0 = np.einsum("nij,nj->ni", jacobian[:, :3], qd)
    landing = landing_points(p0, v0, target_m, None, gravity_m_s2)
    errors = np.linalg.norm(landing - np.asarray(target_m), axis=1)
    return offsets, np.where(np.isfinite(errors), errors, np.inf)


def check_window(robot, spline, target_m, gravity_m_s2, window: ReleaseWindow) -> WindowCheck:
    """The plan's window checked densely (:func:`window_landing_errors`)."""
    offsets, errors = window_landing_errors(robot, spline, target_m, gravity_m_s2,
                                            window.jitter_s)
    k = int(np.argmax(errors))
    return WindowCheck(window.jitter_s, window.tolerance_m, float(errors[k]),
                       float(offsets[k]), bool(errors[k] <= window.tolerance_m))
