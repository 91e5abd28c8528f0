"""The throw model: J(h) and U(h) of Section IV for a batch of release vectors.

Build the problem once (:class:`ThrowProblem`: robot, target, weights, options), then
evaluate batches of h (N, 8). For each h:

1. p0 from the spherical coordinates, v0 = (p_tr - p0) / F_l - g F_l / 2 (with a ball
   that has drag, the v0 of the drag flight's two-point problem,
   :mod:`throwplan.throw.flight`), and the release frame (:mod:`throwplan.throw.release`);
2. every IK branch of the ball pose RF at p0 within the joint limits;
3. for each branch qd_r = J(q_r)^-1 [v0; omega z_RF], rejecting branches whose Jacobian
   Frobenius-norm condition number exceeds ``condition_number_max`` (the hand is commanded in m/s
   and rad/s, so the number is in those units);
4. the branch chosen as the paper's step 3 does: among the regular branches within the
   joint limits that satisfy (2)-(6), the one with the lowest peak current (quick check
   at h_a, as a ratio to its limit, motors and supplies); when none satisfies (2)-(6),
   the one with the least summed violation of (2)-(6); when no regular branch lies within
   the limits, the least-violating branch outside them (status ``no_ik_within_limits``);
   or, when ``evaluate(h, branch=S)`` pins IK candidate slot S, that slot alone;
5. the two-segment spline and the normalised margins of (2)-(8) (>= 0 satisfied);
6. the objective k_T H_s + k_B d_r + k_J sum_j int jerk_j^2, in closed form.

Motor and supply currents I_j = K_B |qd_j| + K_M |tau_j| (eq. (9)) are checked two ways:
the paper's quick check (tau at h_a with qdd = 0, the exact state there) and the maximum
over the whole motion, sampled on ``current_samples_per_segment`` uniform instants per
segment and refined by a parabola through the top three samples (16 per segment by
default: within 0.75 % of a 3001-point grid on 239 seeded candidates that respect the
velocity and acceleration limits, the only ones whose feasibility the currents can decide;
12 per segment reach 1.4 %; see tests/throw/test_model.py). Feasibility uses the whole-motion maximum unless
``current_check="quick"`` is asked for.

All of it runs in one compiled call per batch (``_kernel.run_kernel``), whose inner loops
work on lane blocks (:mod:`throwplan._lanes`): about a microsecond per candidate with the
quick check, a few with the whole-motion one (``bench/bench_throw_model.py``;
docs/benchmarks.md). Failed evaluations never return NaN
or inf: an unreachable release pose gets the continuous reach margin (negative), -1 ("not
evaluated") for every other margin and an objective raised by ``failure_penalty``; a pose
reachable only outside the joint limits is evaluated on its least-violating branch, so its
margins keep pointing back.
"""

from __future__ import annotations

import copy
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np

from throwplan._arrays import as_point, read_only
from throwplan.dynamics.rnea import GRAVITY_M_S2, dynamics_arrays
from throwplan.errors import InputError
from throwplan.kinematics.ik import planning_ik
from throwplan.robot import Robot
from throwplan.throw import _kernel
from throwplan.throw.layout import (
    KernelInputs,
    KernelStatus,
    MarginLayout,
    ThrowConstants,
    ThrowOutputs,
    empty_outputs,
    plain_inputs,
)
from throwplan.throw.ball import Air, Ball, coerce_ball
from throwplan.throw.flight import flight_drag, kernel_drag
from throwplan.throw.reach import ball_speed_bound_m_s
from throwplan.throw.release_window import NO_WINDOW, ReleaseWindow
from throwplan.throw.target import TargetMotion, target_point
from throwplan.throw.release import H_NAMES, ReleaseBounds, check_h
from throwplan.throw.spline import TwoSegmentSpline

MAX_GRAVITY_M_S2 = 1000.0
"""Largest gravity component a problem takes: a hundred times the Earth's, far above any
place a robot throws in; beyond it the flight's squares lose their meaning (a plan file
edited to 1e308 m/s^2 overflowed the landing computation)."""
_LEAN_CHUNK = 2048
"""Rows per kernel call in :meth:`ThrowProblem.objective_and_constraints`."""


