"""Throws of 7R arms: the redundancy as a decision variable, by a held joint.

A 7R arm throws with one joint held still over the whole motion; its angle is the ninth
component of the release vector. For each value the arm is exactly a 6R arm
(:func:`~throwplan.robot.lock_joint`), on which the paper's method runs unchanged: the
release joint rates are that arm's J^-1 [v0; omega z_RF], i.e. on the 7R arm the
velocity J+ [v0; omega z_RF] + N zeta whose null-space part zeta makes the held joint's
rate zero (the criterion: the held joint does not move, so the throw is a 6R throw for
which the closed forms, the swept-volume collision proofs and the dense checks hold as
they are). The held joint's angle, the self-motion, is optimised over its range: a grid
of ``HOLD_GRID`` values from the middle outwards, then a golden-section refinement
between the best one's neighbours (``HOLD_REFINE`` plans). Until a throw is found each
value gets a full plan with fewer fallback starts (``SEARCH_OPTIONS``; the values beside
the middle also the SQP's stall rule, ``SIDE_SEARCH_OPTIONS``), and those beside it only
when the middle value's plan ended near feasible (``SIDE_SEARCH_VIOLATION``: a target
that far from any throw at mid-range is answered "no" after that plan); after that each
is a light plan warm-started from the best h so far (``WARM_OPTIONS``,
``REFINE_OPTIONS``).
The caps count starts and samples, not time: a plan is the same for a seed on any
machine. Held arms are built once per angle (:func:`held_arm`), each taking the 7R arm's
pair proofs, valid wherever the joint is held
(:func:`~throwplan.collision.model.hold_pair_proofs`). The search ends early at a throw
within ``FLOOR_GAP`` of the least J any release vector can have: no held value can
better it. Whenever the middle value's caps stopped its plan (``solver.starts_exhausted``,
or the caller's time limit), it is planned once more without them, so that the search
never finds less than holding the joint at mid-range, the common practice: a throw
wherever the practice has one, and none costlier. The held joint still carries the load:
its torque is computed densely from the 7R arm's inverse dynamics
(:func:`~throwplan.dynamics.inverse_dynamics`) for each plan that could be chosen, and a
plan over its limit is discarded.

Which joint is held follows the arm's class (``HELD_JOINT``): joint 3 of an S-R-S arm
(the iiwa), whose angle moves the elbow around the shoulder-wrist line and leaves a 6R
arm with a spherical wrist and a_1 = 0; joint 7 of a Panda-type arm, which leaves axes
1-3 and axes 5-6 meeting (:mod:`throwplan.kinematics.ik_shoulder`).
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np

from throwplan.collision.model import hold_pair_proofs
from throwplan.dynamics.rnea import inverse_dynamics
from throwplan.errors import InputError, UnsupportedKinematicsError
from throwplan.kinematics.ik_common import KinematicFamily
from throwplan.kinematics.ik_redundant import redundant_family
from throwplan.plan.optimize import RESTART_VIOLATION, at_floor
from throwplan.plan.result import PlanStatus
from throwplan.plan.sqp import STALL_VIOLATION
from throwplan.robot import Robot, lock_joint
from throwplan.robot.mdh_fit import rounding_hint

HOLD_GRID = 5
"""Values of the held joint planned first, evenly spread over its range."""
HOLD_REFINE = 4
"""Golden-section plans between the best grid value's neighbours."""
SEARCH_OPTIONS = {"collision_fallback_starts": 5, "second_rounds": 0}
"""Option caps of the middle value's 6R plan, the search's first: at most 5 fallback starts
after a near miss (of 20) and no second round (``PlannerOptions.second_rounds``), the
search's other values standing in for the rest (a value's uncapped "no" is slow:
docs/benchmarks.md). Caps count work, not time, so that a plan is the same on any machine
for a seed."""
SIDE_SEARCH_OPTIONS = {**SEARCH_OPTIONS, "stall_violation": STALL_VIOLATION}
"""Option caps of the other grid values' plans while no value has a throw: also the SQP's
stall rule (:data:`~throwplan.plan.sqp.STALL_VIOLATION`: a local run that stays far from
feasible without getting nearer ends there), which makes a "no" faster. Not the middle
value's: its plan is the mid-range practice's own, which the rule could make costlier
(it did for a Panda throw: docs/benchmarks.md)."""
WARM_OPTIONS = {"global_samples": 256, "local_starts": 1, "collision_fallback_starts": 2,
                "restart_samples": 0, "second_rounds": 0}
