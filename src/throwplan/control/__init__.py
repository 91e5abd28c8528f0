"""Tracking control: LMI-designed constrained state feedback per joint (paper Section V)."""

from throwplan.control.lmi import (
    JointDesign,
    UntrackablePlanError,
    design_joint,
    symmetric_input_bound,
)

__all__ = ["JointDesign", "UntrackablePlanError", "design_joint", "symmetric_input_bound"]
