"""The ``throwplan`` command line.

Exit status: 0 success, 2 bad input (never a traceback for a user error).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from throwplan.errors import ThrowplanError
from throwplan.kinematics import AnalyticIK, ball_pose
from throwplan.robot import DEFAULT_ROBOT, load_robot

EXIT_OK = 0
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors use our exit status
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not finite")
    return value


def _cmd_info(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    print(robot.summary())
    q_sample = np.radians(args.q_deg)
    pose = ball_pose(robot, q_sample)
    solutions = AnalyticIK(robot).solve(pose)
    print(f"\nsample ball pose from q = {np.round(args.q_deg, 3).tolist()} deg:")
    print(f" position [m]: {np.round(pose[:3, 3], 4).tolist()}")
    valid = solutions.q_rad[0][solutions.valid[0]]
    print(f" {len(valid)} IK solutions within limits [deg]:")
    for q in valid:
        print("  " + " ".join(f"{v:8.2f}" for v in np.degrees(q)))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``throwplan`` command."""
    parser = _Parser(prog="throwplan", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    info = sub.add_parser("info", help="print the robot summary and solve IK for a sample pose")
    info.add_argument("--robot", default=DEFAULT_ROBOT, help="built-in robot name or YAML file")
    info.add_argument("--q-deg", nargs=6, type=_finite_float, metavar="Q",
                      default=[30.0, -60.0, -80.0, 20.0, 45.0, 10.0],
                      help="joint positions of the sample pose, degrees")
    info.set_defaults(run=_cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ThrowplanError as error:
        print(f"throwplan: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
