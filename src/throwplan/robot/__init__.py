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

__all__ = [
    "DEFAULT_ROBOT",
    "Robot",
    "RobotDescription",
    "builtin_robot_names",
    "load_robot",
    "robot_from_mapping",
    "robot_from_yaml",
]
