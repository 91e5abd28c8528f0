"""Reading robot descriptions: built-in names and YAML files."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from throwplan._files import read_text
from throwplan.errors import InputError, RobotDescriptionError
from throwplan.robot.description import RobotDescription
from throwplan.robot.robot import Robot

DEFAULT_ROBOT = "powercube6"


def builtin_robot_names() -> list[str]:
    """Names of the robot descriptions shipped with the package."""
    data = resources.files("throwplan.robot") / "data"
    return sorted(p.name[: -len(".yaml")] for p in data.iterdir() if p.name.endswith(".yaml"))


def _location(parts) -> str:
    """A pydantic error location as a field path, list positions 1-based as joints are
    numbered everywhere (``joints[3].mdh.a_m`` is joint 3)."""
    text = ""
    for part in parts:
        text += f"[{part + 1}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "<root>"


def format_validation_error(error: ValidationError, source: str) -> str:
    parts = []
    for item in error.errors():
        location = _location(item["loc"])
        value = item.get("input")
        shown = repr(value) if not isinstance(value, dict) else "{...}"
        if len(shown) > 80:
            shown = shown[:77] + "..."
        message = item["msg"].removeprefix("Value error, ")
        parts.append(f"  field '{location}': got {shown}: {message}")
    return (f"invalid robot description {source} (list positions count from 1):\n"
            + "\n".join(parts))


def robot_from_mapping(data: Any, source: str = "<mapping>") -> Robot:
    """Validate a parsed YAML mapping and compile it.

    Raises:
        RobotDescriptionError: naming every bad field, its value and what is allowed.
    """
    if not isinstance(data, dict):
        raise RobotDescriptionError(
            f"invalid robot description {source}: the top level must be a mapping, "
            f"got {type(data).__name__}"
        )
    try:
        description = RobotDescription.model_validate(data)
    except ValidationError as error:
        raise RobotDescriptionError(format_validation_error(error, source)) from None
    return Robot.from_description(description)


def robot_from_yaml(text: str, source: str = "<string>") -> Robot:
    """Parse and validate a robot description given as YAML text."""
    try:
        data = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError, ValueError) as error:
        raise RobotDescriptionError(f"robot description {source} is not valid YAML: {error}") from None
    return robot_from_mapping(data, source)


def load_robot(name_or_path: str | Path = DEFAULT_ROBOT,
               overlay: str | Path | None = None) -> Robot:
    """Load a built-in robot by name, a robot description YAML file, or a URDF with its
    overlay (:func:`throwplan.robot.urdf.import_urdf`, base its root, tip its single leaf).

    Args:
        name_or_path: A built-in name (see :func:`builtin_robot_names`) or a file path
            (``.urdf``: a URDF, which needs ``overlay``).
        overlay: The overlay YAML of a URDF: what URDF lacks.

    Raises:
        InputError: when the name is unknown and no such file exists.
        RobotDescriptionError: when the file does not validate, or a URDF comes without
            an overlay (or a description with one).
    """
    text_name = str(name_or_path)
    if text_name.lower().endswith(".urdf"):
        if overlay is None:
            raise RobotDescriptionError(
                f"URDF '{text_name}' needs an overlay YAML with what URDF lacks (acceleration "
                "and jerk limits, the ball pose); `throwplan robot overlay "
                f"{text_name} --out extra.yaml` writes a first one", field="overlay", value=None,
                allowed="an overlay file (see robot/data/overlays/ur5.yaml)")
        from throwplan.robot.urdf import import_urdf

        return Robot.from_description(import_urdf(text_name, overlay))
    if overlay is not None:
        raise RobotDescriptionError(f"an overlay is only for a URDF, not for '{text_name}'",
                                    field="overlay", value=str(overlay), allowed="a .urdf robot")
    if text_name in builtin_robot_names():
        resource = resources.files("throwplan.robot") / "data" / f"{text_name}.yaml"
        return robot_from_yaml(resource.read_text(encoding="utf-8"), source=f"'{text_name}'")
    path = Path(name_or_path)
    if not path.exists():
        raise InputError(
            f"robot '{text_name}' is neither a built-in robot {builtin_robot_names()} "
            "nor an existing YAML file", field="robot", value=text_name,
            allowed=f"one of {builtin_robot_names()} or a robot description file")
    return robot_from_yaml(read_text(path, "robot description"), source=f"'{path}'")