"""Option caps once a throw is found: each further value's plan is a local solve from the
best h so far (ranked with a few samples), which is where a neighbouring value's optimum
lies."""
REFINE_OPTIONS = {**WARM_OPTIONS, "slsqp_fallback_violation": 0.05}
"""Option caps of the refinement's plans, between the best grid value's neighbours: local
runs that stop at their iteration limit further than 0.05 from feasible (summed
normalised violation) end there, without SLSQP's rescue, which took half of a Panda
throw's planning time and rescued few such runs (docs/benchmarks.md, session 14). The
grid's plans keep the caller's (by default, rescues within 1.0 of feasible): there a
rescued run can move the search to another basin or find the only throw."""
SIDE_SEARCH_VIOLATION = RESTART_VIOLATION
"""The other held values are searched only when the middle value's plan, without a throw,
ended within this summed normalised violation of U (its closest partial solution's) of
feasible; further, the answer is "no" after that one plan, as the 6R planner answers a
target whose every start ended that far without its restart round."""
# Why: of 86 iiwa14 targets of bench_redundant.py (seeds 0 and 5) whose middle value had
# no throw, the 12 that another value solved had a middle violation of at most 0.092, and
# none of the 31 above 1.0 was solved; of the Panda's 34 (seed 0), one of the 18 above 1.0
# (at 1.16) was (docs/benchmarks.md).
HELD_JOINT = {KinematicFamily.SRS: 3, KinematicFamily.SPHERICAL_SHOULDER: 7}
"""The joint each 7R class holds (1-based)."""
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class HeldJoint:
    """The joint a 7R arm's throw holds still, and its load.

    Attributes:
        robot: The 7R arm.
        joint: The held joint, 1-based.
        position_rad: Where it is held (the release vector's ninth component).
        peak_torque_nm: The largest |torque| it carries over the motion (dense samples of
            the 7R arm's inverse dynamics).
        tried_rad: Every value the search planned, in order.
        search_wall_time_s: The whole search's wall time (the plan's ``solver`` holds the
            chosen value's 6R plan only).
    """

    robot: Robot
    joint: int
    position_rad: float
    peak_torque_nm: float
    tried_rad: tuple[float, ...] = ()
    search_wall_time_s: float = 0.0

    @property
    def joint_name(self) -> str:
        return self.robot.joint_names[self.joint - 1]

    @property
    def torque_margin(self) -> float:
        """1 - peak / limit (>= 0 within the limit)."""
        return 1.0 - self.peak_torque_nm / float(self.robot.joint_torque_limit_nm[self.joint - 1])

    def as_dict(self) -> dict[str, Any]:
        """The plan file's ``held_joint`` section (with the 7R arm's description)."""
        return {"robot": self.robot.name, "joint": self.joint, "joint_name": self.joint_name,
                "position_rad": self.position_rad,
                "position_deg": math.degrees(self.position_rad),
                "peak_torque_nm": self.peak_torque_nm,
                "torque_limit_nm": float(self.robot.joint_torque_limit_nm[self.joint - 1]),
                "torque_margin": self.torque_margin, "tried_rad": list(self.tried_rad),
                "search_wall_time_s": self.search_wall_time_s,
                "description": self.robot.description.model_dump()}


_HELD_ARMS: OrderedDict[tuple[str, int, float], Robot] = OrderedDict()
"""Held arms built so far, least recently used first (at most ``_HELD_ARMS_KEPT``): the
grid's values are the same for every target of an arm."""
_HELD_ARMS_KEPT = 32
_HELD_ARMS_LOCK = threading.Lock()


def held_arm(robot: Robot, joint: int, position_rad: float) -> Robot:
    """:func:`~throwplan.robot.lock_joint` of ``robot`` with its pair proofs
    (:func:`~throwplan.collision.model.hold_pair_proofs`), built once per description,
    joint and angle (building one costs about a light 6R plan's third)."""
    key = (robot.description_json, int(joint), float(position_rad))
    with _HELD_ARMS_LOCK:
        arm = _HELD_ARMS.get(key)
        if arm is not None:
            _HELD_ARMS.move_to_end(key)
    if arm is not None:
        hold_pair_proofs(arm, robot)  # again: the process keeps a bounded set of proofs
        return arm
    arm = lock_joint(robot, joint, position_rad)
    hold_pair_proofs(arm, robot)
    with _HELD_ARMS_LOCK:
        _HELD_ARMS[key] = arm
        while len(_HELD_ARMS) > _HELD_ARMS_KEPT:
            _HELD_ARMS.popitem(last=False)
    return arm


