"""Collision: oriented boxes, separating-axis tests, whole-throw checks."""

from throwplan.collision.model import (
    CollisionModel,
    CollisionReport,
    Contact,
    collision_model,
)
from throwplan.collision.sat import box_separation, sphere_box_separation
from throwplan.collision.scene import DEFAULT_SCENE, Scene, builtin_scene_names, load_scene

__all__ = [
    "DEFAULT_SCENE",
    "CollisionModel",
    "CollisionReport",
    "Contact",
    "Scene",
    "box_separation",
    "sphere_box_separation",
    "builtin_scene_names",
    "collision_model",
    "load_scene",
]
