"""URDF import: a serial 6R (or 7R) chain of a URDF, plus an overlay of what URDF lacks, turned into
a robot description (MDH rows, limits, inertias in MDH link frames).

Parsing: the XML is read with the standard library first, to refuse what throwplan cannot
plan for with a message naming the joint or element (prismatic, continuous, mimic or
floating joints, a tree without a unique chain, missing inertials, broken XML). The model
itself (joint placements, axes, the inertias with fixed links merged into their parents)
comes from Pinocchio's URDF parser, the project's rigid-body oracle: the test compares the
imported arm's FK, Jacobian and inverse dynamics with Pinocchio's model of the same file.

MDH frames (Craig) are fitted to the joint axes at q = 0: z_i along joint i's axis
(signed as the URDF's), x_i along the common normal from axis i to axis i + 1 (for
parallel axes through frame i's origin, for intersecting ones their cross product), the
origin where that normal leaves axis i. Frame 0 is the URDF's base link, so joint 1's
axis must be the base's z axis (or its reverse); the flange frame's (6, or 7) origin is the
point of the last axis nearest the tip link's origin, its x axis the previous frame's. Each link's inertia and each
collision box is carried from its URDF link frame into its MDH frame; the ball pose of
the overlay, given in the tip link's frame, into the flange frame.
"""

from __future__ import annotations

import hashlib
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Annotated, Any, NamedTuple

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from throwplan._files import read_text
from throwplan.errors import RobotDescriptionError, require
from throwplan.robot.box_fit import LinkFit, fit_link, origin_matrix
from throwplan.robot.description import (
    MAX_JOINTS,
    NUM_JOINTS,
    JointVector,
    Pose,
    PositiveFloat,
    PowerSupply,
    RobotDescription,
    Vector3,
)
from throwplan.robot.io import format_validation_error
from throwplan.robot.mdh_fit import (
    AXIS_TOL,
    ROUND_ANGLE_DEG,
    ROUND_LENGTH_M,
    RoundedValue,
    fit_mdh_frames,
    mdh_row,
    pose_mapping,
    round_mdh_rows,
    rpy_deg,
)



class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class JointOverlay(_Strict):
    """What URDF lacks for one joint (and optional narrower limits)."""

    acceleration_limit_deg_s2: PositiveFloat
    jerk_limit_deg_s3: PositiveFloat
    acceleration_command_limit_rad_s2: PositiveFloat
    position_limits_deg: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        default=None, description="replaces the URDF's range (a continuous joint needs one)")
    velocity_limit_deg_s: PositiveFloat | None = Field(
        default=None, description="replaces the URDF's velocity limit")
    torque_limit_nm: PositiveFloat | None = Field(
        default=None, description="replaces the URDF's effort")


class OverlayBox(_Strict):
    """A collision box fixed to a URDF link, its pose in that link's frame."""

    name: str
    link: str
    pose: Pose
    half_extents_m: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]


class MdhRounding(_Strict):
    """How near to the ideal an MDH value of the import is made ideal
    (:func:`~throwplan.robot.mdh_fit.round_mdh_rows`): a URDF's rounded numbers would
    otherwise leave, say, a spherical shoulder's axes a micrometre apart, and the arm
    without its closed-form IK. The import reports each value changed and how far the ball
    then is from where the URDF puts it."""

    length_m: Annotated[float, Field(gt=0.0, le=1e-3)] = ROUND_LENGTH_M
    angle_deg: Annotated[float, Field(gt=0.0, le=0.1)] = ROUND_ANGLE_DEG


class Overlay(_Strict):
    """The overlay YAML: the values URDF lacks, each with its source in the file."""

    name: str
    summary: str = ""
    sources: list[str] = Field(default_factory=list)
    joints: dict[str, JointOverlay]
    transform_ball_to_tip: Pose = Field(description="the ball frame in the tip link's frame")
    release_centre_m: Vector3 | None = None
    ball_radius_m: PositiveFloat = 0.03
    collision_boxes: list[OverlayBox] = Field(default_factory=list)
    disabled_collision_pairs: list[Annotated[list[str], Field(min_length=2, max_length=2)]] = (
        Field(default_factory=list, description="box-name pairs never checked"))
    power_supplies: list[PowerSupply] = Field(default_factory=list)
    named_poses_deg: dict[str, JointVector] = (
        Field(default_factory=dict, description="named joint configurations, deg"))
    locked_joints: dict[str, float] = Field(
        default_factory=dict, description="joints held at a position (rad, or m for a "
        "prismatic joint) and made fixed before the chain is read: a gripper's fingers")
    round_mdh: MdhRounding | None = Field(
        default=None, description="MDH values this near the ideal made ideal (none: exact)")
    base_link: str | None = Field(
        default=None, description="the chain's base link (none: the URDF's root)")
    tip_link: str | None = Field(
        default=None, description="the chain's tip link (none: the URDF's single leaf)")


