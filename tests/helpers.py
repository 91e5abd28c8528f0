"""Helpers shared by the tests."""

import copy
from importlib import resources

import numpy as np
import yaml


def random_configurations(robot, n, seed):
    """Seeded uniform joint positions within the limits, array (n, 6)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.position_lower_rad, robot.position_upper_rad, size=(n, 6))


def default_description_mapping():
    """A fresh, mutable copy of the built-in powercube6 description as parsed YAML."""
    text = (resources.files("throwplan.robot") / "data" / "powercube6.yaml").read_text()
    return copy.deepcopy(yaml.safe_load(text))


def eaik_twin(robot):
    """eaik's model of the arm (its joint axes and offsets at q = 0, the H-P form), and
    the fixed transform from its end frame to frame 6."""
    from eaik.IK_HP import HPRobot

    from throwplan.kinematics import link_frames

    frames = link_frames(robot, np.zeros(6))
    axes = np.array([f[:3, 2] for f in frames])
    points = np.array([f[:3, 3] for f in frames])
    twin = HPRobot(axes, np.vstack([points[:1], np.diff(points, axis=0), np.zeros((1, 3))]))
    return twin, np.linalg.inv(twin.fwdKin(np.zeros(6))) @ frames[5]


def eaik_solutions_missing(robot, solutions, poses, tol_rad=1e-6):
    """(found, missing): eaik's exact solutions of the ball poses (N, 4, 4), and how many
    of them are not among the candidates of ``solutions`` that are not unreachable
    (angles compared wrapped to one turn)."""
    from throwplan.kinematics.ik import UNREACHABLE

    twin, fix = eaik_twin(robot)
    frame6 = poses @ np.linalg.inv(robot.transform_ball_to_flange)
    reached = (solutions.flags & UNREACHABLE) == 0
    found = missing = 0
    for k, result in enumerate(twin.IK_batched(frame6 @ np.linalg.inv(fix), 1)):
        for solution, least_squares in zip(result.Q, result.is_LS):
            if least_squares:
                continue
            found += 1
            gap = np.abs((solutions.q_rad[k] - solution + np.pi) % (2 * np.pi) - np.pi)
            gap = gap.max(axis=1)
            gap[~reached[k]] = np.inf
            missing += gap.min() > tol_rad
    return found, missing


def reached_candidates_reproduce(robot, solutions, poses, tol=1e-9):
    """Every candidate not flagged unreachable (nor singular) reproduces its ball pose
    to ``tol``: the largest error, and the candidates within reach, bool (N, S)."""
    from throwplan.kinematics import ball_pose
    from throwplan.kinematics.ik import UNREACHABLE

    reached = (solutions.flags & UNREACHABLE) == 0
    n, s, _ = solutions.q_rad.shape
    reproduced = ball_pose(robot, solutions.q_rad.reshape(-1, 6)).reshape(n, s, 4, 4)
    error = np.abs(reproduced - poses[:, None]).max(axis=(2, 3))
    return float(error[reached & ~solutions.singular].max()), reached


SEVEN_JOINT_ARMS = {
    "panda": ("cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf",
              "panda_link0", "panda_hand_tcp"),
    "iiwa14": (None, "iiwa_link_0", "iiwa_link_ee"),
}
"""The built-in 7R arms: the URDF (in example-robot-data, or None: the package's own),
base link and tip link."""


def seven_joint_urdf(name):
    """The URDF the built-in 7R arm ``name`` was imported from."""
    from importlib import metadata
    from pathlib import Path

    relative = SEVEN_JOINT_ARMS[name][0]
    if relative is None:
        return Path(str(resources.files("throwplan.robot") / "data" / "urdf" / f"{name}.urdf"))
    return Path(str(metadata.distribution("example-robot-data").locate_file(relative)))


def overlay_path(name):
    """The overlay YAML of a built-in arm imported from a URDF."""
    from pathlib import Path

    return Path(str(resources.files("throwplan.robot") / "data" / "overlays" / f"{name}.yaml"))
