"""Tracking control: LMI-designed constrained state feedback per joint (paper Section V)."""

from throwplan.control.design import TrackingDesign, design_tracking
from throwplan.control.simulate import SimulationOptions, TrackingResult, simulate_tracking
from throwplan.control.lmi import (
    JointDesign,
    UntrackablePlanError,
    design_joint,
    symmetric_input_bound,
)

__all__ = [
    "JointDesign",
    "SimulationOptions",
    "TrackingDesign",
    "TrackingResult",
    "UntrackablePlanError",
    "design_joint",
    "design_tracking",
    "simulate_tracking",
    "symmetric_input_bound",
]
