"""Separating-axis tests for oriented boxes (Gottschalk, Lin & Manocha's OBBTree), compiled.

The test returns a signed separation rather than a yes/no answer: the largest, over the
15 candidate axes (3 face normals of each box and the 9 edge-edge cross products), of the
gap between the boxes' projections on the unit axis. It is

* > 0 exactly when the boxes are disjoint, and then a lower bound on their distance;
* <= 0 when they overlap (or touch), and then minus the penetration depth, since the
  minimum translation separating two convex polyhedra lies along one of these axes.

A sweep that keeps the smallest separation only needs values below it:
:func:`obb_separation_below` stops at the first axis whose gap reaches that bound, and
works on scalars, with no temporary arrays (several times faster than testing every axis
on small arrays, with the same reports: ``bench/bench_collision.py``, docs/benchmarks.md).

Cross-product axes of (nearly) parallel edges are degenerate: dividing by their tiny
length amplifies rounding into bogus gaps. They are skipped when the edges are within
``PARALLEL_TOL`` rad of parallel; the face axes then decide, and can only err towards
"overlap", by at most PARALLEL_TOL times the boxes' size (about 1e-6 m here).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from throwplan._arrays import read_only

PARALLEL_TOL = 1e-6


@nb.njit(cache=True, inline="always")
def _edge_gap(t_a, t_b, r_a, r_b, e_a, e_b, ar_a, ar_b, eb_a, eb_b, arb_a, arb_b):
    """Gap on the axis A_i x B_j, with (a, b) = (i+1, i+2) mod 3 on A's side and
    (j+1, j+2) mod 3 on B's: t_a = t[i1], r_a = R[i1, j], e_a = ea[i1], ar_a = |R[i2, j]|,
    eb_a = eb[j1], arb_a = |R[i, j2]| (and the b's the other way round); -inf for a
    degenerate axis."""
    # |A_i x B_j| from the two components of B_j across A_i (accurate near 0).
    sine = math.sqrt(r_a * r_a + r_b * r_b)
    if sine < PARALLEL_TOL:
        return -math.inf
    extent_a = e_a * ar_a + e_b * ar_b
    extent_b = eb_a * arb_a + eb_b * arb_b
    return (abs(t_b * r_a - t_a * r_b) - extent_a - extent_b) / sine


@nb.njit(cache=True, inline="always")
def obb_separation_below(ca, ra, ea, cb, rb, eb, bound):
    """Signed separation of box A (centre ca (3,), rotation ra (3, 3) with the box axes as
    columns, half extents ea (3,)) and box B, where it is below ``bound``.

    The axes are tried in turn and the first gap >= bound is returned at once: the
    separation is then >= bound too, so a caller that keeps a smallest separation loses
    nothing, and the value returned is still a lower bound on the distance.
    """
    # R = A^T B and t = A^T (cb - ca): B and the centre offset in A's frame, as scalars
    # (small arrays here would be heap allocations on every call).
    d0, d1, d2 = cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]
    t0 = ra[0, 0] * d0 + ra[1, 0] * d1 + ra[2, 0] * d2
    t1 = ra[0, 1] * d0 + ra[1, 1] * d1 + ra[2, 1] * d2
    t2 = ra[0, 2] * d0 + ra[1, 2] * d1 + ra[2, 2] * d2
    r00 = ra[0, 0] * rb[0, 0] + ra[1, 0] * rb[1, 0] + ra[2, 0] * rb[2, 0]
    r01 = ra[0, 0] * rb[0, 1] + ra[1, 0] * rb[1, 1] + ra[2, 0] * rb[2, 1]
    r02 = ra[0, 0] * rb[0, 2] + ra[1, 0] * rb[1, 2] + ra[2, 0] * rb[2, 2]
    r10 = ra[0, 1] * rb[0, 0] + ra[1, 1] * rb[1, 0] + ra[2, 1] * rb[2, 0]
    r11 = ra[0, 1] * rb[0, 1] + ra[1, 1] * rb[1, 1] + ra[2, 1] * rb[2, 1]
    r12 = ra[0, 1] * rb[0, 2] + ra[1, 1] * rb[1, 2] + ra[2, 1] * rb[2, 2]
    r20 = ra[0, 2] * rb[0, 0] + ra[1, 2] * rb[1, 0] + ra[2, 2] * rb[2, 0]
    r21 = ra[0, 2] * rb[0, 1] + ra[1, 2] * rb[1, 1] + ra[2, 2] * rb[2, 1]
    r22 = ra[0, 2] * rb[0, 2] + ra[1, 2] * rb[1, 2] + ra[2, 2] * rb[2, 2]
    a00, a01, a02 = abs(r00), abs(r01), abs(r02)
    a10, a11, a12 = abs(r10), abs(r11), abs(r12)
    a20, a21, a22 = abs(r20), abs(r21), abs(r22)
    ea0, ea1, ea2 = ea[0], ea[1], ea[2]
    eb0, eb1, eb2 = eb[0], eb[1], eb[2]
    # A's face normals, then B's, then the nine edge-edge cross products.
    best = abs(t0) - (ea0 + eb0 * a00 + eb1 * a01 + eb2 * a02)
    if best >= bound:
        return best
    best = max(best, abs(t1) - (ea1 + eb0 * a10 + eb1 * a11 + eb2 * a12))
    if best >= bound:
        return best
    best = max(best, abs(t2) - (ea2 + eb0 * a20 + eb1 * a21 + eb2 * a22))
    if best >= bound:
        return best
    best = max(best, abs(t0 * r00 + t1 * r10 + t2 * r20)
               - (ea0 * a00 + ea1 * a10 + ea2 * a20 + eb0))
    if best >= bound:
        return best
    best = max(best, abs(t0 * r01 + t1 * r11 + t2 * r21)
               - (ea0 * a01 + ea1 * a11 + ea2 * a21 + eb1))
    if best >= bound:
        return best
    best = max(best, abs(t0 * r02 + t1 * r12 + t2 * r22)
               - (ea0 * a02 + ea1 * a12 + ea2 * a22 + eb2))
    if best >= bound:
        return best
    # A_i x B_j: i1, i2 = i+1, i+2 and j1, j2 = j+1, j+2 (mod 3).
    best = max(best, _edge_gap(t1, t2, r10, r20, ea1, ea2, a20, a10, eb1, eb2, a02, a01))
    best = max(best, _edge_gap(t1, t2, r11, r21, ea1, ea2, a21, a11, eb2, eb0, a00, a02))
    best = max(best, _edge_gap(t1, t2, r12, r22, ea1, ea2, a22, a12, eb0, eb1, a01, a00))
    if best >= bound:
        return best
    best = max(best, _edge_gap(t2, t0, r20, r00, ea2, ea0, a00, a20, eb1, eb2, a12, a11))
    best = max(best, _edge_gap(t2, t0, r21, r01, ea2, ea0, a01, a21, eb2, eb0, a10, a12))
    best = max(best, _edge_gap(t2, t0, r22, r02, ea2, ea0, a02, a22, eb0, eb1, a11, a10))
    if best >= bound:
        return best
    best = max(best, _edge_gap(t0, t1, r00, r10, ea0, ea1, a10, a00, eb1, eb2, a22, a21))
    best = max(best, _edge_gap(t0, t1, r01, r11, ea0, ea1, a11, a01, eb2, eb0, a20, a22))
    best = max(best, _edge_gap(t0, t1, r02, r12, ea0, ea1, a12, a02, eb0, eb1, a21, a20))
    return best


@nb.njit(cache=True, inline="always")
def obb_separation(ca, ra, ea, cb, rb, eb):
    """Signed separation of box A (centre ca (3,), rotation ra (3, 3) with the box axes as
    columns, half extents ea (3,)) and box B."""
    return obb_separation_below(ca, ra, ea, cb, rb, eb, math.inf)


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
    _separation_batch(*read_only(tuple(arrays)), out)  # read-only: one kernel type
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
