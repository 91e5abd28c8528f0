"""Closest points between two oriented boxes, or a sphere and a box: what a viewer draws as
the segment of a closest approach.

The sweep (:mod:`throwplan.collision.model`) only needs a lower bound on the distance; the
segment needs the points. Between convex boxes the distance is a convex problem with box
bounds: with each box as centre c, rotation R and half extents e, the points are
c_a + R_a u and c_b + R_b w with |u| <= e_a, |w| <= e_b, and

    minimise || R_a u - R_b w - (c_b - c_a) ||^2

is a bounded linear least-squares problem, which SciPy's ``lsq_linear`` solves to its
optimum (the problem is convex, so the optimum is the distance). A sphere against a box
is the box's point nearest the centre: the centre clamped to the box in the box's frame.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import lsq_linear

from throwplan._arrays import as_point
from throwplan.errors import InputError

LSQ_TOLERANCE = 1e-12
"""``lsq_linear``'s tolerance: the distance is exact to far below a millimetre's display."""


class OrientedBox(NamedTuple):
    """A box in the world: centre (3,) m, rotation (3, 3) (columns: the box's axes) and
    half extents (3,) m."""

    centre_m: np.ndarray
    rotation: np.ndarray
    half_extents_m: np.ndarray


class ClosestPoints(NamedTuple):
    """The two closest points (one on each shape) and their distance (0 where they touch
    or overlap: then the points are one common point)."""

    first_m: np.ndarray
    second_m: np.ndarray
    distance_m: float


def oriented_box(pose_matrix, half_extents_m) -> OrientedBox:
    """An :class:`OrientedBox` from a 4x4 world pose and its half extents."""
    pose = np.asarray(pose_matrix, dtype=float)
    half = np.asarray(half_extents_m, dtype=float)
    if pose.shape != (4, 4) or half.shape != (3,) or not (np.all(np.isfinite(pose))
                                                           and np.all(half > 0.0)):
        raise InputError("an oriented box needs a finite 4x4 pose and three half extents > 0",
                         field="half_extents_m", value=half.tolist())
    return OrientedBox(pose[:3, 3].copy(), pose[:3, :3].copy(), half)


def box_box_closest_points(first: OrientedBox, second: OrientedBox) -> ClosestPoints:
    """The closest points of two oriented boxes (see the module docstring)."""
    matrix = np.hstack([first.rotation, -second.rotation])
    rhs = second.centre_m - first.centre_m
    bound = np.concatenate([first.half_extents_m, second.half_extents_m])
    solution = lsq_linear(matrix, rhs, bounds=(-bound, bound), method="bvls",
                          tol=LSQ_TOLERANCE)
    p = first.centre_m + first.rotation @ solution.x[:3]
    q = second.centre_m + second.rotation @ solution.x[3:]
    return ClosestPoints(p, q, float(np.linalg.norm(p - q)))


def sphere_box_closest_points(centre_m, radius_m: float, box: OrientedBox) -> ClosestPoints:
    """The closest points of a sphere (``first``: on its surface) and an oriented box."""
    centre = as_point(centre_m, "centre_m")
    if not (math.isfinite(radius_m) and radius_m > 0.0):
        raise InputError(f"radius_m = {radius_m}; it must be a finite number > 0",
                         field="radius_m", value=radius_m)
    local = box.rotation.T @ (centre - box.centre_m)
    on_box = box.centre_m + box.rotation @ np.clip(local, -box.half_extents_m,
                                                  box.half_extents_m)
    gap = centre - on_box
    centre_distance = float(np.linalg.norm(gap))
    if centre_distance <= radius_m:
        return ClosestPoints(on_box, on_box, 0.0)
    on_sphere = centre - gap * (radius_m / centre_distance)
    return ClosestPoints(on_sphere, on_box, centre_distance - radius_m)
