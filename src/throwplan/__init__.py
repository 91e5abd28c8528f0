"""throwplan: optimal, verified throwing motions for 6-DOF robot arms.

The method follows Lombai & Szederkenyi, "Throwing motion generation using nonlinear
optimization on a 6-degree-of-freedom robot manipulator". The package tree is a map of
the method: ``robot`` (descriptions), ``kinematics`` (forward, Jacobian, inverse),
``dynamics`` (inverse dynamics), ``throw`` (release state, splines, constraints and
objective), and the ``cli``.
"""

from throwplan.errors import (
    InputError,
    RobotDescriptionError,
    ThrowplanError,
    UnsupportedKinematicsError,
)
from throwplan.robot import Robot, load_robot

__all__ = [
    "InputError",
    "Robot",
    "RobotDescriptionError",
    "ThrowplanError",
    "UnsupportedKinematicsError",
    "load_robot",
]

__version__ = "0.1.0"
