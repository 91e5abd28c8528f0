"""The joint motion a plan executes: the throw alone, or a whole pick-and-throw cycle.

One type for what tracking (:mod:`throwplan.control.simulate`), MuJoCo
(:mod:`throwplan.sim.closed_loop`), URScript (:mod:`throwplan.plan.urscript`) and the
viewer play: samples of q, qd and qdd from t = 0, and the instant the throw starts within
them (0 for the throw alone, the approach's duration in a cycle), so that the release is
at ``throw_start_s`` + h_a. Between samples the motion is interpolated by cubic Hermite
polynomials (q from q and qd, qd from qd and qdd) and linearly (qdd): on the 1 kHz samples
of a jerk-limited cycle that is exact to far below the encoders' resolution
(``tests/plan/test_motion.py`` measures it against Ruckig's own trajectory).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from throwplan.errors import InputError

__all__ = ["JointMotion"]


def _hermite(t, t0, dt, y0, y1, d0, d1):
    s = ((t - t0) / dt)[:, None]
    h00 = 2 * s ** 3 - 3 * s ** 2 + 1
    h10 = s ** 3 - 2 * s ** 2 + s
    h01 = -2 * s ** 3 + 3 * s ** 2
    h11 = s ** 3 - s ** 2
    return h00 * y0 + h10 * dt[:, None] * d0 + h01 * y1 + h11 * dt[:, None] * d1


class JointMotion(NamedTuple):
    """Samples of a motion: times (K,) from 0, q (K, 6), qd (K, 6), qdd (K, 6), and when
    its throw starts.

    Raises (from the constructors):
        InputError: for times that do not increase from 0, or values that are not finite.
    """

    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    throw_start_s: float

    @classmethod
    def of_throw(cls, plan) -> JointMotion:
        """The throw of a :class:`~throwplan.plan.result.ThrowPlan` alone, its samples."""
        tr = plan.trajectory
        return cls._checked(tr.t_s, tr.q_rad, tr.qd_rad_s, tr.qdd_rad_s2, 0.0, "the plan")

    @classmethod
    def of_cycle(cls, cycle) -> JointMotion:
        """The whole cycle of a :class:`~throwplan.plan.cycle.CyclePlan`."""
        s = cycle.samples
        throw = next(seg for seg in cycle.segments if seg.name == "throw")
        return cls._checked(s.t_s, s.q_rad, s.qd_rad_s, s.qdd_rad_s2, throw.t_start_s,
                            "the cycle")

    @classmethod
    def from_plan_file(cls, cycle: dict) -> JointMotion:
        """From a plan file's ``cycle`` section."""
        try:
            samples = cycle["samples"]
            t = np.asarray(samples["t"], dtype=float)
            arrays = [np.asarray(samples[k], dtype=float).reshape(t.size, 6)
                      for k in ("q", "qd", "qdd")]
            throw = next(s for s in cycle["segments"] if s["name"] == "throw")
            start = float(throw["t_start_s"])
        except (KeyError, TypeError, ValueError, StopIteration) as error:
            raise InputError(f"the plan file's cycle section is malformed: "
                             f"{type(error).__name__}: {error}", field="cycle") from None
        return cls._checked(t, *arrays, start, "the plan file's cycle")

    @classmethod
    def _checked(cls, t, q, qd, qdd, throw_start, what) -> JointMotion:
        if (t.ndim != 1 or t.size < 2 or t[0] != 0.0 or not np.all(np.diff(t) > 0.0)
                or not all(np.all(np.isfinite(a)) for a in (t, q, qd, qdd))
                or not 0.0 <= throw_start <= t[-1]):
            raise InputError(f"{what}: the samples are not increasing finite times from 0 "
                             "with finite q, qd and qdd, and a throw start within them",
                             field="cycle.samples")
        return cls(t, q, qd, qdd, float(throw_start))

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd (M, 6) at times t (M,), clamped into [0, duration]."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration_s)
        k = np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, self.t_s.size - 2)
        t0, dt = self.t_s[k], self.t_s[k + 1] - self.t_s[k]
        q = _hermite(t, t0, dt, self.q_rad[k], self.q_rad[k + 1], self.qd_rad_s[k],
                     self.qd_rad_s[k + 1])
        qd = _hermite(t, t0, dt, self.qd_rad_s[k], self.qd_rad_s[k + 1], self.qdd_rad_s2[k],
                      self.qdd_rad_s2[k + 1])
        s = ((t - t0) / dt)[:, None]
        qdd = (1.0 - s) * self.qdd_rad_s2[k] + s * self.qdd_rad_s2[k + 1]
        return q, qd, qdd
