"""The vectorisable atan2 and sincos against numpy (libm) at 10^6 random arguments and the
edge cases."""

import numpy as np
import pytest

from throwplan.kinematics._vecmath import atan2_batch, sincos_batch

MAX_ULP = 4.0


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
