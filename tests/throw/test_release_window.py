"""The release window's margins against an independent computation (the ball's state
from the sampled spline, forward kinematics and the ball Jacobian of the kinematics
module, the landing of the flight module), and the bound's cover of the window."""

import numpy as np
import pytest

import throwplan as tp
from throwplan.errors import InputError
from throwplan.kinematics import ball_pose_and_jacobian
from throwplan.throw.flight import landing_points
from throwplan.throw.release_window import ReleaseWindow, window_landing_errors

WINDOW = ReleaseWindow(jitter_s=0.005, tolerance_m=0.005)
MARGIN_TOL = 1e-9


def _displacement(robot, spline, target, gravity, delta):
    """D(delta), independently: the state at h_a + delta through FK and J(q) qd."""
    t = np.array([float(spline.accel_duration_s[0]) + delta])
    q, qd, _, _ = spline.sample(t)
    pose, jacobian = ball_pose_and_jacobian(robot, q[0])
    v0 = jacobian[:, :3] @ qd[0, 0]
    return landing_points(pose[:, :3, 3], v0, target, None, gravity)[0] - target


@pytest.fixture(scope="module")
def cases():
    """200 evaluated release vectors of 20 seeded targets: optima and perturbed ones."""
    robot = tp.load_robot("powercube6")
    rng = np.random.default_rng(5)
    out = []
    while len(out) < 200:
        target = rng.uniform([0.6, -1.2, -1.0], [1.6, 1.2, 0.0])
        plan = tp.plan_throw(robot, target, options=tp.PlannerOptions(check_collisions=False))
        if not plan.found:
            continue
        problem = tp.ThrowProblem(robot, target, window=WINDOW)
        h = np.asarray(plan.h) + rng.normal(0.0, 0.01, size=(10, 8)) * [1, 1, 0.1, 1, 1, 0.1,
                                                                         0.1, 0.05]
        h[0] = np.asarray(plan.h)
        evaluation = problem.evaluate(h, plan.release.ik_candidate)
        for k in np.flatnonzero(evaluation.status == 0):
            out.append((robot, problem, evaluation.take(int(k))))
    return out


def test_window_margins_equal_the_bound_computed_independently(cases):
    worst = 0.0
    for robot, problem, evaluation in cases:
        spline = evaluation.spline()
        margins = evaluation.margins["release_window"][0]
        for column, sign in ((0, 1.0), (1, -1.0)):
            d1 = _displacement(robot, spline, problem.target_m, problem.gravity_m_s2,
                               sign * WINDOW.jitter_s / 2)
            d2 = _displacement(robot, spline, problem.target_m, problem.gravity_m_s2,
                               sign * WINDOW.jitter_s)
            # The quadratic through 0, D1, D2, its norm maximised on a fine grid.
            s = np.linspace(0.0, 1.0, 20001)[:, None]
            model = (4 * d1 - d2) * s + (2 * d2 - 4 * d1) * s**2
            bound = np.linalg.norm(model, axis=1).max()
            expected = (WINDOW.tolerance_m - bound) / (WINDOW.tolerance_m + bound)
            worst = max(worst, abs(margins[column] - expected))
    assert worst < MARGIN_TOL


def test_the_model_maximum_matches_the_dense_worst_error(cases):
    """The quadratic model's maximum is the dense worst error up to the cubic term
    (measured on the 200 cases: within 0.3 um)."""
    slack = 0.0
    for robot, problem, evaluation in cases:
        spline = evaluation.spline()
        offsets, errors = window_landing_errors(robot, spline, problem.target_m,
                                                problem.gravity_m_s2, WINDOW.jitter_s)
        margins = evaluation.margins["release_window"][0]
        bounds = WINDOW.tolerance_m * (1.0 - margins) / (1.0 + margins)
        late, early = errors[offsets >= 0].max(), errors[offsets <= 0].max()
        slack = max(slack, abs(bounds[0] - late), abs(bounds[1] - early))
    assert slack < 1e-6


def test_without_a_window_u_has_no_window_columns_and_is_unchanged():
    robot = tp.load_robot("powercube6")
    h = np.array([0.49, -0.47, 0.86, 0.58, -1.1, 0.59, 0.92, 0.39])
    plain = tp.ThrowProblem(robot, [1.0, 1.0, -1.0]).evaluate(h)
    windowed = tp.ThrowProblem(robot, [1.0, 1.0, -1.0], window=WINDOW).evaluate(h)
    assert "release_window" not in plain.margins
    np.testing.assert_array_equal(windowed.constraints[:, :-2], plain.constraints)
    assert windowed.constraints.shape[1] == plain.constraints.shape[1] + 2


@pytest.mark.parametrize("field,value", [("jitter_s", 0.0), ("jitter_s", 0.2),
                                         ("tolerance_m", float("nan")), ("tolerance_m", -1.0)])
def test_bad_windows_are_refused_naming_the_field(field, value):
    kwargs = {"jitter_s": 0.005, "tolerance_m": 0.005, field: value}
    with pytest.raises(InputError, match=field) as error:
        ReleaseWindow(**kwargs)
    assert error.value.field == field


def test_a_window_with_a_drag_ball_is_refused():
    with pytest.raises(InputError, match="drag-free"):
        tp.ThrowProblem(tp.load_robot("powercube6"), [1.0, 1.0, -1.0], ball="tennis",
                        window=WINDOW)
