"""Plots of plans."""

from throwplan.viz.plot import plot_plan

__all__ = ["plot_plan"]
