"""Benchmark: writing a plan's 3D view (HTML) — time and file size.

Seeded random feasible targets, planned at 1 kHz with collision checking (the default
scene). Each plan's view is written at the viewer's default display rate (100 Hz, see
throwplan.viz.frames) and, as the baseline in the same run, as a full replay of the
plan's 1 kHz rate. Reported: median and max time of ``throwplan.viz.view`` (the viser
server started for the recording included) and file sizes, and the ratios of the
default to the replay. The first view of the process (the import of viser, the first
server) is timed apart.

Run:  python bench/bench_view.py [--robot powercube6] [--n 20]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from throwplan.plan import PlannerOptions, plan_throw
from throwplan.robot import load_robot
from throwplan.viz import view
from throwplan.viz.frames import DEFAULT_FRAME_RATE_HZ

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.6, 1.2, 0.0])
REPLAY_RATE_HZ = 1000.0


def _write(plan, path: Path, rate_hz: float) -> tuple[float, int]:
    start = time.perf_counter()
    view(plan, path, rate_hz=rate_hz)
    return time.perf_counter() - start, path.stat().st_size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n", type=int, default=20, help="feasible plans")
    args = parser.parse_args()
    robot = load_robot(args.robot)
    rng = np.random.default_rng(23)
    plans = []
    while len(plans) < args.n:
        plan = plan_throw(robot, rng.uniform(REGION_LOW, REGION_HIGH),
                          options=PlannerOptions(seed=len(plans), rate_hz=1000.0))
        if plan.found:
            plans.append(plan)
    folder = Path(tempfile.mkdtemp())
    first_s, _ = _write(plans[0], folder / "first.html", DEFAULT_FRAME_RATE_HZ)
    rows = []
    for k, plan in enumerate(plans):
        default = _write(plan, folder / f"{k}.html", DEFAULT_FRAME_RATE_HZ)
        replay = _write(plan, folder / f"{k}_replay.html", REPLAY_RATE_HZ)
        rows.append((default, replay, float(plan.spline.duration_s[0]),
                     plan.release.t_s + plan.h.flight_time_s))
    t_default = [r[0][0] for r in rows]
    t_replay = [r[1][0] for r in rows]
    size_default = [r[0][1] / 1e6 for r in rows]
    size_replay = [r[1][1] / 1e6 for r in rows]
    shown = [max(r[2], r[3]) for r in rows]
    print(f"robot {args.robot}, {len(plans)} feasible plans at 1 kHz, viewed for "
          f"{statistics.median(shown):.2f} s median (max {max(shown):.2f} s)")
    print(f"first view of the process (viser import, first server): {first_s:.2f} s")
    for name, times, sizes in (("default 100 Hz", t_default, size_default),
                               ("1 kHz replay (baseline)", t_replay, size_replay)):
        print(f"  {name:24s} time median {statistics.median(times):.3f} s, max "
              f"{max(times):.3f} s; size median {statistics.median(sizes):.2f} MB, max "
              f"{max(sizes):.2f} MB")
    print(f"  default / replay: time {statistics.median(t_default) / statistics.median(t_replay):.2f}x, "
          f"size {statistics.median(size_default) / statistics.median(size_replay):.2f}x")
    shutil.rmtree(folder)


if __name__ == "__main__":
    main()
