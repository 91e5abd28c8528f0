"""LMI designs: every LMI holds, the loop is stable, inputs stay bounded from the box."""

import numpy as np
import pytest
from scipy.linalg import expm

from throwplan.control import UntrackablePlanError, design_joint, symmetric_input_bound
from throwplan.errors import InputError

CASES = [(10.4, 0.05, 0.1), (2.0, 0.02, 0.2), (16.6, 0.1, 0.5), (0.5, 0.01, 0.05)]


def _corners(e1, e2):
    return [np.array([s1 * e1, s2 * e2]) for s1 in (-1, 1) for s2 in (-1, 1)]


@pytest.mark.parametrize("kind", ["continuous", "discrete"])
@pytest.mark.parametrize(("u_max", "e1", "e2"), CASES)
def test_design_is_verified_and_bounded(kind, u_max, e1, e2):
    design = design_joint(u_max, e1, e2, kind=kind)
    k, q = design.gain, design.lyapunov
    assert np.linalg.eigvalsh(q)[0] > 0
    q_inv = np.linalg.inv(q)
    for c in _corners(e1, e2):
        assert c @ q_inv @ c <= 1  # the whole box, corners included
    assert np.sqrt(k @ q @ k) <= u_max
    if kind == "continuous":
        a = np.array([[0, 1.0], [0, 0]]) + np.array([[0], [1.0]]) @ k[None]
        assert np.all(np.linalg.eigvals(a).real <= -design.rate * (1 - 1e-5))
        lyapunov = a @ q + q @ a.T + 2 * design.rate * q
        assert np.linalg.eigvalsh((lyapunov + lyapunov.T) / 2)[-1] <= 1e-7 * max(1, u_max**2)
        times = np.linspace(0, 10 / max(design.rate, 0.1), 4000)
        for c in _corners(e1, e2):
            trajectory = np.array([expm(a * t) @ c for t in times])
            assert np.max(np.abs(trajectory @ k)) <= u_max
    else:
        t = 0.017
        a = np.array([[1, t], [0, 1.0]]) + np.array([[t * t / 2], [t]]) @ k[None]
        assert np.max(np.abs(np.linalg.eigvals(a))) <= design.rate * (1 + 1e-5) < 1
        for c in _corners(e1, e2):
            x = c.copy()
            for _ in range(2000):
                assert abs(k @ x) <= u_max
                x = a @ x


def test_symmetric_bound_and_untrackable_plan():
    assert symmetric_input_bound(10.4, -3.0, 7.0) == pytest.approx(3.4)
    bound = symmetric_input_bound(10.4, -10.5, 2.0)
    with pytest.raises(UntrackablePlanError, match="no feedback is left"):
        design_joint(bound, 0.05, 0.1)


def test_bad_arguments():
    with pytest.raises(InputError, match="e1_max"):
        design_joint(5.0, 0.0, 0.1)
    with pytest.raises(InputError, match="kind"):
        design_joint(5.0, 0.1, 0.1, kind="hybrid")
