"""The layouts the throw kernels share with their callers, each defined once here.

* **The columns of U(h)**: the normalised margins of constraints (2)-(8), one row per
  candidate. Six per-joint groups of six columns (``PER_JOINT_GROUPS``, in that order from
  column 0), then one column per supply, then the conditioning margin, then the reach
  margin: ``MarginLayout(n_supplies)`` names every column.
* **The named structures passed between Python and the compiled code**
  (``ThrowConstants``, ``KernelInputs``, ``ThrowOutputs``, ``KernelWorkspace``,
  ``ChunkWorkspace``): named tuples, which Numba types field by field, so that a kernel
  reads ``constants.mass`` rather than the 17th element of a tuple. A call from Python
  hands them over as plain tuples of the same fields (:func:`plain_inputs`,
  ``tuple(outputs)``), which the Python-facing kernel names again on entry: Numba
  unboxes nested named tuples at about twice the cost of plain ones, which the
  optimisers' small batches would feel (docs/benchmarks.md).
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np

WINDOW_COLUMNS = 2
"""Columns a release window adds to U(h) (:mod:`throwplan.throw.release_window`)."""
WINDOW_NAMES = ("release_window_late", "release_window_early")


class KernelStatus(IntEnum):
    """Status of one evaluated candidate (``ThrowEvaluation.status`` holds the codes)."""

    OK = 0
    """Evaluated on a regular IK branch within the joint limits."""
    UNREACHABLE = 1
    """The release pose is outside the workspace: nothing but the reach margin."""
    NO_IK_WITHIN_LIMITS = 2
    """Reachable only outside the joint limits: evaluated on the least-violating branch."""
    SINGULAR = 3
    """Every reachable branch's Jacobian is too badly conditioned."""
    NO_FLIGHT = 4
    """With drag, no release velocity was found that lands the ball on the target in the
    flight time (:mod:`throwplan.throw.flight`): nothing is evaluated."""

PER_JOINT_GROUPS = ("position_upper", "position_lower", "velocity", "acceleration", "jerk",
                    "motor_current")
"""Margin groups with one column per joint, in the order of U(h)."""

POSITION_UPPER, POSITION_LOWER, VELOCITY, ACCELERATION, JERK, MOTOR_CURRENT = (
    0, 6, 12, 18, 24, 30)
"""First column of each per-joint group (joint j at + j - 1)."""
KINEMATIC_COLUMNS = 30
"""Constraints (2)-(6), columns 0-29: positions, velocities, accelerations, jerks."""
SUPPLY_CURRENT = 36
"""First supply-current column (supply k at + k - 1)."""


class MarginLayout(NamedTuple):
    """The columns of U(h) for a robot with ``n_supplies`` supplies.

    The sixth per-joint group bounds the joints' effort: ``motor_current`` for motors
    (eq. (9)), ``torque`` for torque-limited joints (``drive``, a
    :class:`~throwplan.robot.DriveModel` value); the columns are the same.
    """

    n_supplies: int
    drive: str = "motor_current"
    window: bool = False
    """Whether a release window adds its two columns after the reach margin
    (:mod:`throwplan.throw.release_window`)."""

    @property
    def per_joint_groups(self) -> tuple[str, ...]:
        """The six per-joint groups' names, in column order."""
        return PER_JOINT_GROUPS[:-1] + (self.drive,)

    @property
    def supply_current(self) -> slice:
        return slice(SUPPLY_CURRENT, SUPPLY_CURRENT + self.n_supplies)

    @property
    def conditioning(self) -> int:
        return SUPPLY_CURRENT + self.n_supplies

    @property
    def reach(self) -> int:
        return SUPPLY_CURRENT + self.n_supplies + 1

    @property
    def release_window(self) -> slice:
        """The window's columns, late then early (empty without a window)."""
        first = SUPPLY_CURRENT + self.n_supplies + 2
        return slice(first, first + (WINDOW_COLUMNS if self.window else 0))

    @property
    def width(self) -> int:
        """Number of columns of U(h)."""
        return SUPPLY_CURRENT + self.n_supplies + 2 + (WINDOW_COLUMNS if self.window else 0)

    def group(self, name: str) -> slice:
        """The six columns of a per-joint group.

        Raises:
            KeyError: naming the groups of this layout when ``name`` is none of them.
        """
        groups = self.per_joint_groups
        if name not in groups:
            raise KeyError(f"no per-joint margin group {name!r}; the groups are {groups}")
        return slice(6 * groups.index(name), 6 * groups.index(name) + 6)

    def names(self) -> tuple[str, ...]:
        """Every column's name, 1-based as joints and supplies are numbered: velocity[3]."""
        return tuple([f"{g}[{j + 1}]" for g in self.per_joint_groups for j in range(6)]
                     + [f"supply_current[{k + 1}]" for k in range(self.n_supplies)]
                     + ["conditioning", "reach"]
                     + (list(WINDOW_NAMES) if self.window else []))


