"""Branch-free math that the compiler can vectorise, for the batched kernels: atan2 and
sincos (with their passes over lane-block rows, :mod:`throwplan._lanes`, among them the
joint angles' trigonometry that the Jacobian and RNEA lanes start from) and 3x3 matrix
algebra on tuples, which a lane loop keeps in registers.

libm's atan2, sin and cos are calls LLVM cannot vectorise (numba's llvmlite has no SVML),
and the IK and the whole-motion current check make many of them. These are straight-line
arithmetic with selects, so a loop over arrays of them compiles to SIMD code
(``bench/bench_kinematics.py`` prints the atan2 pass against a compiled loop of libm calls
and against numpy's). ``tests/kinematics/test_vecmath.py`` checks both against numpy at
10^6 random arguments and at the edge cases.

atan2, within 4 ulp of ``np.arctan2``: reduce to t = min(|y|, |x|) / max(|y|, |x|) in
[0, 1], then to |u| <= tan(pi/8) with atan(t) = pi/4 + atan((t - 1) / (t + 1)),
evaluate atan(u) = u + u z P(z), z = u^2, and undo the reductions (pi/2 - a when
|y| > |x|, pi - a when x < 0, the sign of y).
P is the degree-10 Chebyshev least-squares fit of (atan(u) - u) / (u z) on
z in [0, tan(pi/8)^2], made from its Taylor series (-1)^(k+1) z^k / (2k + 3); its error
there is below 3e-17 in atan(u), a half ulp.

sin and cos, within 2e-16 absolute of ``np.sin`` / ``np.cos`` for |x| < 100: reduce by
the nearest multiple k of pi/2 in three parts (Cody-Waite: the first two parts of pi/2
have 33 significant bits, so k times them is exact for |k| < 2^20), evaluate
sin(r) = r + r z S(z) and cos(r) = 1 - z/2 + z^2 C(z) on |r| <= pi/4, and pick by k mod 4.
S and C are the degree-6 least-squares fits (at 400 Chebyshev nodes, in 50-digit
arithmetic) of their Taylor series; their error on [0, (pi/4)^2] is below 1e-19.
"""

from __future__ import annotations

import math

import numba as nb

from throwplan._lanes import LANES

_TAN_PI_8 = math.tan(math.pi / 8.0)
# Polynomial coefficients, highest degree first (the order Horner's rule takes them).
_ATAN_P = (-0.019297228256576454, 0.03933537879503627, -0.05089257088732503,
           0.058589247167503626, -0.0666460728334985, 0.07692190546448699,
           -0.09090904923590765, 0.11111111024662089, -0.1428571428479976,
           0.19999999999996318, -0.3333333333333334)

_PIO2_1 = 1.5707963267341256  # pi/2 = _PIO2_1 + _PIO2_2 + _PIO2_3 to 1e-37
_PIO2_2 = 6.077100506303966e-11
_PIO2_3 = 2.0222662487959506e-21
_SIN_S = (-7.586699059819358e-13, 1.6058531654927026e-10, -2.5052106232697e-08,
          2.7557319219339963e-06, -0.00019841269841265065, 0.008333333333333331,
          -0.16666666666666666)
_COS_C = (4.745872873683365e-14, -1.1470460905591153e-11, 2.087675579120521e-09,
          -2.755731922140322e-07, 2.480158730158465e-05, -0.0013888888888888887,
          0.041666666666666664)


@nb.njit(cache=True, inline="always")
def _horner(z, coefficients):
    """The polynomial with ``coefficients`` (highest degree first) at z."""
    p = coefficients[0]
    for coefficient in coefficients[1:]:
        p = p * z + coefficient
    return p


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
    angle = u + u * z * _horner(z, _ATAN_P)
    angle = angle + math.pi / 4.0 if folded else angle
    angle = math.pi / 2.0 - angle if steep else angle
    angle = math.pi - angle if math.copysign(1.0, x) < 0.0 else angle
    return math.copysign(angle, y)


@nb.njit(cache=True, error_model="numpy")
def atan2_batch(y, x, out):
    """out[k] = atan2(y[k], x[k]) for 1-D arrays of one length; the loop vectorises."""
    for k in range(y.shape[0]):
        out[k] = atan2_select(y[k], x[k])


