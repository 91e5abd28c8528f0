"""Benchmark: throws robust to the release instant (issue 19, items 3 and 5).

Seeded random targets (bench_sim.py's region), each planned nominally and with the
release window (J, E) (``PlannerOptions(release_window=ReleaseWindow(J, E))``), in the
same run. Reported over the targets with a nominal plan:

* how many get a robust plan (its dense window check met), the median ratio of its
  objective to the nominal one, and the median ratio of the planning times;
* the worst landing error over +-J of the nominal and of the robust plans (dense check,
  drag-free flight from the spline's state): median, p90, max;
* with ``--mujoco`` (the default): both plans thrown in MuJoCo (a tennis ball's mass,
  no air) ``--releases`` times each, released at instants drawn uniformly in +-J around
  h_a (the plan's release command issued J early, the gripper's delay drawn in
  [0, 2 J]): p50 / p95 / max landing error of each, side by side. MuJoCo switches the
  weld on its 1 ms steps: the realised offsets are reported too.

Run:  python bench/bench_robust.py [--n 60] [--jitter-ms 5] [--tolerance-mm 5]
      [--releases 10] [--no-mujoco]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from throwplan.plan import PlannerOptions, plan_throw  # noqa: E402
from throwplan.robot import load_robot  # noqa: E402
from throwplan.throw import ReleaseWindow  # noqa: E402
from throwplan.throw.release_window import check_window  # noqa: E402

REGION_LOW = np.array([0.6, -1.2, -1.0])
REGION_HIGH = np.array([1.4, 1.2, 0.0])


def _spread(name: str, values_m) -> str:
    mm = 1000 * np.asarray(values_m)
    return (f"  {name:34s} median {np.median(mm):6.2f} mm, p90 {np.percentile(mm, 90):6.2f}, "
            f"p95 {np.percentile(mm, 95):6.2f}, max {mm.max():6.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="powercube6")
    parser.add_argument("--n", type=int, default=60, help="targets")
    parser.add_argument("--jitter-ms", type=float, default=5.0)
    parser.add_argument("--tolerance-mm", type=float, default=5.0)
    parser.add_argument("--releases", type=int, default=10, help="MuJoCo throws per plan")
    parser.add_argument("--no-mujoco", action="store_true")
    args = parser.parse_args()
    robot = load_robot(args.robot)
    window = ReleaseWindow(args.jitter_ms / 1000.0, args.tolerance_mm / 1000.0)
    plan_throw(robot, [1.0, 1.0, -1.0], options=PlannerOptions(release_window=window))
    rng = np.random.default_rng(29)
    targets = rng.uniform(REGION_LOW, REGION_HIGH, size=(args.n, 3))
    rows = []
    for seed, target in enumerate(targets):
        start = time.perf_counter()
        nominal = plan_throw(robot, target, options=PlannerOptions(seed=seed))
        nominal_s = time.perf_counter() - start
        if not nominal.found:
            continue
        start = time.perf_counter()
        robust = plan_throw(robot, target,
                            options=PlannerOptions(seed=seed, release_window=window))
        robust_s = time.perf_counter() - start
        own = check_window(robot, nominal.spline, nominal.target_m, nominal.gravity_m_s2,
                           window)
        rows.append((nominal, robust, nominal_s, robust_s, own))
    met = [r for r in rows if r[1].release_window.met]
    print(f"robot {args.robot}, window ±{args.jitter_ms:g} ms, tolerance {args.tolerance_mm:g} "
          f"mm: {len(rows)} of {args.n} targets have a nominal plan")
    print(f"  nominal plans already within the tolerance: "
          f"{sum(r[4].met for r in rows)} of {len(rows)}")
    print(f"  robust plans: {len(met)} of {len(rows)} ({100 * len(met) / len(rows):.0f} %)")
    if met:
        ratio = [r[1].objective.total / r[0].objective.total for r in met]
        print(f"  objective robust / nominal: median {np.median(ratio):.4f}, max "
              f"{max(ratio):.4f} (the changed ones: "
              f"{sum(abs(x - 1) > 1e-6 for x in ratio)})")
    times = [r[3] / r[2] for r in rows]
    print(f"  planning time: nominal median {1000 * np.median([r[2] for r in rows]):.1f} ms, "
          f"robust (nominal search included) {1000 * np.median([r[3] for r in rows]):.1f} ms; "
          f"ratio median {np.median(times):.2f}")
    print(_spread("nominal, worst over the window", [r[4].worst_error_m for r in rows]))
    print(_spread("robust, worst over the window", [r[1].release_window.worst_error_m
                                                    for r in met]))
    if args.no_mujoco or not met:
        return
    from throwplan.sim import MujocoThrowOptions, simulate_in_mujoco

    jitter_ms = args.jitter_ms
    errors = {"nominal": [], "robust": []}
    offsets = []
    for nominal, robust, *_ in met:
        for name, plan in (("nominal", nominal), ("robust", robust)):
            early = plan.with_gripper_delay(window.jitter_s)
            for delay in rng.uniform(0.0, 2.0 * jitter_ms, size=args.releases):
                result = simulate_in_mujoco(early, MujocoThrowOptions(gripper_delay_ms=delay))
                errors[name].append(result.landing_error_m)
                offsets.append(result.release_t_s - plan.release.t_s)
    print(f"MuJoCo: {len(met)} targets x {args.releases} releases drawn in ±{jitter_ms:g} ms "
          f"(realised offsets {1000 * min(offsets):+.1f} .. {1000 * max(offsets):+.1f} ms)")
    for name in ("nominal", "robust"):
        print(_spread(f"{name} plans in MuJoCo", errors[name]))


if __name__ == "__main__":
    main()