def _fail(source: str, message: str, field: str | None = None, value: Any = None,
          allowed: str | None = None) -> RobotDescriptionError:
    return RobotDescriptionError(f"URDF {source}: {message}", field=field, value=value,
                                 allowed=allowed)


def _floats(text: str | None, count: int, what: str, source: str) -> np.ndarray:
    expected = "a finite number" if count == 1 else f"{count} finite numbers"
    if text is None:
        raise _fail(source, f"{what} is missing", field=what, allowed=expected)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        values = np.array([])
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise _fail(source, f"{what} = {text!r} must be {expected}", field=what, value=text,
                    allowed=expected)
    return values


class _UrdfJoint:
    def __init__(self, element: ET.Element, source: str):
        self.name = element.get("name") or ""
        self.type = element.get("type") or ""
        parent, child = element.find("parent"), element.find("child")
        if not self.name or parent is None or child is None:
            raise _fail(source, f"joint '{self.name}' needs a name, a parent and a child",
                        field=f"joint {self.name}")
        self.parent, self.child = parent.get("link") or "", child.get("link") or ""
        self.mimic = element.find("mimic") is not None
        self.limit = element.find("limit")


class _Path(NamedTuple):
    """The tree walk from the base link to the tip link, before the chain's checks."""

    base: str
    tip: str
    chain: list[_UrdfJoint]
    joints: list[_UrdfJoint]
    links: dict[str, ET.Element]


def _path(root: ET.Element, source: str, base: str | None, tip: str | None) -> _Path:
    """The joints from the base link (default the root) to the tip link (default the single
    leaf), in order, and every joint and link of the URDF."""
    links = {e.get("name"): e for e in root.findall("link")}
    joints = [_UrdfJoint(e, source) for e in root.findall("joint")]
    by_child = {}
    for joint in joints:
        for end in (joint.parent, joint.child):
            if end not in links:
                raise _fail(source, f"joint '{joint.name}' names link '{end}', which is not "
                            "defined", field=f"joint {joint.name}", value=end)
        if joint.child in by_child:
            raise _fail(source, f"link '{joint.child}' is the child of two joints",
                        field=f"link {joint.child}")
        by_child[joint.child] = joint
    roots = [name for name in links if name not in by_child]
    if len(roots) != 1:
        raise _fail(source, f"the links must form one tree; its roots are {roots}")
    base = base or roots[0]
    if base not in links:
        raise _fail(source, f"base link '{base}' is not defined", field="base", value=base,
                    allowed=f"one of {sorted(links)}")
    if tip is None:
        parents = {j.parent for j in joints}
        leaves = sorted(name for name in links if name not in parents)
        if len(leaves) != 1:
            raise _fail(source, f"the URDF has {len(leaves)} leaf links {leaves}, so no single "
                        "chain; name the tip link (the overlay's tip_link, or robot import's "
                        "--tip)", field="tip", allowed=str(leaves))
        tip = leaves[0]
    if tip not in links:
        raise _fail(source, f"tip link '{tip}' is not defined", field="tip", value=tip,
                    allowed=f"one of {sorted(links)}")
    chain = []
    link = tip
    while link != base:
        if link not in by_child:
            raise _fail(source, f"tip link '{tip}' does not descend from base link '{base}'",
                        field="base", value=base)
        chain.append(by_child[link])
        link = by_child[link].parent
    chain.reverse()
    return _Path(base, tip, chain, joints, links)


