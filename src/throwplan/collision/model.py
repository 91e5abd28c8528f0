"""Collision checking of whole throws: the arm against itself and the scene, and the ball.

The arm and its support are covered by oriented boxes fixed to the links (robot
description), the scene by fixed boxes (:mod:`throwplan.collision.scene`), the ball is a
sphere. A throw is collision-free when, over the whole motion,

* no two robot boxes overlap, except boxes of adjacent links (they share a joint whose
  limits, as the paper notes, keep the neighbours apart) and pairs proven never to meet;
* no robot box overlaps an obstacle (the base, link 0, is fixed and exempt);
* after release, the ball clears every robot box except the hand's (link 6; the ball
  leaves it, which the k_B term of the objective is there to ensure) while the arm brakes
  and after it stops, and clears every obstacle until it is within two radii of the target.

**Sampling with zero tolerance.** Every point of a box on link j moves at a speed at most
V = sum_k |qd_k|max R_k, where R_k bounds the distance from joint k's axis to the box (a
chain of |(a, d)| offsets plus the box's own radius, independent of the configuration).
Samples are spaced dt = 2 pad / V_max, and each box is inflated by its own V dt / 2 <= pad:
then no overlap of the inflated boxes at the samples proves no overlap of the real boxes
at any instant. The ball is treated the same way with its speed bound.

**Separation of a pair** is the larger of the SAT signed separation
(:mod:`throwplan.collision.sat`) and the gap between the boxes' bounding spheres: both
are lower bounds on the distance, positive only for disjoint boxes, so the larger is a
tighter lower bound. A pair whose sphere gap already exceeds the smallest separation found
in its category cannot change the result and is skipped (half the SAT tests of a throw).

**Pairs that cannot meet.** For a pair of links at most three joints apart the relative
pose depends on those joints only. The signed separation (a lower bound on the distance)
is evaluated on a grid of their joint ranges with spacing delta_k; the true distance can
fall at most sum_k R_k delta_k / 2 below a grid value within its cell. When the smallest
grid value exceeds that bound, the pair is proven never to meet and is not checked again.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from throwplan import _cache
from throwplan.collision.sat import (
    box_separation,
    obb_separation,
    obb_separation_below,
    sphere_box_separation,
    sphere_obb_separation,
)
from throwplan.collision.scene import Scene, load_scene
from throwplan.errors import InputError
from throwplan.kinematics.mdh import _chain_frames, ball_pose, link_frames, mdh_arrays
from throwplan.robot import Robot
from throwplan.throw.flight import DRAG_FREE, FlightDrag, _advance
from throwplan.throw.spline import spline_state

MAX_SWEEP_SAMPLES = 1_000_000
"""Most instants one throw's collision check samples (the arm's motion and the ball's
flight together). A planned throw needs a few hundred to a few thousand; a release state
of absurd speeds (an edited plan file) would need unboundedly many, and is refused."""
DEFAULT_PAD_M = 0.005
PROOF_STEP_RAD = {1: math.radians(1.0), 2: math.radians(2.0), 3: math.radians(5.0)}
"""Grid spacing of the pair proofs by the number of joints between the two links."""
PROOF_MAX_SPAN = 3
PROOF_VERSION = 1
"""Changes whenever the proof's method changes, so that cached proofs of the old one are
not read."""
_PROOFS: OrderedDict[str, dict[str, str]] = OrderedDict()
"""Pair proofs of this process by robot fingerprint (see :func:`pair_proofs`), least
recently used first: at most ``_PROOFS_KEPT`` (a 7R arm's every held value has an entry)."""
_PROOFS_KEPT = 256


def _remember_proofs(key: str, proofs: dict[str, str]) -> None:
    _PROOFS[key] = proofs
    _PROOFS.move_to_end(key)
    while len(_PROOFS) > _PROOFS_KEPT:
        _PROOFS.popitem(last=False)

ROBOT_ROBOT, ROBOT_OBSTACLE, BALL_ROBOT, BALL_OBSTACLE = range(4)
CATEGORY_NAMES = ("robot-robot", "robot-obstacle", "ball-robot", "ball-obstacle")


@dataclass(frozen=True)
class Contact:
    """The closest approach in one category of checks."""

    category: str
    separation_m: float
    first: str
    second: str
    t_s: float


@dataclass(frozen=True)
class CollisionReport:
    """Result of checking one throw (separations include the sampling pads).

    Attributes:
        collision_free: Every separation > 0.
        min_clearance_m: Smallest separation over all categories (inf if nothing checked).
        closest: The contact with the smallest separation.
        by_category: The closest contact of each category checked.
        samples: Time samples of the arm's motion.
        pad_m: Largest inflation of a box by the sampling argument.
    """

    collision_free: bool
    min_clearance_m: float
    closest: Contact | None
    by_category: dict[str, Contact] = field(default_factory=dict)
    samples: int = 0
    pad_m: float = 0.0


@nb.njit(cache=True)
def _box_world(frames, link, local, out_c, out_r):
    for b in range(link.shape[0]):
        if link[b] == 0:
            for i in range(3):
                out_c[b, i] = local[b, i, 3]
                for j in range(3):
                    out_r[b, i, j] = local[b, i, j]
            continue
        f = frames[link[b] - 1]
        for i in range(3):
            out_c[b, i] = f[i, 3]
            for k in range(3):
                out_c[b, i] += f[i, k] * local[b, k, 3]
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += f[i, k] * local[b, k, j]
                out_r[b, i, j] = acc


@nb.njit(cache=True, inline="always")
def _pair_separation(ci, ri, hi, radius_i, cj, rj, hj, radius_j, best):
    """max(SAT separation, bounding-sphere gap) of two boxes where it is below ``best``;
    otherwise a value >= best (+inf when the sphere gap alone shows it).

    Both are lower bounds on the distance (and positive only for disjoint boxes), so their
    maximum is one too, and a tighter one: SAT's axes miss e.g. the diagonal of two aligned
    cubes. That makes the skips exact: the value of a skipped pair is >= its gap >= best,
    and SAT stops at the first axis whose gap reaches best.
    """
    gap = math.sqrt((ci[0] - cj[0]) ** 2 + (ci[1] - cj[1]) ** 2
                    + (ci[2] - cj[2]) ** 2) - radius_i - radius_j
    if gap >= best:
        return np.inf
    return max(obb_separation_below(ci, ri, hi, cj, rj, hj, best), gap)


@nb.njit(cache=True, inline="always")
def _start_flight(state, p0, v0):
    """state = (p0, v0, tau = 0): the ball's flight state at release."""
    for i in range(3):
        state[i] = p0[i]
        state[3 + i] = v0[i]
    state[6] = 0.0


@nb.njit(cache=True, inline="always")
def _ball_centre(state, tau, p0, v0, gravity, c_q, c_l, ball_step, centre):
    """The ball's centre tau after release into ``centre``: the parabola, or with drag
    (c_q > 0) RK4 in steps of at most ball_step, moved on from ``state``'s last instant
    (callers sample increasing times after :func:`_start_flight`)."""
    if c_q > 0.0:
        _advance(state, tau - state[6], ball_step, gravity, c_q, c_l)
        state[6] = tau
        for i in range(3):
            centre[i] = state[i]
    else:
        for i in range(3):
            centre[i] = p0[i] + v0[i] * tau + 0.5 * gravity[i] * tau * tau


@nb.njit(cache=True)
def _sweep_kernel(q_r, qd_r, h_a, h_b, dt, ca, sa, a, d, offset, link, local, half, obst_c,
                  obst_r, obst_half, pairs_rr, pairs_ro, ball_on, p0, v0, gravity, flight,
                  ball_radius, ball_pad, ball_skip, target, best, best_pair, best_t, c_q, c_l,
                  ball_step):
    state = np.empty(7)  # the ball's flight state for _ball_centre
    _start_flight(state, p0, v0)
    n_box = link.shape[0]
    frames = np.empty((6, 4, 4))
    c = np.empty((n_box, 3))
    r = np.empty((n_box, 3, 3))
    q = np.empty(6)
    centre = np.empty(3)
    radius = np.empty(n_box)
    for b in range(n_box):
        radius[b] = math.sqrt(half[b, 0] ** 2 + half[b, 1] ** 2 + half[b, 2] ** 2)
    obst_radius = np.empty(obst_c.shape[0])
    for o in range(obst_c.shape[0]):
        obst_radius[o] = math.sqrt(obst_half[o, 0] ** 2 + obst_half[o, 1] ** 2
                                   + obst_half[o, 2] ** 2)
    for k in range(4):
        best[k] = np.inf
        best_pair[k, 0] = -1
        best_pair[k, 1] = -1
        best_t[k] = 0.0
    duration = h_a + h_b
    n_steps = int(np.ceil(duration / dt - 1e-12))
    for step in range(n_steps + 1):
        t = min(step * dt, duration)
        for j in range(6):
            q[j] = spline_state(t, q_r[j], qd_r[j], h_a, h_b)[0]
        _chain_frames(q, ca, sa, a, d, offset, frames)
        _box_world(frames, link, local, c, r)
        for p in range(pairs_rr.shape[0]):
            i, j = pairs_rr[p, 0], pairs_rr[p, 1]
            s = _pair_separation(c[i], r[i], half[i], radius[i], c[j], r[j], half[j],
                                 radius[j], best[0])
            if s < best[0]:
                best[0], best_pair[0, 0], best_pair[0, 1], best_t[0] = s, i, j, t
        for p in range(pairs_ro.shape[0]):
            i, j = pairs_ro[p, 0], pairs_ro[p, 1]
            s = _pair_separation(c[i], r[i], half[i], radius[i], obst_c[j], obst_r[j],
                                 obst_half[j], obst_radius[j], best[1])
            if s < best[1]:
                best[1], best_pair[1, 0], best_pair[1, 1], best_t[1] = s, i, j, t
        if ball_on and h_a <= t <= h_a + flight:
            _ball_centre(state, t - h_a, p0, v0, gravity, c_q, c_l, ball_step, centre)
            for b in range(n_box):
                if ball_skip[b]:
                    continue
                s = sphere_obb_separation(centre, ball_radius + ball_pad, c[b], r[b], half[b])
                if s < best[2]:
                    best[2], best_pair[2, 0], best_pair[2, 1], best_t[2] = s, b, -1, t
    if not ball_on:
        return
    # After the arm stops (t = H_s) the boxes stay where they are; the ball flies on.
    speed = np.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2) + np.sqrt(
        gravity[0] ** 2 + gravity[1] ** 2 + gravity[2] ** 2) * flight
    # (Drag only slows the ball: the bound holds with it too.)
    ball_dt = 2.0 * ball_pad / speed
    n_ball = int(np.ceil(flight / ball_dt - 1e-12))
    _start_flight(state, p0, v0)
    for step in range(n_ball + 1):
        tau = min(step * ball_dt, flight)
        _ball_centre(state, tau, p0, v0, gravity, c_q, c_l, ball_step, centre)
        to_target = np.sqrt((centre[0] - target[0]) ** 2 + (centre[1] - target[1]) ** 2
                            + (centre[2] - target[2]) ** 2)
        if tau > h_b:
            for b in range(n_box):
                if ball_skip[b]:
                    continue
                s = sphere_obb_separation(centre, ball_radius + ball_pad, c[b], r[b], half[b])
                if s < best[2]:
                    best[2], best_pair[2, 0], best_pair[2, 1], best_t[2] = s, b, -1, h_a + tau
        if to_target <= 2.0 * ball_radius:
            continue
        for o in range(obst_c.shape[0]):
            s = sphere_obb_separation(centre, ball_radius + ball_pad, obst_c[o], obst_r[o],
                                      obst_half[o])
            if s < best[3]:
                best[3], best_pair[3, 0], best_pair[3, 1], best_t[3] = s, -1, o, h_a + tau


