"""The vectorisable atan2 and sincos against numpy (libm) at 10^6 random arguments and the
edge cases."""

import numba as nb
import numpy as np
import pytest

from throwplan.kinematics._vecmath import (
    atan2_batch,
    mat3_inverse,
    mat3_product,
    mat3_vector,
    sincos_select,
)

MAX_ULP = 4.0


@nb.njit(error_model="numpy")
def sincos_batch(x, sin_out, cos_out):
    for k in range(x.shape[0]):
        sin_out[k], cos_out[k] = sincos_select(x[k])


def _ulp_error(y, x):
    out = np.empty_like(y)
    atan2_batch(y, x, out)
    ref = np.arctan2(y, x)
    return np.abs(out - ref) / np.spacing(np.abs(ref)), out, ref


def test_million_random_pairs_within_4_ulp():
    rng = np.random.default_rng(40)
    n = 1_000_000
    # Magnitudes over many decades, and pairs of nearly equal magnitude (the fold at 1).
    scale = 10.0 ** rng.uniform(-8, 8, size=(2, n))
    y, x = rng.normal(size=(2, n)) * scale
    near = rng.normal(size=n)
    y = np.concatenate([y, near * (1 + 1e-9 * rng.normal(size=n))])
    x = np.concatenate([x, near * rng.choice([-1.0, 1.0], size=n)])
    ulp, _, _ = _ulp_error(y, x)
    assert ulp.max() <= MAX_ULP


@pytest.mark.parametrize(
    ("y", "x"),
    [(0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 0.0), (-0.0, 0.0),
     (0.0, -0.0), (-0.0, -0.0), (1.0, 1.0), (-1.0, -1.0), (1e-300, 1.0), (1.0, 1e-300),
     (1e300, -1e-300), (np.tan(np.pi / 8), 1.0)],
)
def test_axes_signed_zeros_and_fold_points(y, x):
    ulp, out, ref = _ulp_error(np.array([y]), np.array([x]))
    assert np.signbit(out[0]) == np.signbit(ref[0])
    assert out[0] == ref[0] or ulp[0] <= MAX_ULP


def test_sincos_within_2e16_of_numpy_at_a_million_angles():
    rng = np.random.default_rng(41)
    # Joint-angle magnitudes, a wide range, and points next to multiples of pi/4 (the
    # quadrant and polynomial-interval edges).
    edges = np.pi / 4 * rng.integers(-400, 400, size=300_000)
    x = np.concatenate([rng.uniform(-10, 10, 400_000), rng.uniform(-100, 100, 300_000),
                        edges + 1e-12 * rng.normal(size=edges.size)])
    sin_x, cos_x = np.empty_like(x), np.empty_like(x)
    sincos_batch(x, sin_x, cos_x)
    assert np.abs(sin_x - np.sin(x)).max() <= 2.3e-16
    assert np.abs(cos_x - np.cos(x)).max() <= 2.3e-16


@pytest.mark.parametrize("x", [0.0, -0.0, np.pi / 2, -np.pi / 2, np.pi, 3 * np.pi / 4, 1e-300])
def test_sincos_special_angles(x):
    sin_x, cos_x = np.empty(1), np.empty(1)
    sincos_batch(np.array([x]), sin_x, cos_x)
    assert abs(sin_x[0] - np.sin(x)) <= 2.3e-16 and abs(cos_x[0] - np.cos(x)) <= 2.3e-16


@nb.njit(error_model="numpy")
def _mat3_batch(x, y, v, inverse, ratio, product, vector):
    for n in range(x.shape[0]):
        tx = (x[n, 0], x[n, 1], x[n, 2], x[n, 3], x[n, 4], x[n, 5], x[n, 6], x[n, 7], x[n, 8])
        ty = (y[n, 0], y[n, 1], y[n, 2], y[n, 3], y[n, 4], y[n, 5], y[n, 6], y[n, 7], y[n, 8])
        inv, _, ratio[n] = mat3_inverse(tx)
        prod = mat3_product(tx, ty)
        vec = mat3_vector(tx, (v[n, 0], v[n, 1], v[n, 2]))
        for k in range(9):
            inverse[n, k] = inv[k]
            product[n, k] = prod[k]
        for k in range(3):
            vector[n, k] = vec[k]


def test_3x3_tuple_algebra_matches_numpy():
    rng = np.random.default_rng(44)
    n = 20_000
    x, y = rng.normal(size=(2, n, 9))
    v = rng.normal(size=(n, 3))
    inverse, product = np.empty((n, 9)), np.empty((n, 9))
    ratio, vector = np.empty(n), np.empty((n, 3))
    _mat3_batch(x, y, v, inverse, ratio, product, vector)
    xm, ym = x.reshape(n, 3, 3), y.reshape(n, 3, 3)
    np.testing.assert_allclose(product, (xm @ ym).reshape(n, 9), atol=1e-13)
    np.testing.assert_allclose(vector, (xm @ v[:, :, None])[..., 0], atol=1e-13)
    cond = np.linalg.cond(xm)
    ok = cond < 1e4
    np.testing.assert_allclose(inverse[ok], np.linalg.inv(xm[ok]).reshape(-1, 9),
                               rtol=0, atol=1e-11 * np.abs(np.linalg.inv(xm[ok])).max())
    # The Hadamard ratio |det| / product of column norms, in [0, 1].
    expected = np.abs(np.linalg.det(xm)) / np.prod(np.linalg.norm(xm, axis=1), axis=1)
    np.testing.assert_allclose(ratio, expected, rtol=1e-12, atol=1e-15)
    assert np.all((ratio >= 0) & (ratio <= 1 + 1e-15))
    _, _, singular = mat3_inverse((1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0))
    assert singular == 0.0
