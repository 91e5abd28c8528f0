"""Separating-axis tests for oriented boxes (Gottschalk, Lin & Manocha's OBBTree), compiled.

The test returns a signed separation rather than a yes/no answer: the largest, over the
15 candidate axes (3 face normals of each box and the 9 edge-edge cross products), of the
gap between the boxes' projections on the unit axis. It is

* > 0 exactly when the boxes are disjoint, and then a lower bound on their distance;
* <= 0 when they overlap (or touch), and then minus the penetration depth, since the
  minimum translation separating two convex polyhedra lies along one of these axes.

Cross-product axes of (nearly) parallel edges are degenerate: dividing by their tiny
length amplifies rounding into bogus gaps. They are skipped when the edges are within
``PARALLEL_TOL`` rad of parallel; the face axes then decide, and can only err towards
"overlap", by at most PARALLEL_TOL times the boxes' size (about 1e-6 m here).
"""

from __future__ import annotations

import numba as nb
import numpy as np

PARALLEL_TOL = 1e-6


@nb.njit(cache=True, inline="always")
def obb_separation(ca, ra, ea, cb, rb, eb):
    """Signed separation of box A (centre ca (3,), rotation ra (3, 3) with the box axes as
    columns, half extents ea (3,)) and box B."""
    # R = A^T B and t = A^T (cb - ca): B and the centre offset in A's frame.
    r = np.empty((3, 3))
    ar = np.empty((3, 3))
    t = np.empty(3)
    d0, d1, d2 = cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]
    for i in range(3):
        t[i] = ra[0, i] * d0 + ra[1, i] * d1 + ra[2, i] * d2
        for j in range(3):
            r[i, j] = ra[0, i] * rb[0, j] + ra[1, i] * rb[1, j] + ra[2, i] * rb[2, j]
            ar[i, j] = abs(r[i, j])
    best = -np.inf
    for i in range(3):  # A's face normals
        extent = ea[i] + eb[0] * ar[i, 0] + eb[1] * ar[i, 1] + eb[2] * ar[i, 2]
        best = max(best, abs(t[i]) - extent)
    for j in range(3):  # B's face normals
        extent = ea[0] * ar[0, j] + ea[1] * ar[1, j] + ea[2] * ar[2, j] + eb[j]
        best = max(best, abs(t[0] * r[0, j] + t[1] * r[1, j] + t[2] * r[2, j]) - extent)
    for i in range(3):  # A_i x B_j
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        for j in range(3):
            # |A_i x B_j| from the two components of B_j across A_i (accurate near 0).
            sine = np.sqrt(r[i1, j] * r[i1, j] + r[i2, j] * r[i2, j])
            if sine < PARALLEL_TOL:
                continue
            j1 = (j + 1) % 3
            j2 = (j + 2) % 3
            extent_a = ea[i1] * ar[i2, j] + ea[i2] * ar[i1, j]
            extent_b = eb[j1] * ar[i, j2] + eb[j2] * ar[i, j1]
            distance = abs(t[i2] * r[i1, j] - t[i1] * r[i2, j])
            best = max(best, (distance - extent_a - extent_b) / sine)
    return best


@nb.njit(cache=True, inline="always")
def sphere_obb_separation(centre, radius, cb, rb, eb):
    """Signed separation of a sphere (centre (3,), radius) and box B.

    > 0 disjoint: the exact distance. <= 0 overlapping: the distance from the centre to the
    box minus the radius, or, with the centre inside, minus (radius + depth of the centre
    below the nearest face).
    """
    outside = 0.0
    inside = np.inf
    for j in range(3):
        local = ((centre[0] - cb[0]) * rb[0, j] + (centre[1] - cb[1]) * rb[1, j]
                 + (centre[2] - cb[2]) * rb[2, j])
        excess = abs(local) - eb[j]
        if excess > 0.0:
            outside += excess * excess
        inside = min(inside, -excess)
    if outside > 0.0:
        return np.sqrt(outside) - radius
    return -inside - radius


@nb.njit(cache=True)
def _separation_batch(ca, ra, ea, cb, rb, eb, out):
    for n in range(ca.shape[0]):
        out[n] = obb_separation(ca[n], ra[n], ea[n], cb[n], rb[n], eb[n])


def box_separation(centre_a, rotation_a, half_a, centre_b, rotation_b, half_b) -> np.ndarray:
    """Signed separations of N box pairs: centres (N, 3), rotations (N, 3, 3), half extents
    (N, 3); returns (N,). > 0 disjoint (a lower bound on the distance), <= 0 overlapping."""
    arrays = [np.ascontiguousarray(x, dtype=float) for x in
              (centre_a, rotation_a, half_a, centre_b, rotation_b, half_b)]
    out = np.empty(arrays[0].shape[0])
    _separation_batch(*arrays, out)
    return out


@nb.njit(cache=True)
def _sphere_batch(centre, radius, cb, rb, eb, out):
    for n in range(centre.shape[0]):
        out[n] = sphere_obb_separation(centre[n], radius[n], cb[n], rb[n], eb[n])


def sphere_box_separation(centre, radius, centre_b, rotation_b, half_b) -> np.ndarray:
    """Signed separations of N sphere-box pairs: centres (N, 3), radii (N,), boxes as in
    :func:`box_separation`; returns (N,), the exact distance where disjoint."""
    arrays = [np.ascontiguousarray(x, dtype=float) for x in
              (centre, radius, centre_b, rotation_b, half_b)]
    out = np.empty(arrays[0].shape[0])
    _sphere_batch(*arrays, out)
    return out
