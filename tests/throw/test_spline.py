"""The closed-form two-segment spline: boundary conditions, continuity, monotonicity."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from throwplan.throw import TwoSegmentSpline


def _random_spline(n, seed):
    rng = np.random.default_rng(seed)
    h_s = rng.uniform(0.2, 2.0, n)
    d_r = rng.uniform(0.04, 0.4, n)
    return TwoSegmentSpline(rng.uniform(-2, 2, (n, 6)), rng.uniform(-4, 4, (n, 6)),
                            h_s * (1 - d_r), h_s * d_r)


def _poly(coefficients, segment, t):
    """The paper's cubic of one segment at t; t (N, 1) or (N, K, 1)."""
    c = {k[0]: v for k, v in coefficients.items() if k.endswith(segment)}
    if np.ndim(t) == 3:
        c = {k: v[:, None, :] for k, v in c.items()}
    return (c["a"] * t**3 + c["b"] * t**2 + c["c"] * t + c["d"],
            3 * c["a"] * t**2 + 2 * c["b"] * t + c["c"], 6 * c["a"] * t + 2 * c["b"])


def test_paper_coefficients_satisfy_the_boundary_conditions():
    spline = _random_spline(500, 60)
    coefficients = spline.coefficients()
    ha = spline.accel_duration_s[:, None]
    hs = spline.duration_s[:, None]
    qa, qda, qdda = _poly(coefficients, "a", ha)
    qb, qdb, qddb = _poly(coefficients, "b", ha)
    _, qd0, _ = _poly(coefficients, "a", 0.0)
    _, qd_end, _ = _poly(coefficients, "b", hs)
    np.testing.assert_allclose(qa, spline.q_release_rad, atol=1e-12)
    np.testing.assert_allclose(qb, spline.q_release_rad, atol=1e-11)
    np.testing.assert_allclose(qda, spline.qd_release_rad_s, atol=1e-12)
    np.testing.assert_allclose(qdb, spline.qd_release_rad_s, atol=1e-11)
    np.testing.assert_allclose(qdda, 0.0, atol=1e-11)
    np.testing.assert_allclose(qddb, 0.0, atol=1e-10)
    np.testing.assert_allclose(qd0, 0.0, atol=1e-12)
    np.testing.assert_allclose(qd_end, 0.0, atol=1e-10)


def test_sample_matches_paper_polynomials():
    spline = _random_spline(50, 61)
    coefficients = spline.coefficients()
    t = np.linspace(0.0, 1.0, 101)[None, :] * spline.duration_s[:, None]
    q, qd, qdd, _ = spline.sample(t)
    on_a = t <= spline.accel_duration_s[:, None]
    for segment, mask in (("a", on_a), ("b", ~on_a)):
        ref = _poly(coefficients, segment, t[:, :, None])
        for got, want in zip((q, qd, qdd), ref):
            np.testing.assert_allclose(got[mask], want[mask], atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(q_r=st.floats(-3, 3), qd_r=st.floats(-5, 5), h_s=st.floats(0.2, 2.0),
       d_r=st.floats(0.04, 0.96))
def test_property_continuity_at_knot(q_r, qd_r, h_s, d_r):
    h_a, h_b = h_s * (1 - d_r), h_s * d_r
    spline = TwoSegmentSpline(np.full((1, 6), q_r), np.full((1, 6), qd_r),
                              np.array([h_a]), np.array([h_b]))
    eps = 1e-9 * h_s
    before = spline.sample(np.array([h_a - eps]))
    after = spline.sample(np.array([h_a + eps]))
    scale = 1 + abs(qd_r) / min(h_a, h_b) ** 2
    for b, a in zip(before[:3], after[:3]):
        np.testing.assert_allclose(b, a, atol=1e-6 * scale)
    at = spline.sample(np.array([0.0, h_a, h_s]))
    np.testing.assert_allclose(at[1][0, [0, 2]], 0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(at[0][0, 1], q_r, atol=1e-12)
    np.testing.assert_allclose(at[1][0, 1], qd_r, atol=1e-12)


def test_monotone_so_endpoints_bound_the_positions():
    spline = _random_spline(200, 62)
    t = np.linspace(0.0, 1.0, 4001)[None, :] * spline.duration_s[:, None]
    q, qd, qdd, jerk = spline.sample(t)
    sign = np.sign(spline.qd_release_rad_s)[:, None, :]
    assert np.all(qd * sign >= -1e-12)
    np.testing.assert_allclose(q.min(axis=1), np.minimum(spline.start_position_rad(),
                                                         spline.end_position_rad()), atol=1e-12)
    np.testing.assert_allclose(q.max(axis=1), np.maximum(spline.start_position_rad(),
                                                         spline.end_position_rad()), atol=1e-12)
    # |qd| peaks at release; |qdd| at the ends; jerk is constant per segment.
    np.testing.assert_allclose(np.abs(qd).max(axis=1), np.abs(spline.qd_release_rad_s), rtol=1e-6)
    ha, hb = spline.accel_duration_s[:, None], spline.decel_duration_s[:, None]
    peak_acc = 2 * np.abs(spline.qd_release_rad_s) / np.minimum(ha, hb)
    np.testing.assert_allclose(np.abs(qdd).max(axis=1), peak_acc, rtol=1e-9)
    peak_jerk = 2 * np.abs(spline.qd_release_rad_s) / np.minimum(ha, hb) ** 2
    np.testing.assert_allclose(np.abs(jerk).max(axis=1), peak_jerk, rtol=1e-12)


def test_squared_jerk_integral_against_quadrature():
    spline = _random_spline(100, 63)
    n = 20_001
    t = np.linspace(0.0, 1.0, n)[None, :] * spline.duration_s[:, None]
    _, _, _, jerk = spline.sample(t)
    dt = spline.duration_s / (n - 1)
    numeric = np.sum(jerk**2, axis=(1, 2)) * dt
    np.testing.assert_allclose(numeric, spline.squared_jerk_integral(), rtol=1e-3)
