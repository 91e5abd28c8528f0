"""Plots of plans (matplotlib) and their 3D views in the browser (viser)."""

from throwplan.viz.plot import (
    plot_cycle,
    plot_knowledge_base,
    plot_plan,
    plot_reach_map,
    plot_simulation,
    plot_tracking,
    plot_tradeoff,
)
from throwplan.viz.viewer import (
    knowledge_base_html,
    plan_html,
    serve_knowledge_base,
    serve_plan,
    view,
    view_knowledge_base,
    view_reach_map,
)

__all__ = [
    "knowledge_base_html",
    "plot_cycle",
    "plan_html",
    "plot_knowledge_base",
    "plot_plan",
    "plot_reach_map",
    "plot_simulation",
    "plot_tracking",
    "plot_tradeoff",
    "serve_knowledge_base",
    "serve_plan",
    "view",
    "view_knowledge_base",
    "view_reach_map",
]
