"""The plan a user gets back: a dataclass with the throw, its margins, samples and statistics."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from throwplan.collision import CollisionReport, Scene
from throwplan.dynamics.rnea import inverse_dynamics
from throwplan.errors import InputError
from throwplan.robot import Robot
from throwplan.throw import ObjectiveWeights, ReleaseVector, ThrowEvaluation, TwoSegmentSpline
from throwplan.throw.ball import Air, Ball
from throwplan.throw.flight import closest_approach
from throwplan.throw.release_window import WindowCheck
from throwplan.throw.target import TargetMotion

if TYPE_CHECKING:
    from throwplan.plan.redundant import HeldJoint

RATE_HZ_MIN = 1.0
RATE_HZ_MAX = 100_000.0
"""Sampling rates a plan's trajectory and a dense check accept, Hz: 100 kHz samples a
3 s motion in 300 001 rows (about 100 MB in the plan file)."""

ACTIVE_MARGIN = 1e-3
"""A constraint whose normalised margin is below this is reported as active."""


class PlanStatus(StrEnum):
    """What a plan is: its value is the plan file's ``status`` string."""

    OPTIMAL = "optimal"
    """SQP converged to a KKT point and every constraint holds."""
    FEASIBLE = "feasible"
    """Every constraint holds, but SQP stopped before convergence."""
    INFEASIBLE = "infeasible"
    """No feasible throw was found; the plan is the closest partial solution."""


@dataclass(frozen=True)
class ObjectiveTerms:
    """J(h) of objective (1) and its three terms; ``np.asarray`` gives them in this order."""

    total: float
    time: float
    deceleration: float
    jerk: float

    def as_dict(self) -> dict[str, float]:
        return {"total": self.total, "time": self.time, "deceleration": self.deceleration,
                "jerk": self.jerk}

    def __array__(self, dtype=None, copy=None):
        return np.array([self.total, self.time, self.deceleration, self.jerk], dtype=dtype)


class PlanMargins(Mapping):
    """The plan's named normalised margins (>= 0 satisfied).

    A read-only mapping from group name to its values: the per-joint groups (6,),
    ``supply_current`` (n_supplies,), ``conditioning`` and ``reach`` (floats); also by
    attribute (``plan.margins.velocity``). ``np.asarray(plan.margins)`` is the row of
    U(h), in :class:`~throwplan.throw.layout.MarginLayout`'s column order.
    """

    def __init__(self, groups: Mapping[str, np.ndarray | float]):
        self._groups = dict(groups)

    def __getitem__(self, name: str) -> np.ndarray | float:
        return self._groups[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._groups)

    def __len__(self) -> int:
        return len(self._groups)

    def __getattr__(self, name: str) -> np.ndarray | float:
        # Looked up in __dict__: unpickling asks for attributes before _groups exists.
        groups = self.__dict__.get("_groups")
        if groups is None or name not in groups:
            raise AttributeError(f"no margin group {name!r}; the groups are "
                                 f"{', '.join(groups or ())}")
        return groups[name]

    def as_dict(self) -> dict[str, np.ndarray | float]:
        return dict(self._groups)

    @property
    def summed_violation(self) -> float:
        """sum max(0, -margin) over every margin: how far from feasible (0: feasible)."""
        return float(np.sum(np.maximum(-np.asarray(self), 0.0)))

    def __array__(self, dtype=None, copy=None):
        return np.concatenate([np.atleast_1d(np.asarray(v, dtype=float))
                               for v in self._groups.values()]).astype(dtype or float)

    def __repr__(self) -> str:
        worst = min(self._groups, key=lambda name: float(np.min(self._groups[name])))
        return (f"PlanMargins({len(np.asarray(self))} margins, smallest "
                f"{float(np.min(self._groups[worst])):.4g} in {worst})")


@dataclass(frozen=True)
class ReleaseState:
    """The release instant: time, joint state and the ball's state in the base frame.

    ``ik_candidate`` is the IK candidate slot of q_rad (``AnalyticIK`` layout: branch and
    2 pi shift; -1 when unreachable), which ``ThrowProblem.evaluate(h, branch=...)``
    takes to reproduce this release state from h.
    """

    t_s: float
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    ball_position_m: np.ndarray
    ball_velocity_m_s: np.ndarray
    ik_candidate: int = -1