STATUS_NAMES = {status.value: status.name.lower() for status in KernelStatus}
"""The name of each ``KernelStatus`` code, as plan files and messages spell it."""


@dataclass(frozen=True)
class ObjectiveWeights:
    """k_T, k_B, k_J of objective (1); defaults are the paper's."""

    k_time: float = 15.0
    k_deceleration: float = 20.0
    k_jerk: float = 0.01

    def __post_init__(self) -> None:
        for name in ("k_time", "k_deceleration", "k_jerk"):
            value = getattr(self, name)
            if isinstance(value, np.generic) and not isinstance(value, np.bool_):
                value = value.item()
                object.__setattr__(self, name, value)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and value >= 0.0):
                raise InputError(f"weight {name} = {value!r}; it must be a finite number >= 0",
                                 field=name, value=value)
            object.__setattr__(self, name, float(value))

    @classmethod
    def coerce(cls, weights) -> ObjectiveWeights:
        """Weights from what a caller naturally has: ObjectiveWeights, None (the paper's),
        a sequence (k_T, k_B, k_J) or a mapping with those three names.

        Raises:
            InputError: for anything else, saying which forms are allowed.
        """
        if weights is None:
            return cls()
        if isinstance(weights, cls):
            return weights
        if isinstance(weights, dict):
            unknown = set(weights) - {"k_time", "k_deceleration", "k_jerk"}
            if unknown:
                raise InputError(f"weights has unknown keys {sorted(unknown)}; allowed: "
                                 "k_time, k_deceleration, k_jerk", field="weights",
                                 value=weights)
            return cls(**weights)
        values = np.asarray(weights, dtype=object).reshape(-1)
        if values.shape != (3,):
            raise InputError(f"weights = {weights!r}; give ObjectiveWeights, (k_T, k_B, k_J) or "
                             "a mapping with k_time, k_deceleration, k_jerk",
                             field="weights", value=weights)
        return cls(*values.tolist())

    def as_dict(self) -> dict[str, float]:
        return {"k_time": self.k_time, "k_deceleration": self.k_deceleration,
                "k_jerk": self.k_jerk}

    def floor(self, bounds: ReleaseBounds) -> float:
        """The least J of any h in ``bounds``: k_T H_s and k_B d_r at their lower bounds,
        the jerk term (>= 0) at 0. A throw whose J is this close to it cannot be bettered
        by more than the gap."""
        lower = bounds.lower
        return (self.k_time * float(lower[H_NAMES.index("duration_s")])
                + self.k_deceleration * float(lower[H_NAMES.index("deceleration_ratio")]))

    def __array__(self, dtype=None, copy=None):
        return np.array([self.k_time, self.k_deceleration, self.k_jerk], dtype=dtype)


@dataclass(frozen=True)
class ThrowModelOptions:
    """Numerical options of the throw model.

    Attributes:
        condition_number_max: Largest admissible Frobenius-norm condition number of J(q_r)
            (smooth, unlike the 1- and 2-norm ones, so the margin has derivatives).
        current_check: "exact" (whole-motion maximum decides) or "quick" (h_a only).
        current_samples_per_segment: Uniform samples per spline segment for the maximum.
        failure_penalty: Added to J(h) when the release pose is unreachable or singular.
        feedback_headroom: Fraction f of eq. (11)'s acceleration-command bound v_max kept
            free for the tracking feedback: constraint (5) uses min(Ac, (1 - f) v_max).
            Table II's 596 deg/s^2 (10.402 rad/s^2) is above eq. (11)'s 10.4 rad/s^2, so
            even f = 0 is (marginally) tighter than the paper's (5); a plan at the paper's
            limit could not be tracked at all.
    """

    condition_number_max: float = 1e3
    current_check: Literal["exact", "quick"] = "exact"
    current_samples_per_segment: int = 16
    failure_penalty: float = 1e3
    feedback_headroom: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.condition_number_max) and self.condition_number_max > 1.0):
            raise InputError(
                f"condition_number_max = {self.condition_number_max}; it must be finite and > 1"
            )
        if self.current_check not in ("exact", "quick"):
            raise InputError(f"current_check = {self.current_check!r}; allowed: 'exact', 'quick'")
        if not (isinstance(self.current_samples_per_segment, int)
                and self.current_samples_per_segment >= 3):
            raise InputError(
                f"current_samples_per_segment = {self.current_samples_per_segment!r}; "
                "it must be an integer >= 3"
            )
        if not (math.isfinite(self.failure_penalty) and self.failure_penalty >= 0.0):
            raise InputError(f"failure_penalty = {self.failure_penalty}; it must be finite, >= 0")
        if not (math.isfinite(self.feedback_headroom) and 0.0 <= self.feedback_headroom < 1.0):
            raise InputError(f"feedback_headroom = {self.feedback_headroom}; it must be in [0, 1)")


