"""Independent physics: the arm, its scene and the ball as a MuJoCo model."""

from throwplan.sim.mujoco_model import BallSpec, MujocoArm, mujoco_model

__all__ = ["BallSpec", "MujocoArm", "mujoco_model"]
