"""Write a plan file, re-verify it densely as `throwplan check` does, then show that an
edited file fails: every stored quantity is checked against the others.

Run:  python examples/03_check_a_plan_file.py
"""

import json
import tempfile
from pathlib import Path

import throwplan as tp


def report(path: Path) -> None:
    check = tp.check_plan(tp.read_plan_json(path), rate_hz=10_000.0)
    print(f"{path.name}: {'PASSED' if check.passed else 'FAILED'}; landing error "
          f"{1000 * check.landing_error_m:.6f} mm; worst margins:")
    for name, (margin, index) in check.worst_margins.items():
        print(f"  {name:15s} {margin:+.4f} (joint or supply {index})")
    for problem in check.inconsistencies:
        print(f"  inconsistent: {problem}")


def main() -> None:
    folder = Path(tempfile.mkdtemp())
    plan = tp.plan_throw("powercube6", [1.2, 0.3, -0.6])
    tp.write_plan(plan, folder / "plan.json")
    report(folder / "plan.json")
    # Shorten the motion in h alone: the release state and the samples no longer fit it.
    data = json.loads((folder / "plan.json").read_text())
    data["h"]["duration_s"] *= 0.7
    (folder / "edited.json").write_text(json.dumps(data))
    report(folder / "edited.json")
    again = tp.read_plan(folder / "plan.json")
    print(f"read back: {again}")


if __name__ == "__main__":
    main()