@nb.njit(cache=True, inline="always", error_model="numpy")
def sincos_select(x):
    """(sin x, cos x) from straight-line code; accurate for |x| < 100 (see the module)."""
    k = math.floor(x * (2.0 / math.pi) + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * z * _horner(z, _SIN_S)
    c = (1.0 - 0.5 * z) + z * z * _horner(z, _COS_C)
    quadrant = k - 4.0 * math.floor(k * 0.25)
    odd = quadrant == 1.0 or quadrant == 3.0
    sin_x = c if odd else s
    cos_x = s if odd else c
    sin_x = -sin_x if quadrant >= 2.0 else sin_x
    cos_x = -cos_x if quadrant == 1.0 or quadrant == 2.0 else cos_x
    return sin_x, cos_x


@nb.njit(cache=True, inline="always", error_model="numpy")
def sincos(x):
    """(sin x, cos x) for any finite x: :func:`sincos_select` where it is accurate
    (|x| < 100), libm beyond."""
    if abs(x) < 100.0:
        return sincos_select(x)
    return math.sin(x), math.cos(x)


@nb.njit(cache=True, inline="always", error_model="numpy")
def sincos_lanes(block, angle_row, sin_row, cos_row, n_rows):
    """Sines and cosines of ``n_rows`` rows of a lane block (:mod:`throwplan._lanes`),
    row by row: the rows from ``angle_row`` into those from ``sin_row`` and ``cos_row``."""
    for r in range(n_rows):
        src, dst_s, dst_c = (angle_row + r) * LANES, (sin_row + r) * LANES, (cos_row + r) * LANES
        for lane in range(LANES):
            block[dst_s + lane], block[dst_c + lane] = sincos_select(block[src + lane])


@nb.njit(cache=True, inline="always", error_model="numpy")
def joint_trig_lanes(block, q, first, used, offset, angle_row, sin_row, cos_row):
    """theta_j = q_j + offset_j of configurations q[first:first + used] (N, n), one per lane,
    into the n rows from ``angle_row`` of a lane block, and their sines and cosines
    (:func:`sincos_lanes`)."""
    n = q.shape[1]
    for lane in range(used):
        for j in range(n):
            block[(angle_row + j) * LANES + lane] = q[first + lane, j] + offset[j]
    sincos_lanes(block, angle_row, sin_row, cos_row, n)


@nb.njit(cache=True, inline="always")
def rx_rz(ca, sa, ct, st):
    """Rx(alpha) @ Rz(theta) as a row-major 9-tuple, from the cosines and sines."""
    return (ct, -st, 0.0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca)


@nb.njit(cache=True, inline="always")
def mat3_transpose_product(x, y):
    """x^T y of row-major 3x3 tuples."""
    return (x[0] * y[0] + x[3] * y[3] + x[6] * y[6], x[0] * y[1] + x[3] * y[4] + x[6] * y[7],
            x[0] * y[2] + x[3] * y[5] + x[6] * y[8], x[1] * y[0] + x[4] * y[3] + x[7] * y[6],
            x[1] * y[1] + x[4] * y[4] + x[7] * y[7], x[1] * y[2] + x[4] * y[5] + x[7] * y[8],
            x[2] * y[0] + x[5] * y[3] + x[8] * y[6], x[2] * y[1] + x[5] * y[4] + x[8] * y[7],
            x[2] * y[2] + x[5] * y[5] + x[8] * y[8])


@nb.njit(cache=True, inline="always")
def mat3_product(x, y):
    """x @ y for 3x3 matrices given as row-major 9-tuples (values, not arrays, so that a
    lane loop keeps them in registers)."""
    return (x[0] * y[0] + x[1] * y[3] + x[2] * y[6], x[0] * y[1] + x[1] * y[4] + x[2] * y[7],
            x[0] * y[2] + x[1] * y[5] + x[2] * y[8],
            x[3] * y[0] + x[4] * y[3] + x[5] * y[6], x[3] * y[1] + x[4] * y[4] + x[5] * y[7],
            x[3] * y[2] + x[4] * y[5] + x[5] * y[8],
            x[6] * y[0] + x[7] * y[3] + x[8] * y[6], x[6] * y[1] + x[7] * y[4] + x[8] * y[7],
            x[6] * y[2] + x[7] * y[5] + x[8] * y[8])


@nb.njit(cache=True, inline="always")
def mat3_vector(x, v):
    """x @ v for a row-major 9-tuple x and a 3-tuple v."""
    return (x[0] * v[0] + x[1] * v[1] + x[2] * v[2], x[3] * v[0] + x[4] * v[1] + x[5] * v[2],
            x[6] * v[0] + x[7] * v[1] + x[8] * v[2])


@nb.njit(cache=True, inline="always", error_model="numpy")
def mat3_inverse(x):
    """(x^-1, det x, Hadamard ratio) for a row-major 9-tuple x, by the adjugate.

    The Hadamard ratio |det x| / (|x_0| |x_1| |x_2|) over the columns lies in [0, 1]: 1 for
    orthogonal columns, 0 for singular x. A caller trusts the adjugate inverse only where it
    is not small (its relative error grows like 1 / ratio). Singular x gives inf or nan
    entries and ratio 0 or nan, without raising.
    """
    c00 = x[4] * x[8] - x[5] * x[7]
    c01 = x[5] * x[6] - x[3] * x[8]
    c02 = x[3] * x[7] - x[4] * x[6]
    det = x[0] * c00 + x[1] * c01 + x[2] * c02
    inv = 1.0 / det
    inverse = (c00 * inv, (x[2] * x[7] - x[1] * x[8]) * inv, (x[1] * x[5] - x[2] * x[4]) * inv,
               c01 * inv, (x[0] * x[8] - x[2] * x[6]) * inv, (x[2] * x[3] - x[0] * x[5]) * inv,
               c02 * inv, (x[1] * x[6] - x[0] * x[7]) * inv, (x[0] * x[4] - x[1] * x[3]) * inv)
    columns = math.sqrt((x[0] * x[0] + x[3] * x[3] + x[6] * x[6])
                        * (x[1] * x[1] + x[4] * x[4] + x[7] * x[7])
                        * (x[2] * x[2] + x[5] * x[5] + x[8] * x[8]))
    return inverse, det, abs(det) / columns


@nb.njit(cache=True, inline="always", error_model="numpy")
def atan2_lanes(block, sin_row, cos_row, angle_row, n_rows):
    """atan2 of ``n_rows`` (sine, cosine) row pairs of a lane block (:mod:`throwplan._lanes`)
    into the rows from ``angle_row``."""
    for r in range(n_rows):
        src_s, src_c, dst = (sin_row + r) * LANES, (cos_row + r) * LANES, (angle_row + r) * LANES
        for lane in range(LANES):
            block[dst + lane] = atan2_select(block[src_s + lane], block[src_c + lane])