class ThrowConstants(NamedTuple):
    """What the throw kernel reads of the robot and the model options.

    Attributes:
        ca, sa, a, d, offset: MDH cos/sin alpha, a, d (m) and theta offset (rad), (6,).
        t_ball: T_ball, the ball frame in the flange frame, (4, 4).
        lower, upper: Joint position limits, rad, (6,).
        velocity, acceleration, jerk: Limits of (4)-(6) (acceleration less the feedback
            headroom), (6,).
        k_b, k_m: Eq. (9)'s current coefficients, (6,).
        motor_limit: Motor current limits, A, (6,).
        feeds: Which motors each supply feeds, bool (n_supplies, 6).
        supply_limit: Supply current limits, A, (n_supplies,).
        mass, com, inertia: Link masses (6,), centres of mass (6, 3), inertias (6, 3, 3).
        gravity: Gravity in the base frame for the dynamics, (3,).
        kappa_max: Largest admissible Frobenius condition number of J(q_r).
        n_samples: Whole-motion samples per spline segment.
        exact: True: the whole-motion current maximum decides; False: the quick check.
    """

    ca: np.ndarray
    sa: np.ndarray
    a: np.ndarray
    d: np.ndarray
    offset: np.ndarray
    t_ball: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    k_b: np.ndarray
    k_m: np.ndarray
    motor_limit: np.ndarray
    feeds: np.ndarray
    supply_limit: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    kappa_max: float
    n_samples: int
    exact: bool


class KernelInputs(NamedTuple):
    """The constant inputs of one throw problem's kernel calls, every array read-only
    (:func:`throwplan._arrays.read_only`: one kernel type whatever the arrays' source).

    Attributes:
        centre: Release centre c, (3,).
        target: Target p_tr, (3,).
        gravity: Gravity of the ball's flight, (3,).
        ik: The IK solver's constants (:class:`throwplan.kinematics.ik.IKConstants`).
        constants: :class:`ThrowConstants`.
        weights: k_T, k_B, k_J, (3,).
        penalty: Added to J where the release state cannot be evaluated.
        drag: The ball's drag (:func:`throwplan.throw.flight.kernel_drag`: the fields of
            its :class:`~throwplan.throw.flight.FlightDrag`, or () for the drag-free
            closed form).
        window: The release window (J s, E m), or () for none
            (:mod:`throwplan.throw.release_window`).
        motion: The target's motion (v m/s (3,), delay s): each candidate aims at the
            target's point at its catch instant (:mod:`throwplan.throw.target`).
    """

    centre: np.ndarray
    target: np.ndarray
    gravity: np.ndarray
    ik: tuple
    constants: ThrowConstants
    weights: np.ndarray
    penalty: float
    drag: tuple
    window: tuple
    motion: tuple


class ThrowOutputs(NamedTuple):
    """What one kernel call writes for a batch of N candidates (see ``ThrowEvaluation``).

    Attributes:
        ball_position, ball_velocity: p0 and v0, (N, 3).
        rotation: The release frame's columns, (N, 3, 3).
        n_valid_ik: IK candidates within the limits, int64 (N,).
        status: ``KernelStatus`` codes, int8 (N,).
        branch: Chosen IK candidate slot, int64 (N,) (-1: unreachable).
        q_release, qd_release: q_r and qd_r, (N, 6).
        condition_number: Frobenius condition number of J(q_r), (N,).
        margins: U(h), (N, ``MarginLayout.width``).
        quick_currents: Motor then supply currents at h_a, (N, 6 + n_supplies).
        peak_motor_current, peak_supply_current: (N, 6), (N, n_supplies).
        objective: J(h), (N,).
        objective_terms: k_T H_s, k_B d_r, k_J jerk term, (N, 3).
    """

    ball_position: np.ndarray
    ball_velocity: np.ndarray
    rotation: np.ndarray
    n_valid_ik: np.ndarray
    status: np.ndarray
    branch: np.ndarray
    q_release: np.ndarray
    qd_release: np.ndarray
    condition_number: np.ndarray
    margins: np.ndarray
    quick_currents: np.ndarray
    peak_motor_current: np.ndarray
    peak_supply_current: np.ndarray
    objective: np.ndarray
    objective_terms: np.ndarray


