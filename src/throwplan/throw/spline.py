"""The two-segment cubic joint spline of Section IV, step 5, in closed form.

Segment a on [0, h_a] starts at rest and reaches the release state (q_r, qd_r) with zero
acceleration; segment b on [h_a, H_s] continues with the same position, velocity and
(zero) acceleration at h_a and comes to rest at H_s = h_a + h_b. Coefficients are in
absolute time t as printed in the paper:

    a_a = -qd_r / (3 h_a^2),  b_a = qd_r / h_a,  c_a = 0,  d_a = q_r - 2 qd_r h_a / 3
    a_b = -qd_r / (3 h_b^2),  b_b = qd_r h_a / h_b^2,  c_b = qd_r (1 - h_a^2 / h_b^2),
    d_b = q_r + qd_r (-h_a + h_a^3 / (3 h_b^2))

Derived facts the constraints use (each tested):
* qd(t) = qd_r s (2 - s) on a (s = t / h_a) and qd_r (1 - u^2) on b (u = (t - h_a) / h_b):
  it never changes sign, so q is monotone and its extremes are q(0) = q_r - 2 qd_r h_a / 3
  and q(H_s) = q_r + 2 qd_r h_b / 3 (constraints (2)-(3) at the endpoints only);
* |qd| peaks at h_a: |qd_r| (constraint (4));
* |qdd| peaks at t = 0+ (2 |qd_r| / h_a) and t = H_s- (2 |qd_r| / h_b); the spline starts
  and ends with an acceleration step from and to rest (constraint (5) bounds the step);
* jerk is constant per segment, 6 a: -2 qd_r / h_a^2 and -2 qd_r / h_b^2 (constraint (6));
* the squared-jerk integral is 4 qd_r^2 (1 / h_a^3 + 1 / h_b^3) (objective (1)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from throwplan._lanes import LANES


@nb.njit(cache=True, inline="always")
def spline_state(t, q_r, qd_r, h_a, h_b):
    """(q, qd, qdd, jerk) of one joint at time t in [0, h_a + h_b]."""
    if t <= h_a:
        aa = -qd_r / (3.0 * h_a * h_a)
        ba = qd_r / h_a
        da = q_r - qd_r * 2.0 * h_a / 3.0
        return (((aa * t + ba) * t) * t + da, (3.0 * aa * t + 2.0 * ba) * t,
                6.0 * aa * t + 2.0 * ba, 6.0 * aa)
    ab = -qd_r / (3.0 * h_b * h_b)
    bb = qd_r * h_a / (h_b * h_b)
    cb = qd_r - qd_r * h_a * h_a / (h_b * h_b)
    db = q_r + qd_r * (-h_a + h_a ** 3 / (3.0 * h_b * h_b))
    return (((ab * t + bb) * t + cb) * t + db, (3.0 * ab * t + 2.0 * bb) * t + cb,
            6.0 * ab * t + 2.0 * bb, 6.0 * ab)


@nb.njit(cache=True, inline="always", error_model="numpy")
def spline_lanes(block, t_row, ha_row, hb_row, q_r_row, qd_r_row, q_row, qd_row, qdd_row):
    """:func:`spline_state` in every lane of a lane block (:mod:`throwplan._lanes`): the
    time, h_a and h_b rows and the 6 rows of q_r and qd_r in, the 6 rows each of q, qd and
    qdd out. The segment test compiles to a select (both segments are short arithmetic),
    so the loop vectorises."""
    for j in range(6):
        q_r_j, qd_r_j = (q_r_row + j) * LANES, (qd_r_row + j) * LANES
        q_j, qd_j, qdd_j = (q_row + j) * LANES, (qd_row + j) * LANES, (qdd_row + j) * LANES
        for lane in range(LANES):
            q, qd, qdd, _ = spline_state(block[t_row * LANES + lane], block[q_r_j + lane],
                                         block[qd_r_j + lane], block[ha_row * LANES + lane],
                                         block[hb_row * LANES + lane])
            block[q_j + lane] = q
            block[qd_j + lane] = qd
            block[qdd_j + lane] = qdd


@nb.njit(cache=True)
def _sample_kernel(t, q_r, qd_r, h_a, h_b, q, qd, qdd, jerk):
    for n in range(q_r.shape[0]):
        for k in range(t.shape[1]):
            for j in range(6):
                q[n, k, j], qd[n, k, j], qdd[n, k, j], jerk[n, k, j] = spline_state(
                    t[n, k], q_r[n, j], qd_r[n, j], h_a[n], h_b[n])


@dataclass(frozen=True)
class TwoSegmentSpline:
    """A batch of joint splines from rest, through the release state at h_a, to rest.

    Attributes:
        q_release_rad: q_r, array (N, 6).
        qd_release_rad_s: qd_r, array (N, 6).
        accel_duration_s: h_a, array (N,).
        decel_duration_s: h_b, array (N,).
    """

    q_release_rad: np.ndarray
    qd_release_rad_s: np.ndarray
    accel_duration_s: np.ndarray
    decel_duration_s: np.ndarray

    @property
    def duration_s(self) -> np.ndarray:
        """H_s = h_a + h_b, array (N,)."""
        return self.accel_duration_s + self.decel_duration_s

    def coefficients(self) -> dict[str, np.ndarray]:
        """The paper's a, b, c, d of both segments (absolute time), each (N, 6)."""
        qr, qd = self.q_release_rad, self.qd_release_rad_s
        ha, hb = self.accel_duration_s[:, None], self.decel_duration_s[:, None]
        return {
            "a_a": -qd / (3 * ha**2), "b_a": qd / ha, "c_a": np.zeros_like(qd),
            "d_a": qr - qd * 2 * ha / 3,
            "a_b": -qd / (3 * hb**2), "b_b": qd * ha / hb**2, "c_b": qd - qd * ha**2 / hb**2,
            "d_b": qr + qd * (-ha + ha**3 / (3 * hb**2)),
        }

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd, jerk) at times t, each (N, K, 6); t is (K,) shared or (N, K).

        At t = h_a the acceleration segment is used (both agree there up to jerk).
        """
        n = self.q_release_rad.shape[0]
        t = np.broadcast_to(np.asarray(t_s, dtype=float), (n, np.shape(t_s)[-1]))
        t = np.ascontiguousarray(t)
        shape = (n, t.shape[1], 6)
        q, qd, qdd, jerk = (np.empty(shape) for _ in range(4))
        _sample_kernel(t, self.q_release_rad, self.qd_release_rad_s, self.accel_duration_s,
                       self.decel_duration_s, q, qd, qdd, jerk)
        return q, qd, qdd, jerk

    def start_position_rad(self) -> np.ndarray:
        """q(0), array (N, 6)."""
        return self.q_release_rad - 2.0 * self.qd_release_rad_s * self.accel_duration_s[:, None] / 3.0

    def end_position_rad(self) -> np.ndarray:
        """q(H_s), array (N, 6)."""
        return self.q_release_rad + 2.0 * self.qd_release_rad_s * self.decel_duration_s[:, None] / 3.0

    def start_acceleration_rad_s2(self) -> np.ndarray:
        """qdd(0+) = 2 qd_r / h_a, array (N, 6): the step the motion starts with."""
        return 2.0 * self.qd_release_rad_s / self.accel_duration_s[:, None]

    def end_acceleration_rad_s2(self) -> np.ndarray:
        """qdd(H_s-) = -2 qd_r / h_b, array (N, 6): the step the motion ends with."""
        return -2.0 * self.qd_release_rad_s / self.decel_duration_s[:, None]

    def squared_jerk_integral(self) -> np.ndarray:
        """Sum over joints of the integral of jerk^2 over [0, H_s], array (N,)."""
        ha, hb = self.accel_duration_s, self.decel_duration_s
        return 4.0 * np.sum(self.qd_release_rad_s**2, axis=1) * (1.0 / ha**3 + 1.0 / hb**3)
