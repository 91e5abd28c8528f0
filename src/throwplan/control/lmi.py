"""Per-joint constrained state feedback designed with LMIs (paper Section V, Theorem 1).

Each joint's tracking error x = [e1, e2] (position, velocity) follows e1' = e2, e2' = u
(eq. (10)), with the commanded acceleration v = u + z2ref' bounded by eq. (11). With the
plan's own acceleration range [a_min, a_max], eq. (12) bounds u in
[-v_max - a_min, v_max - a_max]; we take the symmetric part |u| <= u_max =
min(v_max - a_max, v_max + a_min), and a plan with u_max <= 0 cannot be tracked.

Design (Boyd, El Ghaoui, Feron, Balakrishnan, Sec. 7.2): find Q > 0 and Y with

* continuous time, decay rate alpha: A Q + Q A^T + B Y + Y^T B^T + 2 alpha Q <= 0
  (the paper prints the same statement as -AQ - QA^T - BY - Y^T B^T > 0);
* discrete time at the bus period T, contraction rho: [[rho^2 Q, (A_d Q + B_d Y)^T],
  [A_d Q + B_d Y, Q]] >= 0;
* input bound on the invariant ellipsoid {x^T Q^-1 x <= 1}: [[u_max^2, Y], [Y^T, Q]] >= 0;
* the whole initial-error box |e1| <= E1, |e2| <= E2 inside the ellipsoid: for each
  corner c, [[1, c^T], [c, Q]] >= 0 (the box, not just its inscribed ball);

then K = Y Q^-1. alpha is maximised (rho minimised) by bisection. Every solution is
checked numerically (closed-loop eigenvalues, each LMI's smallest eigenvalue, the peak
input on the ellipsoid) and rejected if a check fails, whatever the solver said.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from throwplan.errors import InputError, UntrackablePlanError, require

CHECK_TOL = 1e-7


@dataclass(frozen=True)
class JointDesign:
    """A verified design for one joint.

    Attributes:
        gain: K (2,), u = K [e1, e2].
        lyapunov: Q (2, 2), the invariant ellipsoid {x^T Q^-1 x <= 1}.
        rate: Guaranteed decay rate alpha (1/s, continuous) or contraction rho (discrete).
        u_max: The symmetric input bound used.
        kind: "continuous" or "discrete".
        period_s: Sampling period of the discrete design (0 for continuous).
        peak_input: max |K x| over the ellipsoid (<= u_max).
        lmi_min_eigenvalue: Smallest eigenvalue over the design's LMIs (>= -CHECK_TOL).
    """

    gain: np.ndarray
    lyapunov: np.ndarray
    rate: float
    u_max: float
    kind: str
    period_s: float
    peak_input: float
    lmi_min_eigenvalue: float

    @property
    def decay_rate_1_s(self) -> float | None:
        """The continuous design's guaranteed decay rate alpha, 1/s (None if discrete)."""
        return self.rate if self.kind == "continuous" else None

    @property
    def contraction_per_period(self) -> float | None:
        """The discrete design's guaranteed contraction rho < 1 per sampling period
        (None if continuous)."""
        return self.rate if self.kind == "discrete" else None


def symmetric_input_bound(v_max: float, a_min: float, a_max: float) -> float:
    """u_max of eq. (12) made symmetric: min(v_max - a_max, v_max + a_min)."""
    return min(v_max - a_max, v_max + a_min)


def _matrices(kind: str, period_s: float):
    if kind == "continuous":
        return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    return np.array([[1.0, period_s], [0.0, 1.0]]), np.array([[period_s**2 / 2], [period_s]])


class _Feasibility:
    """The LMI feasibility problem of one design, built once; the rate is a parameter, so
    each bisection step only re-solves (cvxpy's parametrised problems skip re-compiling)."""

    def __init__(self, kind, a, b, u_max, corners):
        cp = require("cvxpy", "control", "the LMI tracking design")
        self.cp = cp
        self.q = cp.Variable((2, 2), symmetric=True)
        self.y = cp.Variable((1, 2))
        self.rate = cp.Parameter(nonneg=True)
        q, y = self.q, self.y
        # A hair inside the bounds, so that solver tolerance cannot push the verified
        # peak input or a box corner over them.
        inner = u_max * (1.0 - 1e-5)
        constraints = [q >> 1e-9 * np.eye(2),
                       cp.bmat([[np.array([[inner**2]]), y], [y.T, q]]) >> 0]
        for c in corners:
            c = c.reshape(2, 1)
            constraints.append(cp.bmat([[np.eye(1) * (1.0 - 1e-5), c.T], [c, q]]) >> 0)
        if kind == "continuous":
            m = a @ q + q @ a.T + b @ y + y.T @ b.T + 2 * self.rate * q
            constraints.append((m + m.T) / 2 << 0)
        else:
            closed = a @ q + b @ y
            constraints.append(cp.bmat([[self.rate * q, closed.T], [closed, q]]) >> 0)
        self.kind = kind
        self.problem = cp.Problem(cp.Minimize(0), constraints)

    def solve(self, rate):
        cp = self.cp
        # The discrete LMI is linear in rho^2, the parameter there.
        self.rate.value = rate if self.kind == "continuous" else rate**2
        try:
            with warnings.catch_warnings():
                # "Inaccurate" solutions are accepted only if _verify passes them.
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return None
        if self.problem.status not in ("optimal", "optimal_inaccurate"):
            return None
        return np.array(self.q.value), np.array(self.y.value)