def held_joint_of(robot: Robot) -> int:
    """The joint a 7R arm's throws hold (1-based).

    Raises:
        UnsupportedKinematicsError: for an arm of no class with a held joint here.
    """
    family = redundant_family(robot)
    if family not in HELD_JOINT:
        raise UnsupportedKinematicsError(
            f"robot '{robot.name}' ({family.describe()}): no joint of it leaves, held, a 6R "
            "arm with a closed-form IK here; S-R-S (iiwa) and Panda-type arms are planned"
            + (f"; {hint}" if (hint := rounding_hint(robot)) else ""), field="joints", value=family.name, allowed="an S-R-S or Panda-type arm")
    return HELD_JOINT[family]


_HELD_ARM_FIELDS = ("mdh_alpha_rad", "mdh_a_m", "mdh_d_m", "mdh_theta_offset_rad",
                    "link_mass_kg", "link_com_m", "link_inertia_kg_m2",
                    "transform_ball_to_flange", "position_lower_rad", "position_upper_rad")


def held_arm_mismatch(robot: Robot, joint: int, position_rad: float, arm: Robot) -> str | None:
    """The first field in which ``arm`` is not ``robot`` with ``joint`` held at
    ``position_rad`` (to 1e-9), or None when it is."""
    expected = lock_joint(robot, joint, position_rad)
    for name in _HELD_ARM_FIELDS:
        if not np.allclose(getattr(expected, name), getattr(arm, name), rtol=0, atol=1e-9):
            return name
    return None


class FullStates(NamedTuple):
    """A 7R arm's joint states, (N, 7) each."""

    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray


def full_states(held: HeldJoint, q_rad, qd_rad_s, qdd_rad_s2) -> FullStates:
    """The 7R arm's states of the held arm's (N, 6): the held joint inserted, still."""
    j = held.joint - 1
    return FullStates(np.insert(np.asarray(q_rad, dtype=float), j, held.position_rad, axis=-1),
                      np.insert(np.asarray(qd_rad_s, dtype=float), j, 0.0, axis=-1),
                      np.insert(np.asarray(qdd_rad_s2, dtype=float), j, 0.0, axis=-1))


def held_peak_torque_nm(robot: Robot, joint: int, position_rad: float, q_rad, qd_rad_s,
                        qdd_rad_s2, gravity_m_s2) -> float:
    """max |tau_joint| over the held arm's samples (N, 6), by the 7R arm's dynamics."""
    states = full_states(HeldJoint(robot, joint, position_rad, 0.0), q_rad, qd_rad_s,
                         qdd_rad_s2)
    tau = inverse_dynamics(robot, states.q_rad, states.qd_rad_s, states.qdd_rad_s2, gravity_m_s2)
    return float(np.abs(tau[:, joint - 1]).max())


