"""Scenes: the fixed obstacles around the robot (floor, tables, walls, a bin), as boxes.

A scene file is YAML:

    schema_version: 1
    name: floor
    obstacles:
      - {name: floor, pose: {translation_m: [0, 0, -1.05]}, half_extents_m: [5, 5, 0.05]}

Poses are in the robot's base frame (translation and roll-pitch-yaw in degrees, as in
robot descriptions). The built-in default ``floor`` is a floor whose top is at z = -1 m,
the height of the paper's target.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from throwplan._files import read_text
from throwplan.errors import InputError
from throwplan.robot.description import Pose, PositiveLength
from throwplan.robot.io import format_validation_error

DEFAULT_SCENE = "floor"


class Obstacle(BaseModel):
    """A fixed box in the base frame."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    name: str
    pose: Pose
    half_extents_m: Annotated[list[PositiveLength], Field(min_length=3, max_length=3)]


class Scene(BaseModel):
    """A named set of obstacles."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    schema_version: int = 1
    name: str
    obstacles: list[Obstacle] = Field(default_factory=list)

    @field_validator("obstacles")
    @classmethod
    def _unique_names(cls, obstacles: list[Obstacle]) -> list[Obstacle]:
        # Collision reports name the obstacle: two of one name would be ambiguous.
        names = [o.name for o in obstacles]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"obstacle names must be unique; repeated: {repeated}")
        return obstacles


def builtin_scene_names() -> list[str]:
    data = resources.files("throwplan.collision") / "data"
    return sorted(p.name[: -len(".yaml")] for p in data.iterdir() if p.name.endswith(".yaml"))


def scene_from_mapping(data: Any, source: str = "<mapping>") -> Scene:
    """Validate a parsed scene; errors name the field, the value and what is allowed."""
    if not isinstance(data, dict):
        raise InputError(f"invalid scene {source}: the top level must be a mapping")
    try:
        return Scene.model_validate(data)
    except ValidationError as error:
        message = format_validation_error(error, source).replace("robot description", "scene")
        raise InputError(message) from None


def load_scene(name_or_path: str | Path = DEFAULT_SCENE) -> Scene:
    """A built-in scene by name (see :func:`builtin_scene_names`) or a scene YAML file."""
    text_name = str(name_or_path)
    if text_name in builtin_scene_names():
        return _builtin_scene(text_name)
    path = Path(name_or_path)
    if not path.exists():
        raise InputError(f"scene '{text_name}' is neither a built-in scene "
                         f"{builtin_scene_names()} nor an existing YAML file", field="scene",
                         value=text_name)
    return _parse_scene(read_text(path, "scene file"), f"'{path}'")


@cache
def _builtin_scene(name: str) -> Scene:
    # Parsed once: every plan asks for its scene (Scene is frozen, so sharing it is safe).
    text = (resources.files("throwplan.collision") / "data" / f"{name}.yaml").read_text()
    return _parse_scene(text, f"'{name}'")


def _parse_scene(text: str, source: str) -> Scene:
    try:
        data = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError, ValueError) as error:
        raise InputError(f"scene {source} is not valid YAML: {error}") from None
    return scene_from_mapping(data, source)