def _verify(kind, a, b, u_max, corners, rate, q, y):
    """Numerical checks of a candidate (Q, Y); returns (K, peak, min eigenvalue) or None."""
    q = (q + q.T) / 2
    if np.linalg.eigvalsh(q)[0] <= 0:
        return None
    q_inv = np.linalg.inv(q)
    k = y @ q_inv
    closed = a + b @ k
    eig = np.linalg.eigvals(closed)
    if kind == "continuous":
        stable = np.all(eig.real <= -rate * (1 - 1e-5)) and np.all(eig.real < 0)
    else:
        stable = np.all(np.abs(eig) <= rate * (1 + 1e-5)) and np.all(np.abs(eig) < 1)
    if any(c @ q_inv @ c > 1.0 for c in corners):
        return None
    lmis = [np.block([[np.array([[u_max**2]]), y], [y.T, q]])]
    lmis += [np.block([[np.eye(1), c.reshape(1, 2)], [c.reshape(2, 1), q]]) for c in corners]
    if kind == "continuous":
        m = a @ q + q @ a.T + b @ y + y.T @ b.T + 2 * rate * q
        lmis.append(-(m + m.T) / 2)
    else:
        cl = a @ q + b @ y
        lmis.append(np.block([[rate**2 * q, cl.T], [cl, q]]))
    smallest = min(np.linalg.eigvalsh((m + m.T) / 2)[0] for m in lmis)
    peak = float(np.sqrt(k @ q @ k.T)[0, 0])
    scale = max(1.0, u_max**2)
    if not stable or smallest < -CHECK_TOL * scale or peak > u_max:
        return None
    return k[0], peak, float(smallest)


def design_joint(u_max: float, e1_max: float, e2_max: float, kind: str = "continuous",
                 period_s: float = 0.017, iterations: int = 16) -> JointDesign:
    """The fastest verified constrained state feedback for one joint.

    Args:
        u_max: Symmetric bound on u (rad/s^2), > 0.
        e1_max, e2_max: Initial-error box |e1| <= E1 (rad), |e2| <= E2 (rad/s), > 0.
        kind: "continuous" or "discrete".
        period_s: Sampling period for the discrete design (the CAN cycle, 17 ms).
        iterations: Bisection steps on the decay rate (16 give it to 2e-5 of the range).

    Raises:
        UntrackablePlanError: when u_max <= 0.
        InputError: for bad arguments, or when no design exists for the box and bound.
    """
    if not (math.isfinite(u_max)):
        raise InputError(f"u_max = {u_max}; it must be finite")
    if u_max <= 0.0:
        raise UntrackablePlanError(
            f"the symmetric input bound is {u_max:.4g} rad/s^2 <= 0: the plan's own "
            "accelerations use all of eq. (11)'s range, no feedback is left to track it")
    for name, value in (("e1_max", e1_max), ("e2_max", e2_max)):
        if not (math.isfinite(value) and value > 0.0):
            raise InputError(f"{name} = {value}; it must be a finite number > 0")
    if kind not in ("continuous", "discrete"):
        raise InputError(f"kind = {kind!r}; allowed: 'continuous', 'discrete'")
    if kind == "discrete" and not (math.isfinite(period_s) and period_s > 0):
        raise InputError(f"period_s = {period_s}; it must be a finite number > 0")
    a, b = _matrices(kind, period_s)
    corners = [np.array([s1 * e1_max, s2 * e2_max]) for s1 in (-1, 1) for s2 in (-1, 1)]
    # Bisection: continuous maximises alpha in [0, hi]; discrete minimises rho in [lo, 1].
    if kind == "continuous":
        good, bad = 0.0, 2.0 * math.sqrt(u_max / e1_max) + u_max / e2_max + 1.0
    else:
        good, bad = 1.0, 0.0
    feasibility = _Feasibility(kind, a, b, u_max, corners)
    best = None
    for _ in range(iterations):
        rate = (good + bad) / 2
        solution = feasibility.solve(rate)
        checked = _verify(kind, a, b, u_max, corners, rate, *solution) if solution else None
        if checked is not None:
            good, best = rate, (solution, checked, rate)
        else:
            bad = rate
    if best is None:
        solution = feasibility.solve(good)
        checked = _verify(kind, a, b, u_max, corners, good, *solution) if solution else None
        if checked is None:
            raise InputError(
                f"no {kind} design keeps |u| <= {u_max:.4g} from the initial-error box "
                f"|e1| <= {e1_max}, |e2| <= {e2_max}: shrink the box or loosen the bound")
        best = (solution, checked, good)
    (q, _), (k, peak, smallest), rate = best
    return JointDesign(gain=k, lyapunov=(q + q.T) / 2, rate=rate, u_max=u_max, kind=kind,
                       period_s=period_s if kind == "discrete" else 0.0, peak_input=peak,
                       lmi_min_eigenvalue=smallest)