@nb.njit(cache=True)
def _grid_min_separation(grid, joints, ca, sa, a, d, offset, link, local, half, box_a, box_b):
    """Smallest separation of boxes a and b over configurations grid (G, n) of joints (the
    arm's other joints at 0; any joint count)."""
    frames = np.empty((a.shape[0], 4, 4))
    pair_link = np.array([link[box_a], link[box_b]])
    pair_local = np.stack((local[box_a], local[box_b]))
    c = np.empty((2, 3))
    r = np.empty((2, 3, 3))
    q = np.zeros(a.shape[0])
    best = np.inf
    for g in range(grid.shape[0]):
        for k in range(joints.shape[0]):
            q[joints[k]] = grid[g, k]
        _chain_frames(q, ca, sa, a, d, offset, frames)
        _box_world(frames, pair_link, pair_local, c, r)
        s = obb_separation(c[0], r[0], half[box_a], c[1], r[1], half[box_b])
        best = min(best, s)
    return best


class CollisionModel:
    """The boxes of one robot in one scene, the pairs to check, and the throw check.

    Args:
        robot: The arm, with ``collision_boxes`` in its description.
        scene: The obstacles (default: the built-in ``floor``).
        pad_m: Largest box inflation allowed by the sampling argument (sets the step).
    """

    def __init__(self, robot: Robot, scene: Scene | None = None, pad_m: float = DEFAULT_PAD_M):
        robot.require_six_joints("the collision model")
        if not (math.isfinite(pad_m) and pad_m > 0.0):
            raise InputError(f"pad_m = {pad_m}; it must be a finite number > 0")
        self.robot = robot
        self.scene = scene if scene is not None else load_scene()
        self.pad_m = pad_m
        boxes = robot.description.collision_boxes
        if not boxes:
            raise InputError(f"robot '{robot.name}' has no collision_boxes to check")
        self.box_names = tuple(b.name for b in boxes)
        self.link = np.array([b.link for b in boxes], dtype=np.int64)
        self.local = np.array([b.pose.matrix() for b in boxes])
        self.half = np.array([b.half_extents_m for b in boxes], dtype=float)
        self.obstacle_names = tuple(o.name for o in self.scene.obstacles)
        poses = np.array([o.pose.matrix() for o in self.scene.obstacles]).reshape(-1, 4, 4)
        self.obstacle_centre = np.ascontiguousarray(poses[:, :3, 3])
        self.obstacle_rotation = np.ascontiguousarray(poses[:, :3, :3])
        self.obstacle_half = np.array([o.half_extents_m for o in self.scene.obstacles],
                                      dtype=float).reshape(-1, 3)
        self.ball_radius_m = robot.description.ball_radius_m
        self.axis_distance_bound = _axis_distance_bounds(robot, self.link, self.local, self.half)
        self.pair_notes: dict[tuple[str, str], str] = {}
        proofs = pair_proofs(robot)
        disabled = {frozenset(pair) for pair in robot.description.disabled_collision_pairs}
        pairs_rr = []
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                li, lj = sorted((self.link[i], self.link[j]))
                key = (self.box_names[i], self.box_names[j])
                if lj - li <= 1:
                    self.pair_notes[key] = "adjacent or same link: not checked"
                    continue
                if frozenset(key) in disabled:
                    self.pair_notes[key] = "disabled by the robot description: not checked"
                    continue
                proof = proofs.get(f"{i},{j}")
                if proof is not None:
                    self.pair_notes[key] = proof
                    continue
                self.pair_notes[key] = "checked"
                pairs_rr.append((i, j))
        self.pairs_robot = np.array(pairs_rr, dtype=np.int64).reshape(-1, 2)
        self.pairs_obstacle = np.array(
            [(i, o) for i in range(len(boxes)) if self.link[i] > 0
             for o in range(len(self.obstacle_names))], dtype=np.int64).reshape(-1, 2)
        self.ball_skip = self.link == 6

    def box_poses(self, q_rad) -> np.ndarray:
        """World poses of the robot's boxes at q (6,) or (K, 6): (B, 4, 4) or (K, B, 4, 4)
        in ``box_names`` order (the base's boxes, link 0, at their fixed poses)."""
        links = link_frames(self.robot, q_rad)
        base = np.broadcast_to(np.eye(4), links.shape[:-3] + (1, 4, 4))
        frames = np.concatenate([base, links], axis=-3)
        return frames[..., self.link, :, :] @ self.local

    def check_path(self, t_s, q_rad, qd_bound_rad_s, ball_radius_m: float | None = None
                   ) -> CollisionReport:
        """Check a sampled joint motion with the ball in the hand (an approach, a return).

        The arm against itself and the scene, and the ball in the hand against the scene,
        at every sample. Each box is inflated by the distance its points can move in half
        a sample step at the joint-rate bound ``qd_bound_rad_s`` (as the throw's sweep
        does), so that no overlap of the inflated boxes at the samples proves none in
        between.

        Args:
            t_s: Sample instants, ascending, (K,).
            q_rad: Joint positions at them, (K, 6).
            qd_bound_rad_s: A bound on |qd| over the motion, (6,).
            ball_radius_m: The ball's radius (default: the robot's).
        """
        t = np.asarray(t_s, dtype=float)
        q = np.asarray(q_rad, dtype=float).reshape(-1, 6)
        step = float(np.max(np.diff(t))) if t.size > 1 else 0.0
        speed = (self.axis_distance_bound * np.abs(np.asarray(qd_bound_rad_s))[None, :]
                 ).sum(axis=1)
        pad = speed * step / 2.0
        poses = self.box_poses(q)  # (K, B, 4, 4)
        centre, rotation = poses[..., :3, 3], poses[..., :3, :3]  # (K, B, 3), (K, B, 3, 3)
        half = self.half + pad[:, None]
        radius = self.ball_radius_m if ball_radius_m is None else float(ball_radius_m)
        contacts = {}

        def record(category, separation, first, second):
            # Rows are sample-major: row k is of sample k // (rows per sample).
            k = int(np.argmin(separation))
            contacts[category] = Contact(category, float(separation[k]), str(first[k]),
                                         str(second[k]), float(t[k // (separation.size // t.size)]))

        k_count = q.shape[0]
        if len(self.pairs_robot):
            i, j = self.pairs_robot[:, 0], self.pairs_robot[:, 1]
            sep = box_separation(centre[:, i].reshape(-1, 3),
                                 rotation[:, i].reshape(-1, 3, 3),
                                 np.broadcast_to(half[i], (k_count, len(i), 3)).reshape(-1, 3),
                                 centre[:, j].reshape(-1, 3),
                                 rotation[:, j].reshape(-1, 3, 3),
                                 np.broadcast_to(half[j], (k_count, len(j), 3)).reshape(-1, 3))
            names = np.array(self.box_names)
            record("robot-robot", sep, np.tile(names[i], k_count), np.tile(names[j], k_count))
        obstacles = len(self.obstacle_names)
        if len(self.pairs_obstacle):
            i, o = self.pairs_obstacle[:, 0], self.pairs_obstacle[:, 1]
            sep = box_separation(centre[:, i].reshape(-1, 3),
                                 rotation[:, i].reshape(-1, 3, 3),
                                 np.broadcast_to(half[i], (k_count, len(i), 3)).reshape(-1, 3),
                                 np.broadcast_to(self.obstacle_centre[o], (k_count, len(o), 3)
                                                 ).reshape(-1, 3),
                                 np.broadcast_to(self.obstacle_rotation[o],
                                                 (k_count, len(o), 3, 3)).reshape(-1, 3, 3),
                                 np.broadcast_to(self.obstacle_half[o], (k_count, len(o), 3)
                                                 ).reshape(-1, 3))
            record("robot-obstacle", sep, np.tile(np.array(self.box_names)[i], k_count),
                   np.tile(np.array(self.obstacle_names)[o], k_count))
        if obstacles:
            ball = ball_pose(self.robot, q)[:, :3, 3]
            ball_speed = float(speed[self.link == 6].max()) if np.any(self.link == 6) else 0.0
            sep = sphere_box_separation(
                np.repeat(ball, obstacles, axis=0),
                np.full(k_count * obstacles, radius + ball_speed * step / 2.0),
                np.tile(self.obstacle_centre, (k_count, 1)),
                np.tile(self.obstacle_rotation, (k_count, 1, 1)),
                np.tile(self.obstacle_half, (k_count, 1)))
            record("ball-obstacle", sep, ["ball"] * (k_count * obstacles),
                   list(self.obstacle_names) * k_count)
        closest = min(contacts.values(), key=lambda c: c.separation_m, default=None)
        clearance = closest.separation_m if closest is not None else math.inf
        return CollisionReport(collision_free=clearance > 0.0, min_clearance_m=clearance,
                               closest=closest, by_category=contacts, samples=int(t.size),
                               pad_m=float(pad.max()) if pad.size else 0.0)

    def obstacle_poses(self) -> np.ndarray:
        """World poses of the scene's obstacles, (O, 4, 4) in ``obstacle_names`` order."""
        poses = np.tile(np.eye(4), (len(self.obstacle_names), 1, 1))
        poses[:, :3, :3] = self.obstacle_rotation
        poses[:, :3, 3] = self.obstacle_centre
        return poses

    def check_throw(self, q_release_rad, qd_release_rad_s, accel_duration_s: float,
                    decel_duration_s: float, ball_position_m=None, ball_velocity_m_s=None,
                    flight_time_s: float = 0.0, target_m=None,
                    gravity_m_s2=(0.0, 0.0, -9.81), drag: FlightDrag = DRAG_FREE,
                    ball_radius_m: float | None = None) -> CollisionReport:
        """Check one throw: the spline through (q_r, qd_r) and, if given, the ball's flight.

        Args:
            q_release_rad, qd_release_rad_s: Release state (6,).
            accel_duration_s, decel_duration_s: h_a and h_b.
            ball_position_m, ball_velocity_m_s: Ball state at release (3,); omit to check
                the arm only.
            flight_time_s: F_l.
            target_m: Target (3,), where the ball may touch the scene.
            gravity_m_s2: Gravity vector.
            drag: The flight's drag (:func:`throwplan.throw.flight.flight_drag`); the
                ball's centre then follows RK4 in steps of at most F_l / ``drag.steps``.
            ball_radius_m: The thrown ball's radius (default: the robot's).
        """
        q_r = np.asarray(q_release_rad, dtype=float)
        qd_r = np.asarray(qd_release_rad_s, dtype=float)
        duration = accel_duration_s + decel_duration_s
        ball_on = ball_position_m is not None
        p0 = np.asarray(ball_position_m if ball_on else np.zeros(3), dtype=float)
        v0 = np.asarray(ball_velocity_m_s if ball_on else np.zeros(3), dtype=float)
        target = np.asarray(target_m if target_m is not None else p0, dtype=float)
        gravity = np.asarray(gravity_m_s2, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):  # absurd speeds: refused below
            speed = (self.axis_distance_bound * np.abs(qd_r)[None, :]).sum(axis=1)
            v_max = max(float(speed.max()), 1e-9)
            # The ball's speed bounds its flight's samples (and, while the arm brakes, the
            # arm's instants: the ball is sampled at them too).
            ball_speed = (float(np.linalg.norm(v0) + np.linalg.norm(gravity)
                                * max(flight_time_s, decel_duration_s)) if ball_on else 0.0)
        samples = math.inf
        if math.isfinite(v_max) and math.isfinite(ball_speed):
            v_max = max(v_max, ball_speed)
            dt = min(2.0 * self.pad_m / v_max, duration)
            samples = duration / dt + flight_time_s * ball_speed / (2.0 * self.pad_m)
        if not samples <= MAX_SWEEP_SAMPLES:
            raise InputError(
                f"checking this throw for collisions needs {samples:.3g} samples (the arm's "
                f"boxes move at up to {v_max:.3g} m/s, the ball at up to {ball_speed:.3g} "
                f"m/s, for {duration:.3g} s and a {flight_time_s:.3g} s flight); at most "
                f"{MAX_SWEEP_SAMPLES} are made: no throw of a real arm moves this fast",
                field="release", value=float(v_max), allowed=f"<= {MAX_SWEEP_SAMPLES} samples")
        half = self.half + (speed * dt / 2.0)[:, None]
        best = np.empty(4)
        best_pair = np.empty((4, 2), dtype=np.int64)
        best_t = np.empty(4)
        _sweep_kernel(q_r, qd_r, accel_duration_s, decel_duration_s, dt, *mdh_arrays(self.robot),
                      self.link, self.local, half, self.obstacle_centre, self.obstacle_rotation,
                      self.obstacle_half, self.pairs_robot, self.pairs_obstacle, ball_on, p0, v0,
                      gravity, float(flight_time_s),
                      self.ball_radius_m if ball_radius_m is None else float(ball_radius_m),
                      self.pad_m, self.ball_skip, target, best, best_pair, best_t,
                      float(drag.quadratic_per_m), float(drag.linear_per_s),
                      float(flight_time_s) / max(int(drag.steps), 1))
        contacts = {}
        for k in range(4):
            if not math.isfinite(best[k]):
                continue
            first = self.box_names[best_pair[k, 0]] if best_pair[k, 0] >= 0 else "ball"
            if k in (ROBOT_ROBOT,):
                second = self.box_names[best_pair[k, 1]]
            elif k in (ROBOT_OBSTACLE, BALL_OBSTACLE):
                second = self.obstacle_names[best_pair[k, 1]]
            else:
                second, first = first, "ball"
            contacts[CATEGORY_NAMES[k]] = Contact(CATEGORY_NAMES[k], float(best[k]), first,
                                                  second, float(best_t[k]))
        closest = min(contacts.values(), key=lambda c: c.separation_m, default=None)
        clearance = closest.separation_m if closest is not None else math.inf
        return CollisionReport(collision_free=clearance > 0.0, min_clearance_m=clearance,
                               closest=closest, by_category=contacts,
                               samples=int(math.ceil(duration / dt)) + 1,
                               pad_m=float((speed * dt / 2.0).max()))


def _box_arrays(robot: Robot):
    """The link (B,), pose (B, 4, 4) and half extents (B, 3) of the robot's boxes."""
    boxes = robot.description.collision_boxes
    return (np.array([b.link for b in boxes], dtype=np.int64),
            np.array([b.pose.matrix() for b in boxes]).reshape(-1, 4, 4),
            np.array([b.half_extents_m for b in boxes], dtype=float).reshape(-1, 3))


def _axis_distance_bounds(robot: Robot, link, local, half) -> np.ndarray:
    """R[b, k]: bound on the distance from joint k+1's axis to any point of box b."""
    step = np.hypot(robot.mdh_a_m, robot.mdh_d_m)  # |o_m - o_{m-1}|, m = 1..n
    bounds = np.zeros((len(link), robot.n_joints))
    for b, body in enumerate(link):
        radius = np.linalg.norm(local[b, :3, 3]) + np.linalg.norm(half[b])
        for k in range(1, body + 1):  # joints 1..body move box b
            # From frame k's origin (on axis k) out along the chain to frame `body`.
            bounds[b, k - 1] = step[k:body].sum() + radius
    return bounds


def _prove_apart(robot: Robot, link, local, half, distance_bound, i: int, j: int) -> str | None:
    if link[i] > link[j]:
        i, j = j, i
    joints = np.arange(link[i], link[j])  # 0-based joints between the links
    axes = []
    for k in joints:
        lo, hi = robot.position_lower_rad[k], robot.position_upper_rad[k]
        count = max(1, int(math.ceil((hi - lo) / PROOF_STEP_RAD[len(joints)])))
        delta = (hi - lo) / count
        axes.append((lo + delta * (np.arange(count) + 0.5), delta))
    mesh = np.meshgrid(*[values for values, _ in axes], indexing="ij")
    grid = np.ascontiguousarray(np.stack([m.ravel() for m in mesh], axis=1))
    bound = sum(distance_bound[j, k] * delta / 2.0 for k, (_, delta) in zip(joints, axes))
    smallest = _grid_min_separation(grid, joints.astype(np.int64), *mdh_arrays(robot), link,
                                    local, half, i, j)
    if smallest > bound:
        return (f"proven apart: separation >= {smallest:.4f} m on a "
                f"{PROOF_STEP_RAD[len(joints)]:.4f} rad grid of joints "
                f"{[int(k) + 1 for k in joints]}, above the in-cell bound {bound:.4f} m")
    return None


def _proof_key(robot: Robot) -> str:
    return _cache.fingerprint({"description": robot.throw_description_json,
                               "steps": sorted(PROOF_STEP_RAD.items()),
                               "span": PROOF_MAX_SPAN, "version": PROOF_VERSION})


def pair_proofs(robot: Robot) -> dict[str, str]:
    """The proofs of the box pairs (i, j) of ``robot`` (6 or 7 joints) that never meet,
    keyed "i,j": a grid over the joints between the two links, whose in-cell motion is
    bounded. They depend on the robot alone (not on the scene or the pad), cost about a
    second, and so are computed once per robot description and kept in the user cache
    (:mod:`throwplan._cache`)."""
    key = _proof_key(robot)
    proofs = _PROOFS.get(key)
    if proofs is None:
        proofs = _cache.load("pair_proofs", key)
    if not (isinstance(proofs, dict) and all(isinstance(v, str) for v in proofs.values())):
        link, local, half = _box_arrays(robot)
        bounds = _axis_distance_bounds(robot, link, local, half)
        proofs = {}
        for i in range(len(link)):
            for j in range(i + 1, len(link)):
                span = abs(int(link[i]) - int(link[j]))
                if 1 < span <= PROOF_MAX_SPAN:
                    proof = _prove_apart(robot, link, local, half, bounds, i, j)
                    if proof is not None:
                        proofs[f"{i},{j}"] = proof
        _cache.store("pair_proofs", key, proofs)
    _remember_proofs(key, proofs)
    return proofs


def hold_pair_proofs(held: Robot, robot: Robot) -> None:
    """Give ``held`` (``robot`` with a joint held, :func:`throwplan.robot.lock_joint`,
    which keeps the boxes in order) ``robot``'s pair proofs: a pair proven apart over a
    grid of every joint between its links, the held one included over its whole range,
    stays apart wherever that joint is held. So each held value's collision model skips
    the proofs' grids (which would take about as long per value as ``robot``'s once)."""
    if [b.name for b in held.description.collision_boxes] != [
            b.name for b in robot.description.collision_boxes]:
        raise InputError(f"robot '{held.name}' does not have the boxes of '{robot.name}' in "
                         "their order; it is not that arm with a joint held", field="held")
    key = _proof_key(held)
    if key in _PROOFS:  # given already: kept a while longer
        _PROOFS.move_to_end(key)
        return
    _remember_proofs(key, {pair: f"{note} of {robot.name}, wherever its held joint is"
                           for pair, note in pair_proofs(robot).items()})


_MODELS: OrderedDict[tuple[str, str, float], CollisionModel] = OrderedDict()
"""The collision models built so far, least recently used first (at most _MODELS_KEPT)."""
_MODELS_KEPT = 64
"""A 7R throw's search uses two models (exact and coarse) per held value, nine values."""
_MODELS_LOCK = threading.Lock()


def collision_model(robot: Robot, scene: Scene | None = None,
                    pad_m: float = DEFAULT_PAD_M) -> CollisionModel:
    """A CollisionModel, reused across calls for the same robot description and scene
    (the pair proofs are computed once)."""
    scene = scene if scene is not None else load_scene()
    # Visual meshes and named poses mean nothing to collisions: robots that differ only in
    # them share one. The model is built from the objects given, not from this key: a
    # description rebuilt from its JSON took a third of the model's construction (a 7R
    # throw builds one per held value).
    key = (robot.throw_description_json, scene.model_dump_json(), float(pad_m))
    with _MODELS_LOCK:
        model = _MODELS.get(key)
        if model is not None:
            _MODELS.move_to_end(key)
            return model
    model = CollisionModel(robot, scene, pad_m)
    with _MODELS_LOCK:
        _MODELS[key] = model
        while len(_MODELS) > _MODELS_KEPT:
            _MODELS.popitem(last=False)
    return model
