"""Figures in the spirit of the paper's Fig. 2: joint motion and currents of a plan."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from throwplan._atomic import write_bytes_atomic
from throwplan.errors import InputError, require
from throwplan.plan.result import ThrowPlan


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend (extra ``viz``)."""
    matplotlib = require("matplotlib", "viz", "plotting")
    matplotlib.use("Agg")
    return require("matplotlib.pyplot", "viz", "plotting")


def plot_plan(plan: ThrowPlan, path: str | Path) -> None:
    """Joint positions and velocities, motor and supply currents with limits; release marked.

    Requires matplotlib (extra ``viz``). The PNG is written atomically.
    """
    plt = _pyplot()
    tr = plan.trajectory
    robot = plan.robot
    t = tr.t_s
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True, constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j in range(6):
        c = colors[j % len(colors)]
        axes[0].plot(t, np.degrees(tr.q_rad[:, j]), color=c, label=f"joint {j + 1}")
        axes[1].plot(t, np.degrees(tr.qd_rad_s[:, j]), color=c)
        axes[1].axhline(np.degrees(robot.velocity_limit_rad_s[j]), color=c, ls=":", lw=0.8)
        axes[1].axhline(-np.degrees(robot.velocity_limit_rad_s[j]), color=c, ls=":", lw=0.8)
        axes[2].plot(t, tr.motor_current_a[:, j], color=c)
        axes[2].axhline(robot.motor_current_limit_a[j], color=c, ls=":", lw=0.8)
    for k in range(tr.supply_current_a.shape[1]):
        c = colors[(6 + k) % len(colors)]
        axes[3].plot(t, tr.supply_current_a[:, k], color=c, ls="--", label=f"supply {k + 1}")
        axes[3].axhline(robot.supply_current_limit_a[k], color=c, ls=":", lw=0.8)
    for ax in axes:
        ax.axvline(plan.release.t_s, color="k", lw=1.0)
        ax.grid(alpha=0.3)
    axes[0].text(plan.release.t_s, axes[0].get_ylim()[1], " release", va="top")
    if plan.collision is not None:
        # Mark the closest approach during the motion (the ball's later flight is off-axis).
        during = [c for c in plan.collision.by_category.values() if c.t_s <= t[-1]]
        if during:
            closest = min(during, key=lambda c: c.separation_m)
            for ax in axes[:2]:
                ax.axvline(closest.t_s, color="r", ls="--", lw=0.8)
            axes[1].text(closest.t_s, axes[1].get_ylim()[0],
                         f" closest: {closest.first}/{closest.second} "
                         f"{1000 * closest.separation_m:.0f} mm", color="r", va="bottom",
                         fontsize=8, ha="right" if closest.t_s > 0.6 * t[-1] else "left")
    axes[0].set_ylabel("position [deg]")
    axes[1].set_ylabel("velocity [deg/s]")
    axes[2].set_ylabel("motor current [A]")
    axes[3].set_ylabel("supply current [A]")
    axes[3].set_xlabel("time [s]")
    axes[0].legend(ncol=3, fontsize=8, loc="lower left")
    axes[3].legend(fontsize=8)
    axes[0].set_title(f"{robot.name}: throw to {np.round(plan.target_m, 3).tolist()} m "
                      f"({plan.status}, J = {plan.objective.total:.2f})")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def plot_knowledge_base(rows, path: str | Path, title: str = "") -> None:
    """Maps of a knowledge base: which targets have a complete solution, and the optimal
    motion duration H_s over the region (top view, and side view x-z).

    Args:
        rows: Stored solutions (``KnowledgeBase.solutions()``).
        path: PNG to write (atomically).
        title: Figure title.
    """
    plt = _pyplot()
    if not rows:
        raise InputError("the knowledge base holds no rows to plot")
    targets = np.array([row.target_m for row in rows])
    complete = np.array([row.complete for row in rows])
    duration = np.array([row.h[6] for row in rows])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), constrained_layout=True)
    for ax, (i, j, label) in zip(axes, ((0, 1, "y [m]"), (0, 2, "z [m]"))):
        ax.scatter(targets[~complete, i], targets[~complete, j], marker="x", color="0.5",
                   label="no complete solution")
        points = ax.scatter(targets[complete, i], targets[complete, j], c=duration[complete],
                            cmap="viridis", label="complete solution")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    fig.colorbar(points, ax=axes, label="optimal duration H_s [s]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title or f"{len(rows)} stored targets, {complete.sum()} complete")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def plot_tracking(result, release_t_s: float, path: str | Path) -> None:
    """Position and velocity tracking errors per joint over time, release marked (Fig. 3)."""
    plt = _pyplot()
    fig, axes = plt.subplots(6, 1, figsize=(8, 11), sharex=True, constrained_layout=True)
    for j, ax in enumerate(axes):
        ax.plot(result.t_s, result.position_error_rad[:, j], label="position error [rad]")
        ax.plot(result.t_s, result.velocity_error_rad_s[:, j], ls="--",
                label="velocity error [rad/s]")
        ax.axvline(release_t_s, color="k", lw=1.0)
        ax.axvline(0.1, color="0.6", lw=0.8, ls=":")
        ax.set_ylabel(f"joint {j + 1}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].set_title(f"tracking errors (landing error {1000 * result.landing_error_m:.1f} mm)")
    axes[-1].set_xlabel("time [s]")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())
