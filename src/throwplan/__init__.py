"""throwplan: optimal, verified throwing motions for robot arms.

The method follows Lombai & Szederkenyi, "Throwing motion generation using nonlinear
optimization on a 6-degree-of-freedom robot manipulator". Everything a user needs is
here, at the top level::

    import throwplan as tp

    robot = tp.load_robot("powercube6")
    plan = tp.plan_throw(robot, [1.0, 1.0, -1.0])
    tp.write_plan(plan, "plan.json")
    print(tp.check_plan(tp.read_plan_json("plan.json")).passed)

The package tree is a map of the method:

* ``robot``: the description schema (YAML), the compiled ``Robot``, built-in arms, URDF
  import with its fitted collision boxes, the Pinocchio twin used as test oracle;
* ``kinematics``: forward kinematics, the ball Jacobian, closed-form inverse kinematics
  of each arm family, and all solutions of any 6R arm by elimination;
* ``dynamics``: recursive Newton-Euler inverse dynamics;
* ``throw``: the release vector h, the release state, the ball and its drag flight, the
  two-segment spline, J(h) and U(h) (``ThrowProblem``), the reach proof;
* ``collision``: oriented boxes, the separating-axis test, scenes, whole-throw checks;
* ``plan``: ``plan_throw`` (global stage and compiled SQP), the ``ThrowPlan`` result,
  plan files, dense verification;
* ``kb``: the knowledge base of solved throws (SQLite), its parallel build and queries;
* ``control``: the LMI design of the tracking feedback and the joint simulation;
* ``viz``: plots of plans, tracking errors and knowledge bases;
* ``sim``: the arm, its scene and the ball as a MuJoCo model (independent physics);
* ``serve``: the HTTP/JSON planning service for robot cells and its client;
* ``cli``: the ``throwplan`` command, which uses only what is exported here.

``kb``, ``control`` and ``viz`` load on first use (``tp.KnowledgeBase`` imports them), so
that ``import throwplan`` stays cheap.
"""

from importlib import import_module

from throwplan.collision import DEFAULT_SCENE, CollisionReport, Scene, load_scene
from throwplan.errors import (
    InputError,
    KnowledgeBaseError,
    MissingDependencyError,
    RobotDescriptionError,
    ThrowplanError,
    UnsupportedKinematicsError,
    UntrackablePlanError,
)
from throwplan.kinematics import (
    AnalyticIK,
    GeneralIK,
    KinematicFamily,
    RedundantIK,
    SeededIK,
    ball_pose,
    kinematic_family,
    planning_ik,
)
from throwplan._precompile import load_kernels
from throwplan.plan import PAPER_TARGET_M, PlannerOptions, ThrowPlan, plan_throw
from throwplan.plan.io import (
    collision_to_dict,
    plan_to_dict,
    read_plan,
    read_plan_json,
    target_motion_to_dict,
    write_joint_trajectory,
    write_plan_json,
    write_trajectory_csv,
)
from throwplan.plan.result import (
    RATE_HZ_MAX,
    RATE_HZ_MIN,
    ObjectiveTerms,
    PlanMargins,
    PlanStatus,
)
from throwplan.plan.motion import JointMotion
from throwplan.plan.reach_map import REACH_MAP_SCHEMA, Reach, ReachMap, reach_map
from throwplan.plan.verify import DEFAULT_CHECK_RATE_HZ, PlanCheck, check_plan
from throwplan.robot import DEFAULT_ROBOT, Robot, builtin_robot_names, load_robot, lock_joint
from throwplan.throw import (
    BUILTIN_BALLS,
    H_NAMES,
    Air,
    Ball,
    ObjectiveWeights,
    ReleaseBounds,
    ReleaseVector,
    ReleaseWindow,
    ThrowEvaluation,
    ThrowModelOptions,
    ThrowProblem,
    load_ball,
)
from throwplan.throw.target import MAX_TARGET_SPEED_M_S, TargetMotion

write_plan = write_plan_json
"""Write a plan file (schema ``throwplan.plan/1``) atomically."""