def _chain(root: ET.Element, source: str, base: str | None, tip: str | None):
    """The joints from the base link to the tip link, checked."""
    base, tip, chain, joints, links = _path(root, source, base, tip)
    for joint in chain:
        if joint.mimic:
            raise _fail(source, f"joint '{joint.name}' is a mimic joint; throwplan plans for 6 "
                        "(or 7) independent revolute joints", field=f"joint {joint.name}",
                        value="mimic")
        if joint.type not in ("revolute", "continuous", "fixed"):
            raise _fail(source, f"joint '{joint.name}' is {joint.type}; the chain may hold only "
                        "revolute (and fixed) joints", field=f"joint {joint.name}",
                        value=joint.type, allowed="revolute, continuous with a range, fixed")
    movable = [j for j in chain if j.type != "fixed"]
    if not NUM_JOINTS <= len(movable) <= MAX_JOINTS:
        raise _fail(source, f"the chain {base} -> {tip} has {len(movable)} movable joints "
                    f"{[j.name for j in movable]}; throwplan takes {NUM_JOINTS} (or "
                    f"{MAX_JOINTS}, a redundant arm)", field="joints", value=len(movable),
                    allowed=f"{NUM_JOINTS} or {MAX_JOINTS}")
    on_chain = {j.name for j in chain}
    off_chain = [j.name for j in joints if j.type != "fixed" and j.name not in on_chain]
    if off_chain:
        raise _fail(source, f"movable joints {off_chain} are off the chain {base} -> {tip}; "
                    "lock them in the overlay (locked_joints: {name: position}, e.g. a "
                    "gripper's fingers), make them fixed or remove them", field="joints",
                    value=off_chain)
    moved = {j.child for j in chain[chain.index(movable[0]):]}
    # The body a movable joint turns needs its mass; a link hung on it by a fixed joint
    # without <inertial> is a massless frame (a tool flange, xArm7's link_eef), as the URDF
    # format and Pinocchio read it.
    for name in sorted(j.child for j in movable):
        if links[name].find("inertial") is None:
            raise _fail(source, f"link '{name}' has no <inertial>; the dynamics need the "
                        "mass and inertia of each link a joint moves", field=f"link {name}",
                        value="no inertial")
    _check_numbers(root, {j.name for j in chain}, moved, source)
    return base, tip, movable, links


def _lock_joints(root: ET.Element, locked: dict[str, float], source: str) -> None:
    """Make each locked joint fixed at its position: its origin becomes origin @ motion
    (a rotation about, or a translation along, its axis), so the links beyond it sit where
    the URDF puts them at that position."""
    elements = {e.get("name"): e for e in root.findall("joint")}
    for name, position in locked.items():
        element = elements.get(name)
        if element is None:
            raise _fail(source, f"locked joint '{name}' is not a joint of the URDF",
                        field="locked_joints", value=name, allowed=f"one of {sorted(elements)}")
        kind = element.get("type")
        if kind not in ("revolute", "continuous", "prismatic"):
            raise _fail(source, f"locked joint '{name}' is {kind}; only revolute, continuous "
                        "and prismatic joints can be locked", field="locked_joints",
                        value=kind)
        limit = element.find("limit")
        if kind != "continuous" and limit is not None:
            lower = _floats(limit.get("lower", "0"), 1, f"joint {name} lower", source)[0]
            upper = _floats(limit.get("upper", "0"), 1, f"joint {name} upper", source)[0]
            if not lower <= position <= upper:
                raise _fail(source, f"locked joint '{name}' at {position} is outside its "
                            f"limits [{lower}, {upper}]", field=f"locked_joints.{name}",
                            value=position, allowed=f"[{lower}, {upper}]")
        axis_element = element.find("axis")
        axis = _floats(axis_element.get("xyz") if axis_element is not None else "1 0 0", 3,
                       f"joint {name} axis", source)
        norm = np.linalg.norm(axis)
        if norm < 1e-9:
            raise _fail(source, f"joint '{name}' has a zero axis", field=f"joint {name} axis")
        axis = axis / norm
        motion = np.eye(4)
        if kind == "prismatic":
            motion[:3, 3] = axis * position
        else:
            skew = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                             [-axis[1], axis[0], 0.0]])
            motion[:3, :3] = (np.eye(3) + math.sin(position) * skew
                              + (1.0 - math.cos(position)) * skew @ skew)
        placed = origin_matrix(element.find("origin")) @ motion
        origin = element.find("origin")
        if origin is None:
            origin = ET.SubElement(element, "origin")
        origin.set("xyz", " ".join(repr(float(v)) for v in placed[:3, 3]))
        origin.set("rpy", " ".join(repr(math.radians(v)) for v in rpy_deg(placed[:3, :3])))
        element.set("type", "fixed")
        for child in ("limit", "mimic", "dynamics", "safety_controller", "calibration"):
            for found in element.findall(child):
                element.remove(found)


def _check_numbers(root: ET.Element, joints: set[str], links: set[str], source: str) -> None:
    """Every number the chain's joints and moving links give is finite and well-formed
    (Pinocchio's parser reads a malformed number as 0 or refuses the file unnamed)."""
    for element in root.findall("joint"):
        name = element.get("name")
        if name not in joints:
            continue
        for tag, key, count in (("origin", "xyz", 3), ("origin", "rpy", 3), ("axis", "xyz", 3),
                                ("limit", "lower", 1), ("limit", "upper", 1),
                                ("limit", "effort", 1), ("limit", "velocity", 1)):
            child = element.find(tag)
            if child is not None and child.get(key) is not None:
                _floats(child.get(key), count, f"joint {name} {tag} {key}", source)
    for element in root.findall("link"):
        name = element.get("name")
        if name not in links:
            continue
        inertial = element.find("inertial")
        if inertial is None:
            continue  # a massless frame (the chain's own check: every turned body has one)
        mass, inertia = inertial.find("mass"), inertial.find("inertia")
        if mass is None or inertia is None:
            raise _fail(source, f"link '{name}': <inertial> needs <mass> and <inertia>",
                        field=f"link {name} inertial")
        _floats(mass.get("value"), 1, f"link {name} mass", source)
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            _floats(inertia.get(key), 1, f"link {name} inertia {key}", source)
        origin = inertial.find("origin")
        for key in ("xyz", "rpy"):
            if origin is not None and origin.get(key) is not None:
                _floats(origin.get(key), 3, f"link {name} inertial origin {key}", source)


