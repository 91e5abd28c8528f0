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


def _limit_lines(ax, limits, unit: str, symmetric: bool, names: str = "joints") -> None:
    """One dotted line (two when symmetric) per distinct limit value, its legend entry
    naming the joints (or supplies) it belongs to: coinciding limits are drawn once."""
    groups: dict[float, list[int]] = {}
    for index, value in enumerate(np.asarray(limits, dtype=float)):
        key = round(float(value), 9)
        groups.setdefault(key, []).append(index + 1)
    for style, (value, members) in zip((":", "-.", (0, (1, 3)), (0, (5, 5))) * 4,
                                       groups.items()):
        label = f"limit {'±' if symmetric else ''}{value:.4g} {unit} ({names} " \
                f"{', '.join(map(str, members))})"
        ax.axhline(value, color="0.35", ls=style, lw=0.9, label=label)
        if symmetric:
            ax.axhline(-value, color="0.35", ls=style, lw=0.9)


def plot_plan(plan: ThrowPlan, path: str | Path) -> None:
    """Joint positions, velocities and accelerations with their limits, motor and supply
    currents with theirs (Fig.-2 style); the release instant and the closest approach of
    the motion are marked and labelled.

    Requires matplotlib (extra ``viz``). The PNG is written atomically.
    """
    plt = _pyplot()
    tr = plan.trajectory
    robot = plan.robot
    t = tr.t_s
    fig, axes = plt.subplots(5, 1, figsize=(8.5, 12.5), sharex=True, constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    acceleration_limit = (plan.acceleration_limit_rad_s2
                          if plan.acceleration_limit_rad_s2 is not None
                          else robot.acceleration_limit_rad_s2)
    # The effort bound: motor currents, or |tau| on an arm without motors.
    load = robot.drive_load_of(tr.qd_rad_s, tr.joint_torque_nm)
    for j in range(6):
        c = colors[j % len(colors)]
        axes[0].plot(t, np.degrees(tr.q_rad[:, j]), color=c, label=f"joint {j + 1}")
        axes[1].plot(t, np.degrees(tr.qd_rad_s[:, j]), color=c)
        axes[2].plot(t, np.degrees(tr.qdd_rad_s2[:, j]), color=c)
        axes[3].plot(t, load[:, j], color=c)
    # Position limits only of the joints that get within a quarter of their range of one,
    # so that a wide range does not flatten the motion.
    lower, upper = np.degrees(robot.position_lower_rad), np.degrees(robot.position_upper_rad)
    q = np.degrees(tr.q_rad)
    near = (np.minimum(q.min(axis=0) - lower, upper - q.max(axis=0))
            < 0.25 * (upper - lower))
    for j in np.flatnonzero(near):
        c = colors[j % len(colors)]
        for value in (lower[j], upper[j]):
            axes[0].axhline(value, color=c, ls=":", lw=0.9)
    if near.any():
        axes[0].plot([], [], color="0.35", ls=":", lw=0.9,
                     label="position limits (joints " + ", ".join(
                         str(j + 1) for j in np.flatnonzero(near)) + ")")
    _limit_lines(axes[1], np.degrees(robot.velocity_limit_rad_s), "deg/s", True)
    _limit_lines(axes[2], np.degrees(acceleration_limit), "deg/s²", True)
    _limit_lines(axes[3], robot.drive_load.limit, robot.drive_load.unit, False)
    for k in range(tr.supply_current_a.shape[1]):
        c = colors[(6 + k) % len(colors)]
        axes[4].plot(t, tr.supply_current_a[:, k], color=c, ls="--", label=f"supply {k + 1}")
    _limit_lines(axes[4], robot.supply_current_limit_a, "A", False, names="supplies")
    if tr.supply_current_a.shape[1] == 0:
        axes[4].text(0.5, 0.5, "no power supplies: torque-limited joints", ha="center",
                     va="center", transform=axes[4].transAxes, color="0.4")
    for ax in axes:
        ax.axvline(plan.release.t_s, color="k", lw=1.0)
        ax.grid(alpha=0.3)
    axes[0].plot([], [], color="k", lw=1.0, label=f"release, t = {plan.release.t_s:.3f} s")
    if plan.collision is not None:
        # Mark the closest approach during the motion (the ball's later flight is off-axis).
        during = [c for c in plan.collision.by_category.values() if c.t_s <= t[-1]]
        if during:
            closest = min(during, key=lambda c: c.separation_m)
            for ax in axes:
                ax.axvline(closest.t_s, color="r", ls="--", lw=0.8)
            axes[0].plot([], [], color="r", ls="--", lw=0.8,
                         label=f"closest approach: {closest.first} / {closest.second}, "
                               f"{1000 * closest.separation_m:.0f} mm")
    axes[0].set_ylabel("position [deg]")
    axes[1].set_ylabel("velocity [deg/s]")
    axes[2].set_ylabel("acceleration [deg/s²]")
    axes[3].set_ylabel("motor current [A]" if robot.drive == "motor_current"
                       else "|joint torque| [N m]")
    axes[4].set_ylabel("supply current [A]")
    axes[4].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(fontsize=7, loc="best", ncol=2)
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


def plot_simulation(result, plan: ThrowPlan, path: str | Path) -> None:
    """The MuJoCo throw (:func:`throwplan.sim.simulate_in_mujoco`): joint tracking errors
    over the motion with the release instant, and the ball's path from the side and from
    above with the target and the landing point.

    Requires matplotlib (extra ``viz``). The PNG is written atomically.
    """
    plt = _pyplot()
    fig = plt.figure(figsize=(9.0, 8.0), constrained_layout=True)
    grid = fig.add_gridspec(2, 2)
    ax = fig.add_subplot(grid[0, :])
    for j in range(result.tracking_error_rad.shape[1]):  # a 7R plan's held joint too
        ax.plot(result.t_s, 1000.0 * result.tracking_error_rad[:, j], lw=1.0,
                label=f"joint {j + 1}")
    ax.axvline(result.release_t_s, color="k", ls="--", lw=0.8, label="weld off")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("q_ref - q [mrad]")
    ax.set_title(f"MuJoCo throw of {plan.robot.name}: landing error "
                 f"{1000 * result.landing_error_m:.2f} mm (ball '{result.ball.name}', "
                 f"{'air' if result.drag else 'vacuum'})")
    ax.legend(fontsize=7, ncol=4)
    path_m, target, landing = result.ball_path_m, plan.target_m, result.landing_point_m
    for k, (i, j, title) in enumerate(((0, 2, "side (x-z)"), (0, 1, "top (x-y)"))):
        ax = fig.add_subplot(grid[1, k])
        ax.plot(path_m[:, i], path_m[:, j], lw=1.2, label="ball")
        ax.plot(target[i], target[j], "x", ms=9, color="C3", label="target")
        ax.plot(landing[i], landing[j], "o", ms=5, mfc="none", color="k", label="landing")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(title)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.legend(fontsize=7)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def plot_reach_map(reach_map, path: str | Path, slices: int = 3) -> None:
    """Where the robot can throw: horizontal slices (x-y) of a reach map at up to
    ``slices`` heights, planned targets coloured by their objective, proven ones and
    searched ones marked apart.

    Requires matplotlib (extra ``viz``). The PNG is written atomically.
    """
    from throwplan.plan.reach_map import Reach

    plt = _pyplot()
    targets, reach = reach_map.targets_m, reach_map.reach
    heights = np.unique(np.round(targets[:, 2], 9))
    chosen = heights[np.unique(np.linspace(0, heights.size - 1, min(slices, heights.size))
                               .round().astype(int))]
    fig, axes = plt.subplots(1, chosen.size, figsize=(max(7.5, 4.6 * chosen.size + 1.2), 4.8),
                             constrained_layout=True, squeeze=False)
    planned = reach == Reach.PLANNED
    lo = np.nanmin(reach_map.objective) if planned.any() else 0.0
    hi = np.nanmax(reach_map.objective) if planned.any() else 1.0
    points = None
    for ax, height in zip(axes[0], chosen):
        at = np.abs(targets[:, 2] - height) < 1e-9
        for code, style in ((Reach.PROVEN_OUT_OF_REACH, {"marker": "s", "color": "0.25",
                                                          "label": "no: proven"}),
                            (Reach.NOT_FOUND, {"marker": "x", "color": "0.6",
                                               "label": "no plan found (no proof)"})):
            mask = at & (reach == code)
            ax.scatter(targets[mask, 0], targets[mask, 1], s=18, **style)
        mask = at & planned
        points = ax.scatter(targets[mask, 0], targets[mask, 1], c=reach_map.objective[mask],
                            cmap="viridis", vmin=lo, vmax=hi, s=22, label="planned")
        ax.plot(0.0, 0.0, "k+", ms=12, label="robot base")
        ax.set_title(f"z = {height:.3f} m")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="best")
    if points is not None:
        fig.colorbar(points, ax=list(axes[0]), label="objective J of the plan")
    counts = reach_map.counts()
    fig.suptitle(f"{reach_map.robot} in '{reach_map.scene}': {counts['planned']} planned, "
                 f"{counts['proven_out_of_reach']} proven out of reach, "
                 f"{counts['not_found']} without a plan, of {targets.shape[0]} targets",
                 fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def plot_tradeoff(tradeoff, path: str | Path) -> None:
    """The objective of the best throw against the landing tolerance it guarantees, one
    curve per release jitter (``throwplan.plan.tradeoff``): filled points are met, hollow
    ones not (the best nominal throw's objective, for reference), the star is the nominal
    plan at its own worst error.

    Args:
        tradeoff: A :class:`~throwplan.plan.tradeoff.Tradeoff`.
        path: PNG to write (atomically).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for k, jitter in enumerate(sorted(tradeoff.nominal_worst_m)):
        colour = f"C{k}"
        points = [p for p in tradeoff.points if p.jitter_s == jitter]
        met = [p for p in points if p.met]
        xs = [1000 * tradeoff.nominal_worst_m[jitter]] + [1000 * p.tolerance_m for p in met]
        ys = [tradeoff.nominal_objective] + [p.objective for p in met]
        ax.plot(xs, ys, "-o", color=colour, label=f"release within ±{1000 * jitter:g} ms")
        ax.plot(xs[:1], ys[:1], "*", color=colour, markersize=14)
        unmet = [p for p in points if not p.met]
        ax.plot([1000 * p.tolerance_m for p in unmet], [p.objective for p in unmet], "o",
                color=colour, markerfacecolor="none")
    ax.set_xscale("log")
    ax.set_xlabel("guaranteed landing tolerance E [mm]")
    ax.set_ylabel("objective J")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    target = np.round(tradeoff.target_m, 3).tolist()
    ax.set_title(f"the price of robustness, target {target} m (hollow: no throw meets E)")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def plot_cycle(cycle, path: str | Path) -> None:
    """A cycle from a start state (``throwplan.plan.cycle``): joint positions, velocities,
    accelerations and the drive load (currents or torques) over its whole time, against
    their limits, with its segments (approach, throw, return) shaded and named and the
    release instant marked.

    Args:
        cycle: A :class:`~throwplan.plan.cycle.CyclePlan` with a throw.
        path: PNG to write (atomically).
    """
    plt = _pyplot()
    if not cycle.segments:
        raise InputError("the cycle has no throw to plot", field="cycle")
    robot, samples = cycle.throw.robot, cycle.samples
    t = samples.t_s
    fig, axes = plt.subplots(4, 1, figsize=(9, 10.5), sharex=True, constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    series = ((np.degrees(samples.q_rad), "q [deg]", None),
              (np.degrees(samples.qd_rad_s), "qd [deg/s]", np.degrees(robot.velocity_limit_rad_s)),
              (np.degrees(samples.qdd_rad_s2), "qdd [deg/s^2]",
               np.degrees(cycle.throw.acceleration_limit_rad_s2)),
              (samples.drive_load, f"drive load [{robot.drive_load.unit}]",
               robot.drive_load.limit))
    for ax, (values, label, limits) in zip(axes, series):
        for j in range(6):
            ax.plot(t, values[:, j], color=colors[j % len(colors)], lw=1.0,
                    label=f"joint {j + 1}")
        if limits is not None:
            _limit_lines(ax, limits, "", symmetric=ax is not axes[-1])
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    shades = {"approach": "0.85", "throw": "#fde9c9", "return": "0.92"}
    release = cycle.segments[1].t_start_s + cycle.throw.release.t_s
    for ax in axes:
        for segment in cycle.segments:
            ax.axvspan(segment.t_start_s, segment.t_end_s, color=shades.get(segment.name, "0.9"),
                       alpha=0.6, lw=0)
        ax.axvline(release, color="k", ls="--", lw=0.8)
    for segment in cycle.segments:
        axes[0].annotate(segment.name, ((segment.t_start_s + segment.t_end_s) / 2, 1.01),
                         xycoords=("data", "axes fraction"), ha="center", va="bottom",
                         fontsize=8)
    axes[-1].set_xlabel("cycle time [s] (dashed: release)")
    axes[0].legend(fontsize=7, ncol=6, loc="lower left")
    fig.suptitle(f"cycle of {cycle.cycle_time_s:.3f} s ({cycle.objective} objective)",
                 fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())
