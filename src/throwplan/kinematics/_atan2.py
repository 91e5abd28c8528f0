"""A branch-free atan2 that the compiler can vectorise, for the IK's batched angle pass.

libm's atan2 is a call LLVM cannot vectorise (numba's llvmlite has no SVML), and it was a
third of the analytic IK's time. This one is straight-line arithmetic with selects, so a
loop over arrays of (sine, cosine) pairs compiles to SIMD code: about 2 ns per angle
against 20 ns (``bench/bench_kinematics.py`` prints both), within 4 ulp of ``np.arctan2``
(``tests/kinematics/test_atan2.py`` checks 10^6 random pairs and the signed-zero and axis
cases).

Method: reduce to t = min(|y|, |x|) / max(|y|, |x|) in [0, 1], then to |u| <= tan(pi/8)
with atan(t) = pi/4 + atan((t - 1) / (t + 1)), evaluate atan(u) = u + u z P(z), z = u^2,
and undo the reductions (pi/2 - a when |y| > |x|, pi - a when x < 0, the sign of y).
P is the degree-10 Chebyshev least-squares fit of (atan(u) - u) / (u z) on
z in [0, tan(pi/8)^2], made from its Taylor series (-1)^(k+1) z^k / (2k + 3); its error
there is below 3e-17 in atan(u), a half ulp.
"""

from __future__ import annotations

import math

import numba as nb

_TAN_PI_8 = math.tan(math.pi / 8.0)
_P0 = -0.3333333333333334
_P1 = 0.19999999999996318
_P2 = -0.1428571428479976
_P3 = 0.11111111024662089
_P4 = -0.09090904923590765
_P5 = 0.07692190546448699
_P6 = -0.0666460728334985
_P7 = 0.058589247167503626
_P8 = -0.05089257088732503
_P9 = 0.03933537879503627
_P10 = -0.019297228256576454


@nb.njit(cache=True, inline="always", error_model="numpy")
def atan2_select(y, x):
    """atan2(y, x) in [-pi, pi] from straight-line code; (0, 0) gives +-0 like libm."""
    ax = abs(x)
    ay = abs(y)
    steep = ay > ax
    big = ay if steep else ax
    small = ax if steep else ay
    t = small / big if big > 0.0 else 0.0
    folded = t > _TAN_PI_8
    u = (t - 1.0) / (t + 1.0) if folded else t
    z = u * u
    p = _P10
    p = p * z + _P9
    p = p * z + _P8
    p = p * z + _P7
    p = p * z + _P6
    p = p * z + _P5
    p = p * z + _P4
    p = p * z + _P3
    p = p * z + _P2
    p = p * z + _P1
    p = p * z + _P0
    angle = u + u * z * p
    angle = angle + math.pi / 4.0 if folded else angle
    angle = math.pi / 2.0 - angle if steep else angle
    angle = math.pi - angle if math.copysign(1.0, x) < 0.0 else angle
    return math.copysign(angle, y)


@nb.njit(cache=True, error_model="numpy")
def atan2_batch(y, x, out):
    """out[k] = atan2(y[k], x[k]) for 1-D arrays of one length; the loop vectorises."""
    for k in range(y.shape[0]):
        out[k] = atan2_select(y[k], x[k])
