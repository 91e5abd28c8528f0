"""The tracking design of a whole plan: one verified LMI feedback per joint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from throwplan.control.lmi import JointDesign, design_joint, symmetric_input_bound
from throwplan.plan.result import ThrowPlan

DEFAULT_INITIAL_ERROR = (0.01, 0.05)
"""Default initial-error box (|e1| rad, |e2| rad/s): a few encoder steps and a CAN cycle's
worth of velocity error at start-up."""


@dataclass(frozen=True)
class TrackingDesign:
    """The six joints' designs for one plan.

    Attributes:
        joints: One JointDesign per joint.
        acceleration_range_rad_s2: The plan's [a_min, a_max] per joint, (6, 2).
        initial_error: (E1, E2) of the initial-error box.
    """

    joints: tuple[JointDesign, ...]
    acceleration_range_rad_s2: np.ndarray
    initial_error: tuple[float, float]

    @property
    def gains(self) -> np.ndarray:
        """K per joint, (6, 2)."""
        return np.array([joint.gain for joint in self.joints])


DEFAULT_TRACKING_DESIGN = "discrete"
"""The design the CLI and :func:`design_tracking` use unless told: the discrete-time one,
at the 17 ms CAN period the PowerCubes are commanded with (paper Section V)."""


def design_tracking(plan: ThrowPlan, kind: str = DEFAULT_TRACKING_DESIGN, period_s: float = 0.017,
                    initial_error: tuple[float, float] = DEFAULT_INITIAL_ERROR) -> TrackingDesign:
    """Design every joint's feedback for the plan (eqs. (10)-(13)).

    Raises:
        UntrackablePlanError: naming the joint whose plan leaves no input for feedback.
    """
    qdd = plan.trajectory.qdd_rad_s2
    a_min = np.minimum(qdd.min(axis=0), 0.0)
    a_max = np.maximum(qdd.max(axis=0), 0.0)
    v_max = plan.robot.acceleration_command_limit_rad_s2
    joints = []
    for j in range(6):
        u_max = symmetric_input_bound(v_max[j], a_min[j], a_max[j])
        try:
            joints.append(design_joint(u_max, *initial_error, kind=kind, period_s=period_s))
        except Exception as error:
            raise type(error)(f"joint {j + 1}: {error}") from None
    return TrackingDesign(tuple(joints), np.column_stack([a_min, a_max]), initial_error)