@dataclass(frozen=True)
class SampledTrajectory:
    """The joint trajectory sampled uniformly on [0, H_s] inclusive.

    Attributes:
        t_s: Sample times, (K,), step H_s / (K - 1) <= 1 / rate.
        q_rad, qd_rad_s, qdd_rad_s2, jerk_rad_s3: Joint states, each (K, 6). At t = 0 and
            t = H_s the acceleration is the spline's one-sided value (0+ and H_s-).
        joint_torque_nm: tau_j(t), the inverse dynamics of the samples, (K, 6).
        motor_current_a: I_j(t) of eq. (9), (K, 6); zeros on an arm without motors.
        supply_current_a: Sum of the motor currents per supply, (K, n_supplies).
    """

    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    jerk_rad_s3: np.ndarray
    joint_torque_nm: np.ndarray
    motor_current_a: np.ndarray
    supply_current_a: np.ndarray


@dataclass(frozen=True)
class SolverStats:
    """How the plan was found (``method``: "SQP" (local runs), "drop" (a ball let go at
    rest, :mod:`throwplan.throw.drop`), "proof" (no throw exists), "kb-repair" (with
    "+SQP" when refined) and "kb-solve" (from a knowledge base); ``time_limit_reached``:
    the search stopped at ``PlannerOptions.time_limit_s``; ``starts_exhausted``: it found
    no throw and its fallback starts, ``collision_fallback_starts``, ran out on a near miss;
    ``stalled_runs``: local runs ended by the stall rule, ``PlannerOptions.stall_violation``;
    ``plateau_runs``: by the plateau rule, ``PlannerOptions.plateau_violation``;
    ``screened_slots``: the best throw's other IK slots given a short run,
    ``PlannerOptions.screened_branches``; ``rounds``: the searches run, 1 or more with
    ``PlannerOptions.second_rounds``, whose figures these add up)."""

    method: str
    seed: int
    starts: int
    iterations: int
    evaluations: int
    wall_time_s: float
    converged: bool
    warm_starts: int = 0
    time_limit_reached: bool = False
    starts_exhausted: bool = False
    stalled_runs: int = 0
    plateau_runs: int = 0
    screened_slots: int = 0
    rounds: int = 1


class ReleaseRedundancy(NamedTuple):
    """A 7R throw's redundancy at release (:attr:`ThrowPlan.release_redundancy`).

    Attributes:
        name: ``"arm_angle_rad"`` (S-R-S arms) or ``"q7_rad"`` (Panda-type arms).
        value_rad: Its value at the release configuration.
        q_rad: The 7R arm's release configuration, (7,).
    """

    name: str
    value_rad: float
    q_rad: np.ndarray


