"""Rigid-body dynamics of the arm."""

from throwplan.dynamics.rnea import GRAVITY_M_S2, inverse_dynamics

__all__ = ["GRAVITY_M_S2", "inverse_dynamics"]