class UrdfImport(NamedTuple):
    """What :func:`import_urdf_report` made.

    Attributes:
        description: The robot description.
        box_fits: The boxes fitted to the URDF's collision geometry per link (empty when
            the overlay gave the boxes).
        rounded: The MDH values the overlay's ``round_mdh`` made ideal.
        rounding_error_m: With values rounded, the largest distance between the ball
            positions of the description and of the URDF (Pinocchio) over
            ``ROUNDING_CHECK_STATES`` seeded configurations within the limits; 0 otherwise.
    """

    description: RobotDescription
    box_fits: tuple[LinkFit, ...]
    rounded: tuple[RoundedValue, ...] = ()
    rounding_error_m: float = 0.0


ROUNDING_CHECK_STATES = 1000


def import_urdf(urdf_path: str | Path, overlay_path: str | Path, base: str | None = None,
                tip: str | None = None, package_dirs: tuple[str | Path, ...] = ()
                ) -> RobotDescription:
    """A robot description of the base -> tip chain of a URDF, completed by an overlay
    (:func:`import_urdf_report`'s description)."""
    return import_urdf_report(urdf_path, overlay_path, base, tip, package_dirs).description


def _parse(text: str, source: str) -> ET.Element:
    """The URDF's <robot> element."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise _fail(source, f"is not well-formed XML: {error}", field="urdf") from None
    if root.tag != "robot":
        raise _fail(source, f"the root element is <{root.tag}>, not <robot>", field="urdf",
                    value=root.tag, allowed="<robot>")
    return root


TEMPLATE_ACCELERATION_PER_S = 4.0
"""A template's acceleration limit per unit of the URDF's velocity limit, 1/s (full speed in
0.25 s; the PowerCube's Table II has exactly this ratio)."""
TEMPLATE_JERK_PER_S = 20.0
"""A template's jerk limit per unit of its acceleration limit, 1/s (the built-ins' value)."""


def overlay_template(urdf_path: str | Path, base: str | None = None,
                     tip: str | None = None) -> str:
    """A first overlay for a URDF's base -> tip chain (``throwplan robot overlay``): every
    value the URDF lacks, each an assumption marked [A] with its rule, to be replaced by the
    arm's own (its data sheet), and the movable joints off the chain (a gripper's) locked.

    Args:
        urdf_path: The URDF file.
        base: Base link; default the URDF's root.
        tip: Tip link; default the URDF's single leaf.

    Returns:
        The overlay's YAML text, which :func:`import_urdf` takes as it is.

    Raises:
        RobotDescriptionError: naming what in the URDF no overlay can mend.
    """
    source = f"'{urdf_path}'"
    root = _parse(read_text(urdf_path, "URDF"), source)
    path = _path(root, source, base, tip)
    on_chain = {j.name for j in path.chain}
    locked = {}
    for joint in path.joints:
        if joint.type == "fixed" or joint.name in on_chain:
            continue
        lower = upper = 0.0
        if joint.type != "continuous" and joint.limit is not None:
            lower = float(_floats(joint.limit.get("lower", "0"), 1, f"joint {joint.name} "
                                  "lower", source)[0])
            upper = float(_floats(joint.limit.get("upper", "0"), 1, f"joint {joint.name} "
                                  "upper", source)[0])
        locked[joint.name] = min(max(0.0, lower), upper)
    _lock_joints(root, locked, source)
    base, tip, movable, _ = _chain(root, source, path.base, path.tip)
    seven = len(movable) == MAX_JOINTS
    turn_deg = 179.5 if seven else 180.0
    lines = [
        f"# A first overlay of {Path(urdf_path).name}, chain {base} -> {tip}, written by "
        "`throwplan robot overlay`.",
        "# Every value below is an assumption [A] by the rule beside it: replace it with the",
        "# arm's own (its data sheet) before planning throws for the hardware.",
        f"# [A] Accelerations: {TEMPLATE_ACCELERATION_PER_S:g} times the URDF's velocity "
        "limit per second (full speed in",
        f"# {1.0 / TEMPLATE_ACCELERATION_PER_S:g} s); jerks {TEMPLATE_JERK_PER_S:g} times the "
        "acceleration per second; eq. (11)'s bound",
        "# on the tracking controller's acceleration command: the acceleration (in rad/s^2).",
    ]
    if locked:
        lines.append("# [A] The movable joints off the chain are locked at 0, or at the limit "
                     "nearest it.")
    if seven:
        last = movable[-1]
        lines.append(f"# The chain has {MAX_JOINTS} movable joints: a 7R arm. If {last.name} "
                     f"is a gripper's, write this again with --tip {last.parent} (it is then "
                     "locked).")
    name = root.get("name") or Path(urdf_path).stem
    lines += [f"name: {json.dumps(name)}",
              f"summary: {json.dumps(f'{name} from {Path(urdf_path).name} (first overlay)')}",
              "sources:",
              '  - "[A] accelerations, jerks, command bounds, ranges, ball pose: see the '
              'comments of this overlay"',
              f"base_link: {json.dumps(base)}", f"tip_link: {json.dumps(tip)}", "joints:"]
    for joint in movable:
        limit = joint.limit
        velocity = limit.get("velocity") if limit is not None else None
        speed_deg_s = (math.degrees(float(_floats(velocity, 1, f"joint {joint.name} limit "
                                                  "velocity", source)[0]))
                       if velocity is not None else 180.0)
        acceleration = TEMPLATE_ACCELERATION_PER_S * speed_deg_s
        fields = [f"acceleration_limit_deg_s2: {acceleration:.6g}",
                  f"jerk_limit_deg_s3: {TEMPLATE_JERK_PER_S * acceleration:.6g}",
                  f"acceleration_command_limit_rad_s2: {math.radians(acceleration):.6g}"]
        notes = []
        if velocity is None:
            fields.append("velocity_limit_deg_s: 180")
            notes.append("[A] no URDF velocity limit: 180 deg/s")
        wide = joint.type == "continuous"
        if not wide and limit is not None and limit.get("lower") and limit.get("upper"):
            span = float(_floats(limit.get("upper"), 1, "upper", source)[0]) - float(
                _floats(limit.get("lower"), 1, "lower", source)[0])
            wide = span >= (2.0 * math.pi if not seven else 2.0 * math.pi - 1e-12)
        if wide:
            fields.append(f"position_limits_deg: [{-turn_deg:g}, {turn_deg:g}]")
            notes.append("[A] one turn" + (" less a degree (the 7R IK's range)" if seven else
                                            " (8 IK candidates per pose, not 8 * 2^k)"))
        if notes:
            lines.append(f"  # {joint.name}: " + "; ".join(notes))
        lines.append(f"  {json.dumps(joint.name)}: {{{', '.join(fields)}}}")
    if locked:
        lines.append("locked_joints:")
        lines += [f"  {json.dumps(n)}: {v:g}" for n, v in locked.items()]
    lines += [f"# [A] The ball centre at the tip link's origin ({tip}): set where the gripper "
              "holds it.",
              "transform_ball_to_tip: {translation_m: [0.0, 0.0, 0.0]}",
              "ball_radius_m: 0.03", ""]
    return "\n".join(lines)


def import_urdf_report(urdf_path: str | Path, overlay_path: str | Path, base: str | None = None,
                       tip: str | None = None, package_dirs: tuple[str | Path, ...] = ()
                       ) -> UrdfImport:
    """A robot description of the base -> tip chain of a URDF, completed by an overlay.

    Without boxes in the overlay, each link's collision geometry gets 1-3 fitted boxes
    (:mod:`throwplan.robot.box_fit`).

    Args:
        urdf_path: The URDF file.
        overlay_path: The overlay YAML (:class:`Overlay`): the values URDF lacks.
        base: Base link; default the overlay's ``base_link``, else the URDF's root.
        tip: Tip link; default the overlay's ``tip_link``, else the URDF's single leaf.
        package_dirs: Folders holding the ROS packages ``package://`` mesh paths name
            (the URDF's ancestor folders are searched too).

    Raises:
        RobotDescriptionError: naming the joint, link or field that is refused.
        MissingDependencyError: without Pinocchio or trimesh (the ``urdf`` extra).
    """
    source = f"'{urdf_path}'"
    text = read_text(urdf_path, "URDF")
    root = _parse(text, source)
    overlay = _read_overlay(overlay_path)
    base = base or overlay.base_link
    tip = tip or overlay.tip_link
    _lock_joints(root, overlay.locked_joints, source)
    base, tip, movable, links = _chain(root, source, base, tip)
    names = [j.name for j in movable]
    unknown = sorted(set(overlay.joints) - set(names))
    missing = [n for n in names if n not in overlay.joints]
    if unknown or missing:
        raise RobotDescriptionError(
            f"overlay '{overlay_path}': joints must be exactly the chain's {names}; "
            f"missing {missing}, unknown {unknown}", field="joints", value=unknown or missing,
            allowed=str(names))
    elements = {e.get("name"): e for e in root.findall("joint")}
    for name in names:
        if elements[name].get("type") == "continuous":
            _bound_continuous(elements[name], overlay.joints[name], source)
    pin = require("pinocchio", "urdf", "URDF import")
    try:
        model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    except (RuntimeError, ValueError) as error:
        raise _fail(source, f"Pinocchio cannot build a model: {error}", field="urdf") from None
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)

    def link_pose(name: str) -> np.ndarray:
        # A link's own frame: a fixed joint may carry its child link's name (Unitree's Z1:
        # "gripperStator"), and Pinocchio refuses a name two frames share.
        return data.oMf[model.getFrameId(name, pin.FrameType.BODY)].homogeneous

    ids = []
    for name in names:
        if not model.existJointName(name):
            raise _fail(source, f"Pinocchio's model has no joint '{name}'", field=f"joint {name}")
        ids.append(model.getJointId(name))
    n = len(names)
    if model.nq != n or model.nv != n:
        raise _fail(source, f"the model has nq = {model.nq}; a continuous joint without a range "
                    "becomes two coordinates: make it revolute with limits", field="joints")
    points, axes = np.empty((n, 3)), np.empty((n, 3))
    for k, (name, jid) in enumerate(zip(names, ids)):
        axis = _floats(elements[name].find("axis").get("xyz") if elements[name].find("axis")
                       is not None else "1 0 0", 3, f"joint {name} axis", source)
        norm = np.linalg.norm(axis)
        if norm < 1e-9:
            raise _fail(source, f"joint '{name}' has a zero axis", field=f"joint {name} axis")
        placement = data.oMi[jid]
        axes[k] = placement.rotation @ (axis / norm)
        points[k] = placement.translation
    base_frame = link_pose(base)
    tip_frame = link_pose(tip)
    # Everything in the base link's frame.
    to_base = np.linalg.inv(base_frame)
    points = points @ to_base[:3, :3].T + to_base[:3, 3]
    axes = axes @ to_base[:3, :3].T
    tip_in_base = to_base @ tip_frame
    z1, p1 = axes[0], points[0]
    # The base link's frame is the world frame of every plan (targets, scene, gravity along
    # its -z), and MDH row 1 places joint 1 on its z axis: a base offset is not modelled.
    if abs(abs(z1[2]) - 1.0) > AXIS_TOL:
        raise _fail(source, f"joint '{names[0]}' (joint 1) has axis {np.round(z1, 6).tolist()} "
                    f"in the frame of base link '{base}'; throwplan needs joint 1 along the "
                    "base's z axis, the vertical (gravity is along -z of the base): choose a "
                    "base link whose z axis is joint 1's", field="base", value=base)
    if math.hypot(p1[0], p1[1]) > 1e-9:
        offset = np.round(p1[:2], 6).tolist()
        raise _fail(source, f"joint '{names[0]}' (joint 1) is vertical but its axis passes "
                    f"{offset} m (x, y) from the origin of base link '{base}'; throwplan "
                    "needs it through the origin (the base link's frame is the plans' world "
                    "frame; a base offset is not modelled): choose a base link on joint 1's "
                    "axis, or add one to the URDF (a fixed joint from "
                    f"'{base}' with origin xyz=\"{offset[0]:g} {offset[1]:g} 0\", joint 1 "
                    "hung from it) and give targets in its frame", field="base", value=base)
    frames = fit_mdh_frames(points, axes, tip_in_base[:3, 3])
    rows = [mdh_row(frames[k], frames[k + 1]) for k in range(n)]
    rounded: tuple[RoundedValue, ...] = ()
    if overlay.round_mdh is not None:
        # Only the chain's rows change: what hangs on a body (its inertia, boxes, meshes,
        # the ball) stays where the URDF puts it in that body's fitted frame.
        rows, rounded = round_mdh_rows(rows, overlay.round_mdh.length_m,
                                       overlay.round_mdh.angle_deg)
    joints = []
    for k, (name, jid) in enumerate(zip(names, ids)):
        joints.append(_joint(overlay.joints[name], elements[name], name, source, rows[k],
                             np.linalg.inv(frames[k + 1]) @ to_base @ data.oMi[jid].homogeneous,
                             model.inertias[jid]))
    # Each URDF link belongs to the moving body of the last movable joint above it.
    parent_of = {e.find("child").get("link"): e for e in root.findall("joint")}
    link_index = {}
    for link in links:
        body, cursor = 0, link
        while cursor in parent_of:
            name = parent_of[cursor].get("name")
            if name in names:
                body = names.index(name) + 1
                break
            cursor = parent_of[cursor].find("parent").get("link")
        link_index[link] = body
    boxes = []
    fits: list[LinkFit] = []
    if not overlay.collision_boxes:
        for element in root.findall("link"):
            fit = fit_link(element, Path(urdf_path), tuple(Path(d) for d in package_dirs))
            if fit is None:
                continue
            fits.append(fit)
            body = link_index[fit.link]
            link_frame = to_base @ link_pose(fit.link)
            for k, fitted in enumerate(fit.boxes):
                in_body = np.linalg.inv(frames[body]) @ link_frame @ fitted.pose
                boxes.append({"name": f"{fit.link}_{k + 1}", "link": body,
                              "pose": pose_mapping(in_body),
                              "half_extents_m": [float(v) for v in fitted.half_extents_m]})
    for box in overlay.collision_boxes:
        if box.link not in links:
            raise RobotDescriptionError(
                f"overlay '{overlay_path}': collision box '{box.name}' is on link '{box.link}', "
                "which the URDF does not define", field=f"collision_boxes.{box.name}.link",
                value=box.link, allowed=f"one of {sorted(links)}")
        body = link_index[box.link]
        link_frame = to_base @ link_pose(box.link)
        in_body = np.linalg.inv(frames[body]) @ link_frame @ box.pose.matrix()
        boxes.append({"name": box.name, "link": body, "pose": pose_mapping(in_body),
                      "half_extents_m": list(box.half_extents_m)})
    visuals = []
    for element in root.findall("link"):
        name = element.get("name")
        if name not in link_index:
            continue
        body = link_index[name]
        link_frame = to_base @ link_pose(name)
        for visual in element.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None or not mesh.get("filename"):
                continue  # primitives: the link's collision boxes draw it
            scale = (_floats(mesh.get("scale"), 3, f"link {name} visual mesh scale", source)
                     if mesh.get("scale") else np.ones(3))
            origin = origin_matrix(visual.find("origin"))
            in_body = np.linalg.inv(frames[body]) @ link_frame @ origin
            reference = mesh.get("filename")
            if not reference.startswith(("package://", "file://")) and not Path(
                    reference).is_absolute():
                # Relative to the URDF: kept findable once the description leaves it.
                reference = str((Path(urdf_path).parent / reference).resolve())
            visuals.append({"link": body, "mesh": reference,
                            "pose": pose_mapping(in_body),
                            "scale": [float(v) for v in scale]})
    ball = np.linalg.inv(frames[n]) @ tip_in_base @ overlay.transform_ball_to_tip.matrix()
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
    sources = [f"kinematics, inertias, position/velocity/effort limits: URDF {Path(urdf_path).name}"
               f" (sha256 {digest}...), chain {base} -> {tip}, read by Pinocchio "
               f"{pin.__version__}"] + list(overlay.sources)
    if rounded:
        sources.append(
            f"MDH values within {overlay.round_mdh.length_m:g} m or "
            f"{overlay.round_mdh.angle_deg:g} deg of the ideal made ideal (overlay round_mdh): "
            + ", ".join(f"row {v.joint} {v.field} {v.fitted:.6g} -> {v.value:g}"
                        for v in rounded))
    mapping = {
        "name": overlay.name, "summary": overlay.summary, "sources": sources, "joints": joints,
        "power_supplies": [s.model_dump() for s in overlay.power_supplies],
        "transform_ball_to_flange": pose_mapping(ball),
        "release_centre_m": overlay.release_centre_m, "collision_boxes": boxes,
        "disabled_collision_pairs": [list(p) for p in overlay.disabled_collision_pairs],
        "ball_radius_m": overlay.ball_radius_m,
        "visual_meshes": visuals,
        "named_poses_deg": dict(overlay.named_poses_deg),
    }
    try:
        description = RobotDescription.model_validate(mapping)
    except ValidationError as error:
        raise RobotDescriptionError(format_validation_error(error, source)) from None
    if not rounded:
        return UrdfImport(description, tuple(fits))
    # What the rounding moved: the ball by the description (its rows made ideal) against
    # the ball by Pinocchio's model of the URDF, at the same joint angles.
    from throwplan.kinematics.mdh import ball_pose
    from throwplan.robot.robot import Robot

    robot = Robot.from_description(description)
    states = np.random.default_rng(0).uniform(robot.position_lower_rad, robot.position_upper_rad,
                                              size=(ROUNDING_CHECK_STATES, n))
    ours = ball_pose(robot, states)[:, :3, 3]
    ball_in_tip = overlay.transform_ball_to_tip.matrix()
    slots = [model.joints[jid].idx_q for jid in ids]
    error_m = 0.0
    for q, position in zip(states, ours):
        configuration = pin.neutral(model)
        configuration[slots] = q
        pin.framesForwardKinematics(model, data, configuration)
        urdf_ball = (to_base @ link_pose(tip) @ ball_in_tip)[:3, 3]
        error_m = max(error_m, float(np.linalg.norm(position - urdf_ball)))
    return UrdfImport(description, tuple(fits), rounded, error_m)


