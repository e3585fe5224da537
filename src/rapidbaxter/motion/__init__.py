"""Motion: IK, the planning scene, OMPL planning, Cartesian paths, toppra timing and
MoveGroup (the analogue of the thesis's ``acamp_moving``, §2.4.1, §4.1)."""

from rapidbaxter.motion.cartesian import CartesianOptions, CartesianPath, cartesian_path
from rapidbaxter.motion.collision import Box, Cylinder, Sphere
from rapidbaxter.motion.coordination import (
    ArmCoordinator,
    ArmsConflict,
    CoordinationOptions,
    OtherArmInTheWay,
)
from rapidbaxter.motion.dual_move_group import DualMoveGroup
from rapidbaxter.motion.execution import MotionScope
from rapidbaxter.motion.ik import ArmIK, IKOptions
from rapidbaxter.motion.move_group import MoveGroup
from rapidbaxter.motion.ompl_bridge import PLANNERS
from rapidbaxter.motion.planner import JointPlanner
from rapidbaxter.motion.planner_options import PlannerOptions, PlanResult
from rapidbaxter.motion.plans import ExecutionReport, MotionPlan, MoveGroupOptions
from rapidbaxter.motion.scene import PlanningScene
from rapidbaxter.motion.search import (
    BlindSearch,
    SearchHandle,
    SearchOptions,
    SearchReport,
    SweepMemory,
)
from rapidbaxter.motion.search_views import SearchArea
from rapidbaxter.motion.timing import TimingOptions, time_parameterize
from rapidbaxter.motion.world_objects import AttachedObject, WorldObject

__all__ = [
    "PLANNERS",
    "ArmCoordinator",
    "ArmIK",
    "ArmsConflict",
    "AttachedObject",
    "BlindSearch",
    "Box",
    "CartesianOptions",
    "CartesianPath",
    "CoordinationOptions",
    "Cylinder",
    "DualMoveGroup",
    "ExecutionReport",
    "IKOptions",
    "JointPlanner",
    "MotionPlan",
    "MotionScope",
    "MoveGroup",
    "MoveGroupOptions",
    "OtherArmInTheWay",
    "PlanResult",
    "PlannerOptions",
    "PlanningScene",
    "SearchArea",
    "SearchHandle",
    "SearchOptions",
    "SearchReport",
    "Sphere",
    "SweepMemory",
    "TimingOptions",
    "WorldObject",
    "cartesian_path",
    "time_parameterize",
]
