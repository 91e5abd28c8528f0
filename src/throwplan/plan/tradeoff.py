"""The price of robustness for one target: the objective of the best throw against the
landing tolerance E it guarantees over release windows +-J (issue 19, item 4).

For each jitter J the nominal plan's own worst landing error over +-J is where the curve
starts (tightening nothing costs nothing); each tighter tolerance E is then planned with
the release window (J, E). A point whose window no throw meets is kept, marked unmet, so
the user sees where the curve ends.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from throwplan.errors import InputError
from throwplan.plan.optimize import PlannerOptions, plan_throw
from throwplan.throw.release_window import ReleaseWindow, check_window

DEFAULT_JITTERS_S = (0.002, 0.005, 0.010)
DEFAULT_TOLERANCE_FRACTIONS = (0.8, 0.6, 0.4, 0.25, 0.15, 0.08)
"""Tolerances tried, as fractions of the nominal plan's worst error over the window."""
MAX_POINTS = 200


class TradeoffPoint(NamedTuple):
    """One planned point: the window asked, whether a throw meets it, its objective J and
    its dense worst landing error over the window (the nominal plan's where unmet)."""

    jitter_s: float
    tolerance_m: float
    met: bool
    objective: float
    worst_error_m: float
    wall_time_s: float


class Tradeoff(NamedTuple):
    """The trade-off of one target.

    Attributes:
        target_m: The target (3,).
        nominal_found: Whether the target has a throw at all (without one: no points).
        reason: The nominal plan's reason.
        nominal_objective: J of the nominal plan.
        nominal_worst_m: Its worst landing error over each jitter's window, by jitter.
        points: Every planned point, by jitter then tolerance (descending).
    """

    target_m: np.ndarray
    nominal_found: bool
    reason: str
    nominal_objective: float
    nominal_worst_m: dict[float, float]
    points: list[TradeoffPoint]


def robustness_tradeoff(robot, target_m, jitters_s=DEFAULT_JITTERS_S, tolerances_m=None,
                        scene=None, options: PlannerOptions | None = None) -> Tradeoff:
    """Plan the target nominally, then with each window (J, E).

    Args:
        robot: The arm.
        target_m: The target (3,).
        jitters_s: The release jitters J.
        tolerances_m: The tolerances E for every J; None: ``DEFAULT_TOLERANCE_FRACTIONS``
            of the nominal plan's worst error over that J's window.
        scene: Obstacles (default: the built-in floor).
        options: Planner options (their ``release_window`` is replaced per point).

    Raises:
        InputError: for more than ``MAX_POINTS`` points.
    """
    options = options or PlannerOptions()
    jitters = [float(j) for j in jitters_s]
    if len(jitters) * len(tolerances_m or DEFAULT_TOLERANCE_FRACTIONS) > MAX_POINTS:
        raise InputError(f"at most {MAX_POINTS} points (jitters x tolerances) are planned",
                         field="tolerances_m")
    nominal = plan_throw(robot, target_m, options=replace(options, release_window=None),
                         scene=scene)
    if not nominal.found:
        return Tradeoff(nominal.target_m, False, nominal.reason, float("nan"), {}, [])
    worst = {}
    points = []
    for jitter in jitters:
        own = check_window(nominal.robot, nominal.spline, nominal.target_m,
                           nominal.gravity_m_s2, ReleaseWindow(jitter, 1.0)).worst_error_m
        worst[jitter] = own
        tolerances = (sorted(tolerances_m, reverse=True) if tolerances_m is not None else
                      [max(f * own, 1e-5) for f in DEFAULT_TOLERANCE_FRACTIONS])
        for tolerance in tolerances:
            window = ReleaseWindow(jitter, float(tolerance))
            plan = plan_throw(robot, target_m, options=replace(options, release_window=window),
                              scene=scene)
            check = plan.release_window
            points.append(TradeoffPoint(jitter, float(tolerance), bool(check and check.met),
                                        float(plan.objective.total),
                                        float(check.worst_error_m) if check else float("nan"),
                                        float(plan.solver.wall_time_s)))
    return Tradeoff(nominal.target_m, True, nominal.reason, float(nominal.objective.total),
                    worst, points)