@dataclass(frozen=True)
class ThrowEvaluation:
    """J(h), U(h) and the release state of a batch of N release vectors.

    Attributes:
        h: The evaluated release vectors, array (N, 8).
        status: Per-candidate :class:`~throwplan.throw.layout.KernelStatus` code, int8 (N,).
        objective: J(h), array (N,).
        objective_time: k_T H_s, (N,).
        objective_deceleration: k_B d_r, (N,).
        objective_jerk: k_J sum_j int jerk^2, (N,).
        margins: Normalised signed margins by group (>= 0 satisfied): per-joint groups
            (N, 6), ``supply_current`` (N, n_supplies), ``conditioning`` and ``reach`` (N,).
        quick_margins: ``motor_current`` (N, 6) and ``supply_current`` (N, n) from the
            paper's check at h_a.
        q_release_rad: q_r, (N, 6) (zeros when unreachable).
        qd_release_rad_s: qd_r, (N, 6) (zeros when unreachable or singular).
        ball_position_m: p0, (N, 3).
        ball_velocity_m_s: v0, (N, 3).
        release_rotation: Columns x, y, z of RF in the world, (N, 3, 3).
        condition_number: Frobenius-norm condition number of J(q_r), (N,) (inf when
            unreachable).
        branch: The chosen IK candidate slot (``AnalyticIK`` layout: branch and 2 pi shift),
            (N,) (-1 when unreachable).
        n_valid_ik: IK candidates within limits, (N,).
        peak_motor_current_a: Peak current per motor (whole motion or quick), (N, 6).
        peak_supply_current_a: Peak current per supply, (N, n).
        quick_motor_current_a: Motor currents at h_a (the paper's check), (N, 6).
        quick_supply_current_a: Supply currents at h_a, (N, n).
    """

    h: np.ndarray
    status: np.ndarray
    objective: np.ndarray
    objective_time: np.ndarray
    objective_deceleration: np.ndarray
    objective_jerk: np.ndarray
    margins: dict[str, np.ndarray]
    quick_margins: dict[str, np.ndarray]
    q_release_rad: np.ndarray
    qd_release_rad_s: np.ndarray
    ball_position_m: np.ndarray
    ball_velocity_m_s: np.ndarray
    release_rotation: np.ndarray
    condition_number: np.ndarray
    branch: np.ndarray
    n_valid_ik: np.ndarray
    peak_motor_current_a: np.ndarray
    peak_supply_current_a: np.ndarray
    quick_motor_current_a: np.ndarray
    quick_supply_current_a: np.ndarray
    constraint_matrix: np.ndarray = field(repr=False)

    @property
    def constraints(self) -> np.ndarray:
        """U(h): every margin as one row per candidate, array (N, ``MarginLayout.width``)."""
        return self.constraint_matrix

    @property
    def feasible(self) -> np.ndarray:
        """Status ok and every margin >= 0, bool (N,)."""
        return (self.status == _kernel.STATUS_OK) & np.all(self.constraint_matrix >= 0.0, axis=1)

    @property
    def status_names(self) -> list[str]:
        return [STATUS_NAMES[int(s)] for s in self.status]

    def spline(self) -> TwoSegmentSpline:
        """The joint splines of the chosen branches."""
        h_s = self.h[:, 6]
        h_b = self.h[:, 7] * h_s
        return TwoSegmentSpline(self.q_release_rad, self.qd_release_rad_s, h_s - h_b, h_b)

    def take(self, k: int) -> ThrowEvaluation:
        """The evaluation of candidate k alone (a batch of one, copied)."""
        # A slice's copy, and the field names listed once: a third of the time of fancy
        # indexing over fields() (a knowledge-base repair takes one per answer).
        k = range(self.h.shape[0])[k]  # negative k counts from the end; IndexError beyond
        rows = slice(k, k + 1)
        taken = {}
        for name in _EVALUATION_FIELDS:
            value = getattr(self, name)
            taken[name] = ({group: v[rows].copy() for group, v in value.items()}
                           if isinstance(value, dict) else value[rows].copy())
        return ThrowEvaluation(**taken)

    def worst_margins(self, k: int = 0) -> dict[str, float]:
        """Smallest margin of each group for candidate k."""
        return {name: float(np.min(values[k])) for name, values in self.margins.items()}


