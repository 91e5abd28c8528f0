"""A PowerCube-like joint simulation of tracking a plan, and the landing after tracking.

As the paper's hardware: each joint is commanded once per CAN cycle (``period_s``,
17 ms for six motors), the six commands staggered by a sixth of the cycle; a command is
an acceleration (the ramp-motion command's acceleration limit, saturated at eq. (11)'s
bound) held until the joint's next command; positions are read through the 2000-slot
encoder behind the 1:161 gear (0.02 deg steps) with a configurable delay. The motion
between commands is integrated exactly (piecewise-constant acceleration) on a 1 kHz grid
of the command instants' union. Disturbances: initial error, Coulomb and viscous
friction (as accelerations), measurement noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from throwplan.control.design import TrackingDesign
from throwplan.errors import InputError
from throwplan.plan.motion import JointMotion
from throwplan.plan.result import ThrowPlan
from throwplan.plan.verify import landing_error

ENCODER_STEP_RAD = math.radians(0.02)


@dataclass(frozen=True)
class SimulationOptions:
    """Options of :func:`simulate_tracking` (all per joint where arrays).

    ``resonance_hz`` > 0 adds an unmodelled mode: the joint's acceleration follows the
    command through a second-order lag of that natural frequency and ``resonance_damping``
    (a flexible gear, as the paper's "mechanical self oscillations"). ``release_window_s``
    > 0 releases the ball at the instant within +/- that window around h_a whose
    predicted landing error is smallest (the idea of the paper's ref. [2]); 0 releases at
    h_a.
    """

    period_s: float = 0.017
    delay_s: float = 0.002
    initial_error_rad: tuple[float, ...] = (0.0,) * 6
    initial_error_rad_s: tuple[float, ...] = (0.0,) * 6
    coulomb_rad_s2: float = 0.0
    viscous_1_s: float = 0.0
    noise_rad: float = 0.0
    resonance_hz: float = 0.0
    resonance_damping: float = 0.1
    release_window_s: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("period_s", "delay_s", "coulomb_rad_s2", "viscous_1_s", "noise_rad",
                     "resonance_hz", "resonance_damping", "release_window_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"{name} = {value}; it must be a finite number >= 0")
        if self.period_s <= 0.0:
            raise InputError(f"period_s = {self.period_s}; it must be > 0")
        for name in ("initial_error_rad", "initial_error_rad_s"):
            if len(getattr(self, name)) != 6:
                raise InputError(f"{name} needs 6 values, got {getattr(self, name)}")


@dataclass(frozen=True)
class TrackingResult:
    """The simulated motion and how well it tracked.

    Attributes:
        t_s: Time grid (K,).
        position_error_rad, velocity_error_rad_s: Actual minus planned, (K, 6).
        command_rad_s2: The held acceleration commands, (K, 6).
        worst_after_rad, worst_after_rad_s: Largest |error| per joint after the first 0.1 s.
        peak_command_rad_s2: Largest |command| per joint (<= the eq. (11) bound).
        landing_error_m: The ball's miss, launched from the simulated state at release.
        release_t_s: The release instant used (h_a, in a cycle its throw's start + h_a,
            unless a release window was given).
    """

    t_s: np.ndarray
    position_error_rad: np.ndarray
    velocity_error_rad_s: np.ndarray
    command_rad_s2: np.ndarray
    worst_after_rad: np.ndarray
    worst_after_rad_s: np.ndarray
    peak_command_rad_s2: np.ndarray
    landing_error_m: float
    release_t_s: float


def simulate_tracking(plan: ThrowPlan, design: TrackingDesign,
                      options: SimulationOptions | None = None,
                      motion: JointMotion | None = None) -> TrackingResult:
    """Track the plan's spline (or ``motion``: a whole cycle's,
    :class:`~throwplan.plan.motion.JointMotion`, the throw released at its start + h_a)
    with the designed feedback on simulated PowerCube joints."""
    options = options or SimulationOptions()
    rng = np.random.default_rng(options.seed)
    spline = plan.spline
    duration = float(spline.duration_s[0]) if motion is None else motion.duration_s
    period = options.period_s
    # 1 kHz grid that contains every joint's command instants.
    commands = {j: np.arange(j * period / 6, duration, period) for j in range(6)}
    grid = np.union1d(np.linspace(0.0, duration, int(duration * 1000) + 1),
                      np.concatenate(list(commands.values())))
    if motion is None:
        ref_q, ref_qd, ref_qdd, _ = (x[0] for x in spline.sample(grid))
    else:
        ref_q, ref_qd, ref_qdd = motion.sample(grid)
    gains = design.gains
    v_max = plan.robot.acceleration_command_limit_rad_s2
    q = ref_q[0] + np.array(options.initial_error_rad)
    qd = ref_qd[0] + np.array(options.initial_error_rad_s)
    command = np.zeros(6)
    # State of the resonance filter: the acceleration the joint really has, and its rate.
    actual_acc = np.zeros(6)
    actual_jerk = np.zeros(6)
    omega = 2.0 * math.pi * options.resonance_hz
    next_command = {j: 0 for j in range(6)}
    positions = np.empty((len(grid), 6))
    velocities = np.empty((len(grid), 6))
    held = np.empty((len(grid), 6))
    for k, t in enumerate(grid):
        positions[k], velocities[k] = q, qd
        for j in range(6):
            times = commands[j]
            if next_command[j] < len(times) and t >= times[next_command[j]] - 1e-12:
                next_command[j] += 1
                # The measurement the controller sees: delayed, quantised, noisy.
                seen = max(0, np.searchsorted(grid, t - options.delay_s, side="right") - 1)
                measured = positions[seen, j] + rng.normal(0.0, options.noise_rad) \
                    if options.noise_rad > 0 else positions[seen, j]
                measured = ENCODER_STEP_RAD * np.round(measured / ENCODER_STEP_RAD)
                error = np.array([measured - ref_q[seen, j], velocities[seen, j] - ref_qd[seen, j]])
                command[j] = np.clip(gains[j] @ error + ref_qdd[k, j], -v_max[j], v_max[j])
        held[k] = command
        if k + 1 < len(grid):
            dt = grid[k + 1] - grid[k]
            friction = options.coulomb_rad_s2 * np.sign(qd) + options.viscous_1_s * qd
            if omega > 0.0:
                # Semi-implicit step of a'' + 2 zeta w a' + w^2 a = w^2 v (stable for w dt < 2).
                steps = max(1, int(math.ceil(omega * dt / 0.2)))
                h = dt / steps
                for _ in range(steps):
                    actual_jerk = actual_jerk + h * (omega**2 * (command - actual_acc)
                                                     - 2 * options.resonance_damping * omega
                                                     * actual_jerk)
                    actual_acc = actual_acc + h * actual_jerk
                    acceleration = actual_acc - friction
                    q = q + qd * h + 0.5 * acceleration * h * h
                    qd = qd + acceleration * h
                continue
            acceleration = command - friction
            q = q + qd * dt + 0.5 * acceleration * dt * dt
            qd = qd + acceleration * dt
    position_error = positions - ref_q
    velocity_error = velocities - ref_qd
    after = grid >= 0.1
    h_a = plan.release.t_s + (motion.throw_start_s if motion is not None else 0.0)
    if options.release_window_s > 0.0:
        candidates = np.flatnonzero(np.abs(grid - h_a) <= options.release_window_s)
    else:
        candidates = [int(np.argmin(np.abs(grid - h_a)))]
    # The ball flies as planned: with the plan's ball (its drag) and air.
    misses = [landing_error(plan.robot, positions[k], velocities[k], plan.target_m,
                            plan.gravity_m_s2, plan.ball, plan.air, plan.h.flight_time_s)
              for k in candidates]
    release = candidates[int(np.argmin(misses))]
    miss = float(min(misses))
    return TrackingResult(
        t_s=grid, position_error_rad=position_error, velocity_error_rad_s=velocity_error,
        command_rad_s2=held, worst_after_rad=np.abs(position_error[after]).max(axis=0),
        worst_after_rad_s=np.abs(velocity_error[after]).max(axis=0),
        peak_command_rad_s2=np.abs(held).max(axis=0), landing_error_m=miss,
        release_t_s=float(grid[release]))
