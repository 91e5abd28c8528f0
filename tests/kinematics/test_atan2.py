"""The vectorisable atan2 against numpy's (libm's) at 10^6 random pairs and the edge cases."""

import numpy as np
import pytest

from throwplan.kinematics._atan2 import atan2_batch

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