def plain_inputs(inputs: KernelInputs) -> tuple:
    """KernelInputs as the plain nested tuple the Python-facing kernel takes (the same
    fields in the same order; see the module docstring for why)."""
    return (inputs.centre, inputs.target, inputs.gravity, tuple(inputs.ik),
            tuple(inputs.constants), inputs.weights, inputs.penalty, tuple(inputs.drag),
            tuple(inputs.window), tuple(inputs.motion))


def plain_workspace(workspace: KernelWorkspace) -> tuple:
    """A KernelWorkspace as a plain nested tuple (the same fields in the same order)."""
    return (tuple(workspace.ik), workspace.pose, workspace.z_rf, workspace.q_candidates,
            workspace.flags, workspace.reach, tuple(workspace.chunk), workspace.flight_block,
            workspace.flight_solved, tuple(workspace.window), workspace.aim)


def empty_outputs(n: int, n_supplies: int, window_columns: int = 0) -> ThrowOutputs:
    """Uninitialised :class:`ThrowOutputs` for n candidates (U with ``window_columns``
    more columns for a release window)."""
    # Positional, and no MarginLayout: the optimisers call this for every small batch.
    empty, int64 = np.empty, np.int64
    return ThrowOutputs(
        empty((n, 3)), empty((n, 3)), empty((n, 3, 3)), empty(n, dtype=int64),
        empty(n, dtype=np.int8), empty(n, dtype=int64), empty((n, 6)), empty((n, 6)),
        empty(n), empty((n, SUPPLY_CURRENT + n_supplies + 2 + window_columns)),
        empty((n, 6 + n_supplies)),
        empty((n, 6)), empty((n, n_supplies)), empty(n), empty((n, 3)))


class ChunkWorkspace(NamedTuple):
    """Scratch of the branch evaluation of one chunk of poses (``_kernel``).

    Attributes:
        branch_block, twin_block: Lane blocks of the branches and of the wrist twins.
        sample_block: Lane block of the whole-motion samples.
        block_pose, block_slot: Pose and slot of each lane of the branch block, (LANES,).
        twin_block_pose, twin_block_slot: The same for the twin block, (LANES,).
        twin_pose, twin_slot, twin_source: Every twin of a sweep: its pose, slot and the
            lane of its partner.
        slot_lane: The lane of each slot of the current pose, (n_candidates,).
        lane_pose, lane_slot: Pose and slot of every branch of a sweep.
        best_score: The branch choice's best score per pose.
        has_current: Whether the chosen branch's quick currents are known, per pose.
        stream: Currents of the sample stream, (6 + n_supplies, chunk * 2 * n_samples).
        stream_start: First stream sample of each pose.
        samples: One segment's currents, (6 + n_supplies, n_samples).
        jac, rhs, qd, tau, current, kinematic, lu, perm, y: Scalar scratch of one branch.
    """

    branch_block: np.ndarray
    twin_block: np.ndarray
    sample_block: np.ndarray
    block_pose: np.ndarray
    block_slot: np.ndarray
    twin_block_pose: np.ndarray
    twin_block_slot: np.ndarray
    twin_pose: np.ndarray
    twin_slot: np.ndarray
    twin_source: np.ndarray
    slot_lane: np.ndarray
    lane_pose: np.ndarray
    lane_slot: np.ndarray
    best_score: np.ndarray
    has_current: np.ndarray
    stream: np.ndarray
    stream_start: np.ndarray
    samples: np.ndarray
    jac: np.ndarray
    rhs: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    current: np.ndarray
    kinematic: np.ndarray
    lu: np.ndarray
    perm: np.ndarray
    y: np.ndarray


class KernelWorkspace(NamedTuple):
    """Scratch of one kernel call, reusable across calls of up to ``chunk`` poses.

    Attributes:
        ik: The IK solver's workspace.
        pose: Ball poses of a chunk, (chunk, 4, 4).
        z_rf: Release z axes of a chunk, (chunk, 3).
        q_candidates: IK candidates, (chunk, n_candidates, 6).
        flags: IK flags, uint8 (chunk, n_candidates).
        reach: IK reach margins, (chunk,).
        chunk: :class:`ChunkWorkspace`.
        flight_block, flight_solved: Scratch of the drag flight's release velocities
            (:func:`throwplan.throw.flight.solve_release_velocities`).
        window: Scratch of the release window's margins
            (:func:`throwplan.throw.release_window.window_scratch`).
        aim: The catch point each candidate of a chunk aims at, (chunk, 3).
    """

    ik: tuple
    pose: np.ndarray
    z_rf: np.ndarray
    q_candidates: np.ndarray
    flags: np.ndarray
    reach: np.ndarray
    chunk: ChunkWorkspace
    flight_block: np.ndarray
    flight_solved: np.ndarray
    window: tuple
    aim: np.ndarray