_LAZY = {
    "KnowledgeBase": "throwplan.kb",
    "KnowledgePlanner": "throwplan.kb",
    "build_knowledge_base": ("throwplan.kb", "build"),
    "grid_targets": "throwplan.kb",
    "MAX_GRID_TARGETS": ("throwplan.kb.build", "MAX_GRID_TARGETS"),
    "design_tracking": "throwplan.control",
    "DEFAULT_TRACKING_DESIGN": ("throwplan.control.design", "DEFAULT_TRACKING_DESIGN"),
    "DEFAULT_INITIAL_ERROR": ("throwplan.control.design", "DEFAULT_INITIAL_ERROR"),
    "simulate_tracking": "throwplan.control",
    "SimulationOptions": "throwplan.control",
    "TrackingDesign": "throwplan.control",
    "TrackingResult": "throwplan.control",
    "plot_plan": "throwplan.viz",
    "plot_tracking": "throwplan.viz",
    "plot_knowledge_base": "throwplan.viz",
    "plot_simulation": "throwplan.viz",
    "plot_reach_map": "throwplan.viz",
    "plan_cycle": "throwplan.plan.cycle",
    "JointState": "throwplan.plan.cycle",
    "CyclePlan": "throwplan.plan.cycle",
    "view": "throwplan.viz",
    "view_knowledge_base": "throwplan.viz",
    "import_urdf": "throwplan.robot.urdf",
    "mujoco_model": "throwplan.sim",
    "simulate_in_mujoco": "throwplan.sim",
    "MujocoThrowOptions": "throwplan.sim",
    "URScriptOptions": "throwplan.plan.urscript",
    "urscript_program": "throwplan.plan.urscript",
    "write_urscript": "throwplan.plan.urscript",
    "AzimuthTable": "throwplan.plan.continuation",
    "build_azimuth_table": "throwplan.plan.continuation",
    "polish_azimuth_table": "throwplan.plan.continuation",
    "HeldJoint": "throwplan.plan.redundant",
    "plan_held": "throwplan.plan.redundant",
}


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'throwplan' has no attribute {name!r}")
    module, attribute = target if isinstance(target, tuple) else (target, name)
    value = getattr(import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    # The lazy names too, which a module's own dir() leaves out until first used: tab
    # completion and help() list the whole public API.
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "DEFAULT_CHECK_RATE_HZ",
    "DEFAULT_ROBOT",
    "DEFAULT_SCENE",
    "RATE_HZ_MAX",
    "RATE_HZ_MIN",
    "H_NAMES",
    "PAPER_TARGET_M",
    "Air",
    "AnalyticIK",
    "GeneralIK",
    "RedundantIK",
    "SeededIK",
    "planning_ik",
    "BUILTIN_BALLS",
    "Ball",
    "KinematicFamily",
    "kinematic_family",
    "CollisionReport",
    "InputError",
    "JointMotion",
    "KnowledgeBaseError",
    "MissingDependencyError",
    "ObjectiveTerms",
    "ObjectiveWeights",
    "PlanCheck",
    "PlanMargins",
    "PlanStatus",
    "PlannerOptions",
    "Reach",
    "REACH_MAP_SCHEMA",
    "ReachMap",
    "ReleaseBounds",
    "ReleaseVector",
    "ReleaseWindow",
    "MAX_TARGET_SPEED_M_S",
    "TargetMotion",
    "Robot",
    "RobotDescriptionError",
    "Scene",
    "ThrowEvaluation",
    "ThrowModelOptions",
    "ThrowPlan",
    "ThrowProblem",
    "ThrowplanError",
    "UnsupportedKinematicsError",
    "UntrackablePlanError",
    "ball_pose",
    "builtin_robot_names",
    "collision_to_dict",
    "target_motion_to_dict",
    "check_plan",
    "load_ball",
    "load_kernels",
    "load_robot",
    "lock_joint",
    "load_scene",
    "plan_throw",
    "plan_to_dict",
    "reach_map",
    "read_plan",
    "read_plan_json",
    "write_joint_trajectory",
    "write_plan",
    "write_plan_json",
    "write_trajectory_csv",
    *_LAZY,
]

__version__ = "0.1.0"