@dataclass(frozen=True, repr=False)
class ThrowPlan:
    """An optimised throw and the evidence that it respects every limit.

    Attributes:
        status: :class:`PlanStatus`: optimal (KKT point, feasible), feasible (feasible, not
            converged) or infeasible (no feasible throw found; the closest partial solution
            is kept).
        reason: Human-readable explanation of the status.
        robot: The arm the plan is for.
        target_m: Target point (3,), base frame.
        gravity_m_s2: Gravity vector (3,).
        weights: The objective weights k_T, k_B, k_J.
        h: The release vector by name (``np.asarray(plan.h)`` gives the (8,) array).
        objective: J(h) and its terms: total, time, deceleration, jerk.
        margins: Named normalised margins (>= 0 satisfied): per-joint groups (6,),
            supply_current (n,), conditioning, reach (scalars).
        active: Names of constraints with margin below ACTIVE_MARGIN, e.g. "velocity[3]".
        failing: Names of constraints with a negative margin (empty unless infeasible).
        release: The release state.
        spline: The two-segment spline (batch of one).
        solver: Solver statistics.
        collision: The collision check of the throw (None when not checked).
        scene: The obstacles it was checked against.
        acceleration_limit_rad_s2: The limit of constraint (5) the plan respects (Table II's
            Ac, less the feedback headroom under eq. (11)'s bound), (6,).
        rate_hz: Sampling rate of ``trajectory``.
        infeasibility_proof: Why no throw exists, when that is proven (status infeasible,
            found without a search); None otherwise.
        ball: The ball the throw was planned for (None: the paper's drag-free point).
        air: The air its drag was computed in.
        gripper_delay_s: The known delay from the release command to the ball leaving the
            fingers; the command is issued that much before the release instant
            (``release_command_t_s``), so that the ball leaves at h_a
            (:meth:`with_gripper_delay`).
        release_window: The release window the plan was asked to meet, checked densely
            (:class:`~throwplan.throw.release_window.WindowCheck`; None: none asked).
        target_motion: How the target moves (:class:`~throwplan.throw.target.TargetMotion`;
            None: still). ``target_m`` is then the catch point, where the target is at
            ``catch_time_s``.
        target_at_start_m: Where the moving target is at the plan's t = 0 (None: still).
        held_joint: For a 7R arm's throw, the joint held still and its load
            (:class:`~throwplan.plan.redundant.HeldJoint`); ``robot`` is then the 6R arm
            of the other joints. None for a 6R arm.
    """

    status: PlanStatus
    reason: str
    robot: Robot
    target_m: np.ndarray
    gravity_m_s2: np.ndarray
    weights: ObjectiveWeights
    h: ReleaseVector
    objective: ObjectiveTerms
    margins: PlanMargins
    active: list[str]
    failing: list[str]
    release: ReleaseState
    spline: TwoSegmentSpline
    solver: SolverStats
    collision: CollisionReport | None = None
    scene: Scene | None = None
    acceleration_limit_rad_s2: np.ndarray | None = None
    rate_hz: float = 1000.0
    infeasibility_proof: str | None = None
    ball: Ball | None = None
    air: Air = Air()
    gripper_delay_s: float = 0.0
    release_window: WindowCheck | None = None
    target_motion: TargetMotion | None = None
    target_at_start_m: np.ndarray | None = None
    held_joint: HeldJoint | None = None

    @property
    def catch_time_s(self) -> float:
        """From the plan's t = 0 to the ball's catch: the delay before the throw (a moving
        target's), h_a and the flight time."""
        delay = self.target_motion.delay_s if self.target_motion is not None else 0.0
        return float(delay + self.release.t_s + self.h.flight_time_s)

    @property
    def release_redundancy(self) -> ReleaseRedundancy | None:
        """A 7R throw's redundancy parameter at release (None for a 6R arm): the arm angle
        psi of the release configuration on an S-R-S arm, q7 on a Panda-type arm, as
        :class:`~throwplan.kinematics.RedundantIK` takes it, with that configuration (the
        held arm's release state, the held joint inserted)."""
        held = self.held_joint
        if held is None:
            return None
        from throwplan.kinematics.ik_redundant import RedundantIK
        from throwplan.plan.redundant import full_states

        ik = RedundantIK(held.robot)
        release = self.release
        q = full_states(held, release.q_rad[None], release.qd_rad_s[None],
                        np.zeros((1, release.q_rad.shape[0]))).q_rad[0]
        return ReleaseRedundancy(ik.parameter_name, float(ik.parameter_of(q)), q)

    @property
    def release_command_t_s(self) -> float:
        """When the release command is issued: the release instant less the gripper
        delay."""
        return self.release.t_s - self.gripper_delay_s

    def with_gripper_delay(self, delay_s: float) -> ThrowPlan:
        """The same plan executed with a gripper of known ``delay_s``: its release
        command comes that much earlier (in [0, the release instant]).

        Raises:
            InputError: for a delay that is negative, not finite or longer than h_a.
        """
        from dataclasses import replace

        if not (isinstance(delay_s, (int, float)) and math.isfinite(delay_s)
                and 0.0 <= delay_s <= self.release.t_s):
            raise InputError(f"gripper delay {delay_s!r} s must be in [0, "
                             f"{self.release.t_s:.6f}] s (the release instant): the command "
                             "cannot come before the motion starts", field="gripper_delay_s",
                             value=delay_s, allowed=f"[0, {self.release.t_s:.6f}]")
        return replace(self, gripper_delay_s=float(delay_s))

    @cached_property
    def landing_miss_m(self) -> float:
        """Closest approach to the target of the ball released at the planned state and
        flying with the plan's ball (drag where it has drag), m."""
        return closest_approach(self.release.ball_position_m, self.release.ball_velocity_m_s,
                                self.target_m, self.ball, self.gravity_m_s2, self.air,
                                self.h.flight_time_s)

    @cached_property
    def robustness(self):
        """Sensitivities of the landing point to release timing, tracking errors and the
        target's height (:class:`throwplan.plan.robustness.Robustness`)."""
        from throwplan.plan.robustness import robustness

        return robustness(self)

    @cached_property
    def drag_free_miss_m(self) -> float:
        """Closest approach to the target of the same release flying without drag, m: what
        ignoring the air would have cost (0 for a drag-free plan)."""
        if self.ball is None or not self.ball.has_drag:
            return self.landing_miss_m
        return closest_approach(self.release.ball_position_m, self.release.ball_velocity_m_s,
                                self.target_m, None, self.gravity_m_s2)

    @cached_property
    def trajectory(self) -> SampledTrajectory:
        """Uniform samples of the motion and its currents at ``rate_hz``, computed on first
        use (the spline defines the plan; a real-time caller that executes the spline does
        not pay for 1 kHz inverse dynamics it never reads)."""
        return sample_trajectory(self.robot, self.spline, self.gravity_m_s2, self.rate_hz)

    @property
    def found(self) -> bool:
        """True when the plan can be executed (status optimal or feasible)."""
        return self.status in (PlanStatus.OPTIMAL, PlanStatus.FEASIBLE)

    @property
    def peak_drive_load(self) -> np.ndarray:
        """Peak of each joint's effort bound over the sampled motion, (6,): the motor
        current (A), or |tau| (N m) on an arm without motors (``Robot.drive_load``)."""
        tr = self.trajectory
        return self.robot.drive_load_of(tr.qd_rad_s, tr.joint_torque_nm).max(axis=0)

    @property
    def peak_motor_current_a(self) -> np.ndarray:
        """Peak current of each motor over the sampled motion, (6,)."""
        return self.trajectory.motor_current_a.max(axis=0)

    @property
    def peak_supply_current_a(self) -> np.ndarray:
        """Peak current of each supply over the sampled motion, (n_supplies,)."""
        return self.trajectory.supply_current_a.max(axis=0)

    def __repr__(self) -> str:
        target = ", ".join(f"{v:.4g}" for v in self.target_m)
        return (f"ThrowPlan(status={self.status.value!r}, robot={self.robot.name!r}, "
                f"target_m=[{target}], objective={self.objective.total:.6g}, "
                f"duration_s={self.h.duration_s:.4g}, failing={self.failing!r})")


