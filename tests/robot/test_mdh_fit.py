"""MDH frames fitted to axis lines: the fitted frames lie on the given axes, their rows
rebuild them exactly, and the RPY mapping is SciPy's rotation (the oracle)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from throwplan.robot.mdh_fit import fit_mdh_frames, mdh_row, pose_mapping, round_mdh_rows, rpy_deg


def _rx(alpha):
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rz(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _translation(x=0.0, z=0.0):
    matrix = np.eye(4)
    matrix[0, 3], matrix[2, 3] = x, z
    return matrix


def _row_matrix(row):
    return (_rx(math.radians(row["alpha_deg"])) @ _translation(x=row["a_m"])
            @ _rz(math.radians(row["theta_offset_deg"])) @ _translation(z=row["d_m"]))


def _random_chain(rng, n):
    """Axis lines (points, unit directions) of a random n-joint chain, some axes parallel
    and some meeting, and the tip's origin."""
    frame, points, axes = np.eye(4), [], []
    for _ in range(n):
        alpha = rng.choice([0.0, math.pi / 2, -math.pi / 2, rng.uniform(-3, 3)])
        a = rng.choice([0.0, rng.uniform(0.05, 0.6)])
        frame = frame @ _rx(alpha) @ _translation(x=a) @ _rz(rng.uniform(-3, 3)) \
            @ _translation(z=rng.uniform(-0.4, 0.4))
        points.append(frame[:3, 3] + rng.uniform(-0.5, 0.5) * frame[:3, 2])  # anywhere on it
        axes.append(frame[:3, 2].copy())
    return np.array(points), np.array(axes), frame[:3, 3] + rng.uniform(-0.2, 0.2, 3)


@pytest.mark.parametrize("n", [6, 7])
def test_fitted_frames_lie_on_the_axes_and_their_rows_rebuild_them_on_200_chains(n):
    rng = np.random.default_rng(40 + n)
    for _ in range(200):
        points, axes, tip = _random_chain(rng, n)
        frames = fit_mdh_frames(points, axes, tip)
        assert len(frames) == n + 1 and np.array_equal(frames[0], np.eye(4))
        for i in range(n):
            frame = frames[i + 1]
            np.testing.assert_allclose(frame[:3, 2], axes[i], atol=1e-12)
            off_axis = np.cross(frame[:3, 3] - points[i], axes[i])
            assert np.abs(off_axis).max() < 1e-9  # the origin is on axis i
            np.testing.assert_allclose(frame[:3, :3].T @ frame[:3, :3], np.eye(3), atol=1e-12)
            rebuilt = frames[i] @ _row_matrix(mdh_row(frames[i], frame))
            np.testing.assert_allclose(rebuilt, frame, atol=1e-9)
            assert mdh_row(frames[i], frame)["a_m"] >= -1e-12  # the common normal's sign


def test_rpy_and_pose_mapping_match_scipy_on_1000_rotations():
    rng = np.random.default_rng(7)
    for rotation in Rotation.random(1000, random_state=rng):
        matrix = np.eye(4)
        matrix[:3, :3] = rotation.as_matrix()
        matrix[:3, 3] = rng.uniform(-1, 1, 3)
        roll, pitch, yaw = rpy_deg(matrix[:3, :3])
        expected = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix()
        np.testing.assert_allclose(expected, matrix[:3, :3], atol=1e-12)
        mapping = pose_mapping(matrix)
        assert mapping["translation_m"] == [float(v) for v in matrix[:3, 3]]
        assert mapping["rpy_deg"] == [roll, pitch, yaw]


def test_rpy_at_gimbal_lock_puts_the_roll_into_the_yaw():
    rotation = Rotation.from_euler("ZYX", [30.0, 90.0, 0.0], degrees=True).as_matrix()
    roll, pitch, yaw = rpy_deg(rotation)
    assert roll == 0.0 and pitch == pytest.approx(90.0)
    np.testing.assert_allclose(
        Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix(), rotation,
        atol=1e-7)


def test_rounding_makes_near_ideal_values_ideal_and_leaves_the_others():
    # 2000 random rows: ideal values (0 m, multiples of 90 deg) nudged within the
    # tolerances become ideal again, and only those; values beyond them stay as fitted.
    rng = np.random.default_rng(11)
    length_m, angle_deg = 1e-5, 1e-3
    rows, ideal, near = [], [], []
    for _ in range(2000):
        row, target, nudged = {}, {}, set()
        for field, tol, ideal_of in (("alpha_deg", angle_deg, lambda: 90.0 * rng.integers(-2, 3)),
                                     ("theta_offset_deg", angle_deg,
                                      lambda: 90.0 * rng.integers(-2, 3)),
                                     ("a_m", length_m, lambda: 0.0), ("d_m", length_m, lambda: 0.0)):
            base = float(ideal_of())
            kind = rng.integers(3)
            if kind == 0:  # exactly ideal: unchanged, not reported
                row[field] = target[field] = base
            elif kind == 1:  # within the tolerance: made ideal
                row[field] = base + float(rng.uniform(-1, 1)) * tol * 0.999
                target[field] = base
                if row[field] != base:
                    nudged.add(field)
            else:  # beyond it (or a general value): kept
                row[field] = target[field] = base + float(rng.choice([-1, 1])) * float(
                    rng.uniform(1.01, 1e4)) * tol
        rows.append(row)
        ideal.append(target)
        near.append(nudged)
    out, changed = round_mdh_rows(rows, length_m, angle_deg)
    assert out == ideal
    assert rows is not out and all(r is not o for r, o in zip(rows, out))
    assert {(v.joint, v.field) for v in changed} == {
        (k + 1, f) for k, fields in enumerate(near) for f in fields}
    for value in changed:
        assert rows[value.joint - 1][value.field] == value.fitted
        assert out[value.joint - 1][value.field] == value.value
