"""Robot descriptions: the file schema, the compiled arrays and the built-in arms."""

from throwplan.robot.description import RobotDescription
from throwplan.robot.io import (
    DEFAULT_ROBOT,
    builtin_robot_names,
    load_robot,
    robot_from_mapping,
    robot_from_yaml,
)
from throwplan.robot.robot import Robot
from throwplan.robot.lock import LockedJoint, lock_joint  # noqa: E402  (needs Robot bound)

__all__ = [
    "DEFAULT_ROBOT",
    "LockedJoint",
    "Robot",
    "RobotDescription",
    "builtin_robot_names",
    "load_robot",
    "lock_joint",
    "robot_from_mapping",
    "robot_from_yaml",
]