_EVALUATION_FIELDS = tuple(f.name for f in fields(ThrowEvaluation))


class ThrowProblem:
    """A throw task: robot, target and weights; evaluates J and U on batches of h.

    Args:
        robot: The arm.
        target_m: Target point p_tr in the base frame, (3,).
        weights: Objective weights (paper's defaults).
        bounds: Box bounds on h (paper's defaults); used by the planner, not enforced here.
        options: Numerical options.
        gravity_m_s2: Gravity in the base frame.
        ball: The thrown ball, a built-in name or a ball file; with drag, the release
            velocity solves the drag flight's two-point problem (None: the paper's
            drag-free flight).
        air: The air the ball flies through.
        window: A release window (:class:`~throwplan.throw.release_window.ReleaseWindow`):
            U(h) gains its two columns, the ball landing within its tolerance for every
            release instant of the window (drag-free flights only).
        target_motion: How the target moves (:class:`~throwplan.throw.target.TargetMotion`
            or its velocity (3,) m/s; None: still): each h aims at the target's point at
            its catch instant, ``target_m`` being where the target is at t = 0.
    """

    def __init__(self, robot: Robot, target_m, weights: ObjectiveWeights | None = None,
                 bounds: ReleaseBounds | None = None, options: ThrowModelOptions | None = None,
                 gravity_m_s2=GRAVITY_M_S2, ball: Ball | str | None = None, air: Air = Air(),
                 window: ReleaseWindow | None = None, target_motion=None):
        robot.require_six_joints("the throw model (ThrowProblem)")
        self.robot = robot
        self.ball = coerce_ball(ball)
        self.air = air
        if window is not None and not isinstance(window, ReleaseWindow):
            raise InputError(f"window = {window!r}; allowed: a ReleaseWindow or None",
                             field="window", value=window)
        if window is not None and self.ball is not None and self.ball.has_drag:
            raise InputError("a release window is checked on drag-free flights; plan it "
                             "without a ball that has drag", field="window", value=window)
        self.window = window
        self.target_m = target_point(target_m)
        self.target_motion = TargetMotion.coerce(target_motion)
        if window is not None and self.target_motion.moving:
            raise InputError("a release window is checked for a still target; plan the "
                             "moving target without one", field="window", value=window)
        self.gravity_m_s2 = as_point(gravity_m_s2, "gravity_m_s2")
        if float(np.max(np.abs(self.gravity_m_s2))) > MAX_GRAVITY_M_S2:
            raise InputError(f"gravity_m_s2 = {self.gravity_m_s2.tolist()}; allowed: "
                             f"components up to {MAX_GRAVITY_M_S2:g} m/s^2",
                             field="gravity_m_s2", value=self.gravity_m_s2.tolist(),
                             allowed=f"|g_i| <= {MAX_GRAVITY_M_S2:g}")
        self.weights = ObjectiveWeights.coerce(weights)
        self.bounds = bounds or ReleaseBounds.for_robot(robot)
        self.options = options or ThrowModelOptions()
        self.ik = planning_ik(robot)
        self.n_supplies = robot.supply_current_limit_a.shape[0]
        options = self.options
        self.acceleration_limit_rad_s2 = np.minimum(
            robot.acceleration_limit_rad_s2,
            (1.0 - options.feedback_headroom) * robot.acceleration_command_limit_rad_s2)
        """Limit of constraint (5) the plan must respect, (6,) (see ``feedback_headroom``)."""
        dynamics = dynamics_arrays(robot)
        drive = robot.drive_load
        self.constants = ThrowConstants(
            ca=dynamics.ca, sa=dynamics.sa, a=dynamics.a, d=dynamics.d, offset=dynamics.offset,
            t_ball=robot.transform_ball_to_flange, lower=robot.position_lower_rad,
            upper=robot.position_upper_rad, velocity=robot.velocity_limit_rad_s,
            acceleration=self.acceleration_limit_rad_s2, jerk=robot.jerk_limit_rad_s3,
            k_b=drive.rate_coefficient, k_m=drive.torque_coefficient,
            motor_limit=drive.limit, feeds=robot.supply_feeds_motor,
            supply_limit=robot.supply_current_limit_a, mass=dynamics.mass, com=dynamics.com,
            inertia=dynamics.inertia, gravity=self.gravity_m_s2,
            kappa_max=float(options.condition_number_max),
            n_samples=int(options.current_samples_per_segment),
            exact=options.current_check == "exact")
        """What the kernel reads of the robot and the options."""
        self.layout = MarginLayout(self.n_supplies, str(robot.drive), window is not None)
        """The columns of U(h)."""
        self.constraint_names = self.layout.names()
        self.drag = flight_drag(self.ball, float(self.bounds.upper[5]),
                                ball_speed_bound_m_s(robot), air)
        """The flight's drag (:data:`~throwplan.throw.flight.DRAG_FREE` without any)."""
        self._inputs = read_only(KernelInputs(
            centre=np.ascontiguousarray(robot.release_centre_m, dtype=float),
            target=self.target_m, gravity=self.gravity_m_s2, ik=self.ik.kernel_arguments(),
            constants=self.constants, weights=np.asarray(self.weights, dtype=float),
            penalty=float(options.failure_penalty), drag=kernel_drag(self.drag),
            window=window.kernel_argument() if window is not None else NO_WINDOW,
            motion=self.target_motion.kernel_argument()))
        self._plain_inputs = plain_inputs(self._inputs)

    def kernel_inputs(self) -> tuple:
        """The constant inputs of the kernel as the plain tuple a compiled caller takes
        from Python (:func:`~throwplan.throw.layout.plain_inputs` of its
        :class:`~throwplan.throw.layout.KernelInputs`), for callers that evaluate without
        a Python round trip (the planner's SQP)."""
        return self._plain_inputs

    @property
    def kernel_constants(self) -> ThrowConstants:
        """The kernel's robot and limit constants (:class:`~throwplan.throw.layout.
        ThrowConstants`, the named form of those in :meth:`kernel_inputs`)."""
        return self._inputs.constants

    def kernel_outputs(self, n: int) -> ThrowOutputs:
        """Uninitialised :class:`~throwplan.throw.layout.ThrowOutputs` for n rows."""
        return empty_outputs(n, self.n_supplies, self.layout.width - self.layout.reach - 1)

    def with_target(self, target_m) -> ThrowProblem:
        """The same problem for another target, sharing everything else (no rebuild of
        the IK solver or the kernel constants: the real-time path's per-query cost)."""
        other = copy.copy(self)
        other.target_m = target_point(target_m)
        other._inputs = self._inputs._replace(target=read_only(other.target_m))
        other._plain_inputs = plain_inputs(other._inputs)
        return other

    def with_target_motion(self, target_motion) -> ThrowProblem:
        """The same problem for another motion of the target (e.g. another delay before
        the throw), sharing everything else."""
        motion = TargetMotion.coerce(target_motion)
        if self.window is not None and motion.moving:
            raise InputError("a release window is checked for a still target",
                             field="window", value=self.window)
        other = copy.copy(self)
        other.target_motion = motion
        other._inputs = self._inputs._replace(motion=read_only(motion.kernel_argument()))
        other._plain_inputs = plain_inputs(other._inputs)
        return other

    def catch_point_m(self, h) -> np.ndarray:
        """Where the ball of release vectors h (N, 8) or (8,) must land: the target's
        point at the catch instant (``target_m`` for a still target)."""
        return self.target_motion.catch_point_m(self.target_m, h)

    def _pinned(self, branch, n: int) -> np.ndarray:
        n_cand = self.ik.n_candidates
        if branch is None:
            return np.full(n, -1, dtype=np.int64)
        if isinstance(branch, (int, np.integer)) and not isinstance(branch, bool):
            if -1 <= branch < n_cand:
                return np.full(n, branch, dtype=np.int64)
        else:
            pinned = np.asarray(branch)
            if (pinned.shape in ((), (n,)) and np.issubdtype(pinned.dtype, np.integer)
                    and pinned.min(initial=-1) >= -1 and pinned.max(initial=-1) < n_cand):
                # A copy: a broadcast view is read-only, another kernel type than np.full's.
                return np.array(np.broadcast_to(pinned, (n,)), dtype=np.int64)
        raise InputError(f"branch {np.asarray(branch).tolist()} must be integers in "
                         f"[-1, {n_cand - 1}] (-1: choose), one or (N,) = ({n},)")

    def _batch(self, h, branch) -> tuple[np.ndarray, np.ndarray]:
        """The validated batch (N, 8) and its pinned slots (N,)."""
        if (isinstance(h, np.ndarray) and h.dtype == np.float64 and h.ndim == 2
                and h.shape[1] == 8 and h.flags.c_contiguous and _kernel.h_valid(h)):
            batch = h  # the optimisers' hot path: valid batches skip the explaining checks
        else:
            batch, _ = check_h(h)
        return batch, self._pinned(branch, batch.shape[0])

    def kernel_workspace(self, n: int) -> tuple:
        """Scratch of :func:`throwplan.throw._kernel.run_kernel_in` for batches of up to n
        rows (any n works; beyond ``_kernel.CHUNK`` the kernel goes chunk by chunk), for
        compiled callers that evaluate many small batches (the planner's SQP)."""
        return _kernel.kernel_workspace(self.ik.n_candidates, self.n_supplies,
                                        self.options.current_samples_per_segment,
                                        max(1, min(n, _kernel.CHUNK)))

    def _kernel(self, batch: np.ndarray, pinned: np.ndarray, outputs: ThrowOutputs) -> None:
        zero = _kernel.run_kernel(batch, pinned, self.kernel_inputs(), tuple(outputs))
        if zero:
            raise InputError("release velocity is zero: the release point coincides with the "
                             "target")

    def _run(self, h, branch=None) -> tuple[np.ndarray, ThrowOutputs]:
        batch, pinned = self._batch(h, branch)
        outputs = self.kernel_outputs(batch.shape[0])
        self._kernel(batch, pinned, outputs)
        return batch, outputs

    def objective_and_constraints(self, h, branch=None) -> tuple[np.ndarray, np.ndarray]:
        """J(h) (N,) and U(h) (N, ``layout.width``) only: the optimisers' lean entry point.

        Large batches run in chunks of ``_LEAN_CHUNK`` through one set of the kernel's
        outputs, of which only J and U are kept: the other outputs (release state,
        currents, ...) stay in the cache instead of being written for every candidate.
        """
        batch, pinned = self._batch(h, branch)
        n = batch.shape[0]
        chunk = min(n, _LEAN_CHUNK)
        scratch = self.kernel_outputs(chunk)
        if n == chunk:
            self._kernel(batch, pinned, scratch)
            return scratch.objective, scratch.margins
        objective = np.empty(n)
        margins = np.empty((n, self.layout.width))
        for start in range(0, n, chunk):
            stop = min(start + chunk, n)
            outputs = ThrowOutputs(*(array[:stop - start] for array in scratch))
            self._kernel(batch[start:stop], pinned[start:stop], outputs)
            objective[start:stop] = outputs.objective
            margins[start:stop] = outputs.margins
        return objective, margins

    def evaluate(self, h, branch=None) -> ThrowEvaluation:
        """J(h) and U(h) for h of shape (8,) or (N, 8); always a batch result (N >= 1).

        Args:
            h: Release vectors.
            branch: IK candidate slot to evaluate, int or (N,) (see ``ThrowEvaluation.branch``);
                -1 or None chooses as step 4 of the module docstring does. Only a pinned
                slot is solved and evaluated, in or out of the joint limits; where the pose
                does not reach it the candidate is unreachable, its reach margin that of
                the slot's branch. An optimiser that pins its start's slot sees a
                continuous J and U instead of jumps where the lowest-current choice
                switches branches, at a quarter of the IK cost.
        """
        batch, raw = self._run(h, branch)
        robot, layout = self.robot, self.layout
        margins, quick, status = raw.margins, raw.quick_currents, raw.status
        groups = {name: margins[:, layout.group(name)] for name in layout.per_joint_groups}
        groups["supply_current"] = margins[:, layout.supply_current]
        groups["conditioning"] = margins[:, layout.conditioning]
        groups["reach"] = margins[:, layout.reach]
        if layout.window:
            groups["release_window"] = margins[:, layout.release_window]
        quick_margins = {
            layout.drive: 1.0 - quick[:, :6] / robot.drive_load.limit,
            "supply_current": 1.0 - quick[:, 6:] / robot.supply_current_limit_a,
        }
        not_evaluated = ((status == _kernel.STATUS_UNREACHABLE)
                         | (status == _kernel.STATUS_SINGULAR)
                         | (status == _kernel.STATUS_NO_FLIGHT))
        for values in quick_margins.values():
            values[not_evaluated] = _kernel.NOT_EVALUATED
        return ThrowEvaluation(
            h=batch, status=status, objective=raw.objective,
            objective_time=raw.objective_terms[:, 0],
            objective_deceleration=raw.objective_terms[:, 1],
            objective_jerk=raw.objective_terms[:, 2],
            margins=groups, quick_margins=quick_margins, q_release_rad=raw.q_release,
            qd_release_rad_s=raw.qd_release, ball_position_m=raw.ball_position,
            ball_velocity_m_s=raw.ball_velocity, release_rotation=raw.rotation,
            condition_number=raw.condition_number, branch=raw.branch,
            n_valid_ik=raw.n_valid_ik, peak_motor_current_a=raw.peak_motor_current,
            peak_supply_current_a=raw.peak_supply_current, quick_motor_current_a=quick[:, :6],
            quick_supply_current_a=quick[:, 6:], constraint_matrix=margins,
        )