def check_rate(rate_hz: float, name: str = "rate_hz") -> None:
    """Refuse a sampling rate outside [RATE_HZ_MIN, RATE_HZ_MAX].

    Raises:
        InputError: naming the field and the range.
    """
    if not (isinstance(rate_hz, (int, float)) and RATE_HZ_MIN <= rate_hz <= RATE_HZ_MAX):
        raise InputError(f"{name} = {rate_hz!r}; it must be in [{RATE_HZ_MIN:g}, "
                         f"{RATE_HZ_MAX:g}] Hz", field=name, value=rate_hz,
                         allowed=f"[{RATE_HZ_MIN:g}, {RATE_HZ_MAX:g}]")


def sample_trajectory(robot: Robot, spline: TwoSegmentSpline, gravity_m_s2: np.ndarray,
                      rate_hz: float) -> SampledTrajectory:
    """Sample one spline uniformly on [0, H_s] inclusive with step <= 1 / rate_hz."""
    check_rate(rate_hz)
    duration = float(spline.duration_s[0])
    count = int(math.ceil(duration * rate_hz - 1e-9)) + 1
    t = np.linspace(0.0, duration, count)
    q, qd, qdd, jerk = (x[0] for x in spline.sample(t))
    tau = inverse_dynamics(robot, q, qd, qdd, gravity_m_s2)
    current = robot.k_b_a_s_per_rad * np.abs(qd) + robot.k_m_a_per_nm * np.abs(tau)
    supply = current @ robot.supply_feeds_motor.T.astype(float)
    return SampledTrajectory(t, q, qd, qdd, jerk, tau, current, supply)


def margins_of(evaluation: ThrowEvaluation, k: int = 0) -> PlanMargins:
    """The named margins of candidate k, scalars for conditioning and reach."""
    out: dict[str, np.ndarray | float] = {}
    for name, values in evaluation.margins.items():
        row = values[k]
        out[name] = float(row) if np.ndim(row) == 0 else np.array(row)
    return PlanMargins(out)


def constraint_names_below(margins: Mapping[str, np.ndarray | float],
                           threshold: float) -> list[str]:
    """Names like "velocity[3]" (1-based) of every margin below threshold."""
    names = []
    for group, values in margins.items():
        if np.ndim(values) == 0:
            if values < threshold:
                names.append(group)
            continue
        # As Python floats: numpy's scalars compare several times slower.
        for j, value in enumerate(np.asarray(values).tolist()):
            if value < threshold:
                names.append(f"{group}[{j + 1}]")
    return names
