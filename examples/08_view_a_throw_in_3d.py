"""Plan the paper's throw and write its 3D view: one HTML file that opens in any browser,
offline, and plays the arm, the ball's flight and the closest approaches.

Run:  python examples/08_view_a_throw_in_3d.py   (then open the printed file)
"""

import tempfile
from pathlib import Path

import throwplan as tp


def main() -> None:
    plan = tp.plan_throw(tp.load_robot("powercube6"), [1.0, 1.0, -1.0])
    written = tp.view(plan, Path(tempfile.mkdtemp()) / "throw.html")
    print(f"{plan.status.value}: J = {plan.objective.total:.3f}; 3D view in {written.path} "
          f"({written.size_bytes / 1e6:.2f} MB, {written.frames} frames, self-contained)")
    for category, contact in plan.collision.by_category.items():
        print(f"  closest {category}: {contact.first} / {contact.second} "
              f"{1000 * contact.separation_m:.1f} mm at t = {contact.t_s:.3f} s")


if __name__ == "__main__":
    main()