def plan_held(robot: Robot, target_m, plan_6r, held_at_rad: float | None = None,
              objective_floor: float = -math.inf):
    """A 7R arm's throw with its held joint optimised (or held at ``held_at_rad``).

    Args:
        robot: The 7R arm.
        target_m: The target, (3,).
        plan_6r: ``plan_6r(arm, warm_starts, caps)`` plans the throw of a 6R arm (the
            caller's options, scene, ball and target motion bound in) with the options in
            ``caps`` (a mapping of PlannerOptions fields) capped at those values.
        held_at_rad: Hold the joint here instead of searching (the fixed-redundancy
            baseline), within its limits.
        objective_floor: A lower bound on J over the release vectors' bounds
            (``ObjectiveWeights.floor``): the search ends at a throw within ``FLOOR_GAP``
            of it.

    Returns:
        The best ThrowPlan, its ``held_joint`` set; when no value gives a throw, the
        plan of the value whose throw failed the fewest constraints (not found).
    """
    started = time.perf_counter()
    joint = held_joint_of(robot)
    lower = float(robot.position_lower_rad[joint - 1])
    upper = float(robot.position_upper_rad[joint - 1])
    if held_at_rad is not None and not (math.isfinite(held_at_rad)
                                        and lower <= held_at_rad <= upper):
        raise InputError(f"held_at_rad = {held_at_rad}; joint {joint} of '{robot.name}' is held "
                         f"within [{lower}, {upper}] rad", field="held_at_rad",
                         value=held_at_rad, allowed=f"[{lower}, {upper}]")
    results: dict[float, Any] = {}  # each held value's 6R plan, held_joint set once checked

    def attempt(value: float, warm, caps: dict[str, Any]) -> Any:
        plan = plan_6r(held_arm(robot, joint, value), warm, caps)
        results[value] = plan
        return plan

    def checked(value: float) -> Any:
        """The value's plan with its held joint's torque computed (a dense 7R inverse
        dynamics, as costly as a warm 6R plan), discarded when over the limit. Only a plan
        that could be chosen is checked: one that would become the best so far, or the
        final choice."""
        plan = results[value]
        if plan.held_joint is not None:
            return plan
        peak = math.inf
        if plan.found:
            trajectory = plan.trajectory
            peak = held_peak_torque_nm(robot, joint, value, trajectory.q_rad,
                                       trajectory.qd_rad_s, trajectory.qdd_rad_s2,
                                       plan.gravity_m_s2)
        plan = replace(plan, held_joint=HeldJoint(robot, joint, value, peak))
        if plan.found and plan.held_joint.torque_margin < 0.0:
            plan = replace(plan, status=PlanStatus.INFEASIBLE,
                           reason=f"joint {joint} held at {math.degrees(value):.2f} deg carries "
                                  f"{peak:.1f} N m, over its {robot.joint_torque_limit_nm[joint - 1]:.1f}")
        results[value] = plan
        return plan

    def score(plan) -> float:
        return plan.objective.total if plan.found else math.inf

    def warm_of(plan):
        return np.asarray(plan.h)[None] if plan.found else None

    def floored(plan) -> bool:
        return at_floor(score(plan), objective_floor)

    far = None  # the middle value's violation, when it ended the search
    if held_at_rad is not None:
        attempt(float(held_at_rad), None, {})
    else:
        # The grid from its middle outwards, each plan warm-started from the best so far
        # (a neighbouring value's optimum is a near-optimal h: its h means the same).
        grid = [lower + (k + 0.5) * (upper - lower) / HOLD_GRID for k in range(HOLD_GRID)]
        order = sorted(range(HOLD_GRID), key=lambda k: abs(k - (HOLD_GRID - 1) / 2.0))
        best = None
        for k in order:
            plan = (attempt(grid[k], warm_of(best), WARM_OPTIONS) if best is not None
                    else attempt(grid[k], None,
                                 SEARCH_OPTIONS if k == order[0] else SIDE_SEARCH_OPTIONS))
            if k == order[0] and not plan.found:
                violation = plan.margins.summed_violation
                if violation > SIDE_SEARCH_VIOLATION:
                    far = violation
                    break
            if plan.found and (best is None or score(plan) < score(best)):
                plan = checked(grid[k])
                if plan.found:
                    best = plan
                    if floored(best):
                        break
        # Never short of the common practice: the middle value once more, uncapped, when
        # its cap stopped its capped plan (unless a throw at the floor is found already),
        # so that the search finds a throw whenever the practice does, and never a
        # costlier one (a Panda target of bench_redundant.py's 200 was 2.2 % costlier).
        middle = results[grid[order[0]]].solver
        if ((middle.time_limit_reached or middle.starts_exhausted)
                and (best is None or not floored(best))):
            plan = attempt(grid[order[0]], None, {})
            if plan.found and (best is None or score(plan) < score(best)):
                plan = checked(grid[order[0]])
                if plan.found:
                    best = plan
        if best is not None and not floored(best):
            # The refinement compares the values' objectives before their torque checks
            # (a held joint over its torque limit is rare; the final choice is checked).
            best_index = grid.index(best.held_joint.position_rad)
            a = grid[best_index - 1] if best_index > 0 else lower
            b = grid[best_index + 1] if best_index + 1 < HOLD_GRID else upper
            c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
            fc = score(attempt(c, warm_of(best), REFINE_OPTIONS))
            fd = score(attempt(d, warm_of(best), REFINE_OPTIONS))
            for _ in range(HOLD_REFINE - 2):
                if fc <= fd:
                    b, d, fd = d, c, fc
                    c = b - _GOLDEN * (b - a)
                    fc = score(attempt(c, warm_of(best), REFINE_OPTIONS))
                else:
                    a, c, fc = c, d, fd
                    d = a + _GOLDEN * (b - a)
                    fd = score(attempt(d, warm_of(best), REFINE_OPTIONS))
    tried = tuple(results)
    chosen = None
    for value in sorted((v for v in tried if results[v].found), key=lambda v: score(results[v])):
        if checked(value).found:
            chosen = results[value]
            break
    if chosen is None:
        chosen = checked(min(tried, key=lambda v: len(results[v].failing)))
        if far is not None:
            chosen = replace(chosen, reason=(
                f"{chosen.reason}; joint {joint} held at mid-range ends {far:.3g} from "
                f"feasible (summed violation, above {SIDE_SEARCH_VIOLATION:g}): no other "
                "held value was searched"))
    return replace(chosen, held_joint=replace(chosen.held_joint, tried_rad=tried,
                                              search_wall_time_s=time.perf_counter() - started))