_PROBLEMS: OrderedDict[tuple, ThrowProblem] = OrderedDict()
"""Problems built by :func:`problem_for`, least recently used first (at most
``_PROBLEMS_KEPT``). Keyed by their robot's id: each holds its robot, so no other object
takes that id while it is kept."""
_PROBLEMS_KEPT = 64
"""A 7R throw's search builds two problems (quick and whole-motion) per held value, nine
values."""
_PROBLEMS_LOCK = threading.Lock()


def problem_for(robot: Robot, target_m, weights: ObjectiveWeights | None = None,
                bounds: ReleaseBounds | None = None, options: ThrowModelOptions | None = None,
                ball: Ball | str | None = None, air: Air = Air()) -> ThrowProblem:
    """``ThrowProblem(robot, target_m, ...)`` of a still target without a release window,
    its target-free part (IK solver, kernel constants, drag) built once per robot object
    and settings and shared by later calls (:meth:`ThrowProblem.with_target`): the
    planner builds two problems per plan, and a 7R throw's search plans the same held arms
    for every target.
    """
    ball = coerce_ball(ball)
    weights = ObjectiveWeights.coerce(weights)
    options = options or ThrowModelOptions()
    if bounds is not None and not isinstance(bounds, ReleaseBounds):
        return ThrowProblem(robot, target_m, weights=weights, bounds=bounds, options=options,
                            ball=ball, air=air)
    key = (id(robot), weights, options, ball, air,
           None if bounds is None else (bounds.lower.tobytes(), bounds.upper.tobytes()))
    with _PROBLEMS_LOCK:
        kept = _PROBLEMS.get(key)
        if kept is not None and kept.robot is robot:
            _PROBLEMS.move_to_end(key)
            return kept.with_target(target_m)
    problem = ThrowProblem(robot, target_m, weights=weights, bounds=bounds, options=options,
                           ball=ball, air=air)
    with _PROBLEMS_LOCK:
        _PROBLEMS[key] = problem
        _PROBLEMS.move_to_end(key)
        while len(_PROBLEMS) > _PROBLEMS_KEPT:
            _PROBLEMS.popitem(last=False)
    return problem