def _bound_continuous(element: ET.Element, extra: JointOverlay, source: str) -> None:
    """Make a continuous joint revolute with the overlay's range (Pinocchio would give it
    two coordinates, cos and sin), or refuse it."""
    name = element.get("name")
    if extra.position_limits_deg is None:
        raise _fail(source, f"joint '{name}' is continuous; give its range in the overlay "
                    f"(joints.{name}.position_limits_deg)", field=f"joint {name}",
                    value="continuous", allowed="a revolute joint, or a range in the overlay")
    element.set("type", "revolute")
    limit = element.find("limit")
    if limit is None:
        limit = ET.SubElement(element, "limit")
    limit.set("lower", repr(math.radians(extra.position_limits_deg[0])))
    limit.set("upper", repr(math.radians(extra.position_limits_deg[1])))


def _joint(extra: JointOverlay, element: ET.Element, name: str, source: str,
           mdh: dict[str, float], mdh_to_joint: np.ndarray, inertia) -> dict[str, Any]:
    """One joint of the description: URDF limits (the overlay's where it gives them), its
    MDH row and its link's inertia carried into the MDH frame."""
    limit = element.find("limit")
    if extra.position_limits_deg is not None:
        position = list(extra.position_limits_deg)
    elif limit is None or limit.get("lower") is None or limit.get("upper") is None:
        raise _fail(source, f"joint '{name}' has no <limit lower upper>", field=f"joint {name}")
    else:
        position = [math.degrees(float(_floats(limit.get(k), 1, f"joint {name} limit {k}",
                                               source)[0])) for k in ("lower", "upper")]

    def urdf_limit(key: str) -> float:
        if limit is None or limit.get(key) is None:
            raise _fail(source, f"joint '{name}' has no <limit {key}>; give it in the overlay",
                        field=f"joint {name} limit {key}")
        value = float(_floats(limit.get(key), 1, f"joint {name} limit {key}", source)[0])
        if value <= 0.0:
            raise _fail(source, f"joint '{name}' <limit {key}> = {value} must be > 0",
                        field=f"joint {name} limit {key}", value=value, allowed="> 0")
        return value

    velocity = (extra.velocity_limit_deg_s if extra.velocity_limit_deg_s is not None
                else math.degrees(urdf_limit("velocity")))
    rotation = mdh_to_joint[:3, :3]
    com = mdh_to_joint[:3, :3] @ np.asarray(inertia.lever) + mdh_to_joint[:3, 3]
    about_com = rotation @ np.asarray(inertia.inertia) @ rotation.T
    components = [about_com[0, 0], about_com[1, 1], about_com[2, 2], about_com[0, 1],
                  about_com[0, 2], about_com[1, 2]]
    return {
        "name": name, "mdh": mdh, "position_limits_deg": position,
        "velocity_limit_deg_s": velocity,
        "acceleration_limit_deg_s2": extra.acceleration_limit_deg_s2,
        "jerk_limit_deg_s3": extra.jerk_limit_deg_s3,
        "acceleration_command_limit_rad_s2": extra.acceleration_command_limit_rad_s2,
        "torque_limit_nm": (extra.torque_limit_nm if extra.torque_limit_nm is not None
                            else urdf_limit("effort")),
        "link": {"mass_kg": float(inertia.mass), "com_m": [float(v) for v in com],
                 "inertia_kg_m2": [float(v) for v in components]},
    }


def _read_overlay(path: str | Path) -> Overlay:
    text = read_text(path, "overlay")
    try:
        data = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError, ValueError) as error:
        raise RobotDescriptionError(f"overlay '{path}' is not valid YAML: {error}",
                                    field="overlay") from None
    if not isinstance(data, dict):
        raise RobotDescriptionError(f"overlay '{path}': the top level must be a mapping",
                                    field="overlay", value=type(data).__name__)
    try:
        return Overlay.model_validate(data)
    except ValidationError as error:
        raise RobotDescriptionError(format_validation_error(error, f"overlay '{path}'")) from None


def description_yaml(description: RobotDescription, header: str) -> str:
    """The description as YAML text under a comment header (floats written exactly)."""
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    return comment + yaml.safe_dump(description.model_dump(mode="json"), sort_keys=False,
                                    width=100)
