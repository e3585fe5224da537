"""rapidbaxter: rapid prototyping of demo scenarios on the Rethink Baxter.

A demo is written from this package alone (``import rapidbaxter as rb``): the robot
(``rb.SimRobot``, or the ROS backend), the cell it works in (``rb.open_cell``), the
stock states and the machines made of them (``rb.pick_and_place``), the grasp and
place strategies, the blackboard keys and the typed failures.
"""

from __future__ import annotations

from rapidbaxter.demos import DemoOptions as DemoOptions
from rapidbaxter.demos import DemoResult as DemoResult
from rapidbaxter.demos import pieces_in_place as pieces_in_place
from rapidbaxter.demos import run_demo as run_demo
from rapidbaxter.errors import ActionCancelled as ActionCancelled
from rapidbaxter.errors import ActionTimeout as ActionTimeout
from rapidbaxter.errors import ConfigurationError as ConfigurationError
from rapidbaxter.errors import ExecutionFailed as ExecutionFailed
from rapidbaxter.errors import NoIKSolution as NoIKSolution
from rapidbaxter.errors import PlanningError as PlanningError
from rapidbaxter.errors import PlanningFailed as PlanningFailed
from rapidbaxter.errors import PlanningTimeout as PlanningTimeout
from rapidbaxter.errors import RapidBaxterError as RapidBaxterError
from rapidbaxter.errors import RobotFailure as RobotFailure
from rapidbaxter.errors import ScenarioError as ScenarioError
from rapidbaxter.geometry import (
    Pose as Pose,
)
from rapidbaxter.hri import Face as Face
from rapidbaxter.hri import FaceLogger as FaceLogger
from rapidbaxter.hri import Faces as Faces
from rapidbaxter.manipulation import BoxPlace as BoxPlace
from rapidbaxter.manipulation import DroppedPiece as DroppedPiece
from rapidbaxter.manipulation import FellOutOfPlace as FellOutOfPlace
from rapidbaxter.manipulation import GraspGenerator as GraspGenerator
from rapidbaxter.manipulation import HandOver as HandOver
from rapidbaxter.manipulation import MissedGrasp as MissedGrasp
from rapidbaxter.manipulation import PlaceGenerator as PlaceGenerator
from rapidbaxter.manipulation import SideGrasp as SideGrasp
from rapidbaxter.manipulation import SpectrumPlace as SpectrumPlace
from rapidbaxter.manipulation import TopGrasp as TopGrasp
from rapidbaxter.manipulation import pick as pick
from rapidbaxter.manipulation import place as place
from rapidbaxter.model import KinematicCalibration as KinematicCalibration
from rapidbaxter.model.reach import (
    top_down_rotation as top_down_rotation,
)
from rapidbaxter.motion import ArmCoordinator as ArmCoordinator
from rapidbaxter.motion import ArmsConflict as ArmsConflict
from rapidbaxter.motion import BlindSearch as BlindSearch
from rapidbaxter.motion import CoordinationOptions as CoordinationOptions
from rapidbaxter.motion import MoveGroup as MoveGroup
from rapidbaxter.motion import OtherArmInTheWay as OtherArmInTheWay
from rapidbaxter.motion import PlannerOptions as PlannerOptions
from rapidbaxter.motion import PlanningScene as PlanningScene
from rapidbaxter.motion import SearchArea as SearchArea
from rapidbaxter.motion import TimingOptions as TimingOptions
from rapidbaxter.perception import KnownEnvironment as KnownEnvironment
from rapidbaxter.perception import PerceivedObject as PerceivedObject
from rapidbaxter.perception import PerceptionService as PerceptionService
from rapidbaxter.perception.calibration_run import calibrate_robot as calibrate_robot
from rapidbaxter.robot import ActionStatus as ActionStatus
from rapidbaxter.robot import JointTrajectory as JointTrajectory
from rapidbaxter.robot import Robot as Robot
from rapidbaxter.robot import SimRobot as SimRobot
from rapidbaxter.robot.ros.backend import (
    RosRobot as RosRobot,
)
from rapidbaxter.robot.ros.launch import SimServerProcess as SimServerProcess
from rapidbaxter.robot.ros.launch import ensure_master as ensure_master
from rapidbaxter.scenario import Scenario as Scenario
from rapidbaxter.scenario import load_scenario as load_scenario
from rapidbaxter.tasks import ARM as ARM
from rapidbaxter.tasks import CANCELLED as CANCELLED
from rapidbaxter.tasks import DEFERRED as DEFERRED
from rapidbaxter.tasks import DONE as DONE
from rapidbaxter.tasks import FAILURE as FAILURE
from rapidbaxter.tasks import HELD as HELD
from rapidbaxter.tasks import LAST_ARM as LAST_ARM
from rapidbaxter.tasks import PLACED as PLACED
from rapidbaxter.tasks import PROBLEM as PROBLEM
from rapidbaxter.tasks import SKIPPED as SKIPPED
from rapidbaxter.tasks import SUCCESS as SUCCESS
from rapidbaxter.tasks import TARGET as TARGET
from rapidbaxter.tasks import AimAtPlaced as AimAtPlaced
from rapidbaxter.tasks import BlackboardKey as BlackboardKey
from rapidbaxter.tasks import Busy as Busy
from rapidbaxter.tasks import Cell as Cell
from rapidbaxter.tasks import ClearTheWayState as ClearTheWayState
from rapidbaxter.tasks import Concurrence as Concurrence
from rapidbaxter.tasks import DecideArmState as DecideArmState
from rapidbaxter.tasks import Done as Done
from rapidbaxter.tasks import FocusState as FocusState
from rapidbaxter.tasks import GraspState as GraspState
from rapidbaxter.tasks import HandToTheOtherArm as HandToTheOtherArm
from rapidbaxter.tasks import LeaveSharedAreaState as LeaveSharedAreaState
from rapidbaxter.tasks import LostPieces as LostPieces
from rapidbaxter.tasks import OtherArmState as OtherArmState
from rapidbaxter.tasks import ParkArm as ParkArm
from rapidbaxter.tasks import PlaceState as PlaceState
from rapidbaxter.tasks import Reserving as Reserving
from rapidbaxter.tasks import SearchState as SearchState
from rapidbaxter.tasks import SkipTargetState as SkipTargetState
from rapidbaxter.tasks import State as State
from rapidbaxter.tasks import StateMachine as StateMachine
from rapidbaxter.tasks import StateMachineBuilder as StateMachineBuilder
from rapidbaxter.tasks import TaskContext as TaskContext
from rapidbaxter.tasks import TaskState as TaskState
from rapidbaxter.tasks import Team as Team
from rapidbaxter.tasks import TellTheOtherArm as TellTheOtherArm
from rapidbaxter.tasks import UseArm as UseArm
from rapidbaxter.tasks import WaitForWork as WaitForWork
from rapidbaxter.tasks import YieldToTheOtherArm as YieldToTheOtherArm
from rapidbaxter.tasks import around_the_work_area as around_the_work_area
from rapidbaxter.tasks import open_cell as open_cell
from rapidbaxter.tasks import pick_and_place as pick_and_place
from rapidbaxter.tasks import sorting as sorting
from rapidbaxter.tasks import table_area as table_area

__version__ = "0.1.0"

__all__ = [
    "ARM",
    "CANCELLED",
    "DEFERRED",
    "DONE",
    "FAILURE",
    "HELD",
    "LAST_ARM",
    "PLACED",
    "PROBLEM",
    "SKIPPED",
    "SUCCESS",
    "TARGET",
    "ActionCancelled",
    "ActionStatus",
    "ActionTimeout",
    "AimAtPlaced",
    "ArmCoordinator",
    "ArmsConflict",
    "BlackboardKey",
    "BlindSearch",
    "BoxPlace",
    "Busy",
    "Cell",
    "ClearTheWayState",
    "Concurrence",
    "ConfigurationError",
    "CoordinationOptions",
    "DecideArmState",
    "DemoOptions",
    "DemoResult",
    "Done",
    "DroppedPiece",
    "ExecutionFailed",
    "Face",
    "FaceLogger",
    "Faces",
    "FellOutOfPlace",
    "FocusState",
    "GraspGenerator",
    "GraspState",
    "HandOver",
    "HandToTheOtherArm",
    "JointTrajectory",
    "KinematicCalibration",
    "KnownEnvironment",
    "LeaveSharedAreaState",
    "LostPieces",
    "MissedGrasp",
    "MoveGroup",
    "NoIKSolution",
    "OtherArmInTheWay",
    "OtherArmState",
    "ParkArm",
    "PerceivedObject",
    "PerceptionService",
    "PlaceGenerator",
    "PlaceState",
    "PlannerOptions",
    "PlanningError",
    "PlanningFailed",
    "PlanningScene",
    "PlanningTimeout",
    "Pose",
    "RapidBaxterError",
    "Reserving",
    "Robot",
    "RobotFailure",
    "RosRobot",
    "Scenario",
    "ScenarioError",
    "SearchArea",
    "SearchState",
    "SideGrasp",
    "SimRobot",
    "SimServerProcess",
    "SkipTargetState",
    "SpectrumPlace",
    "State",
    "StateMachine",
    "StateMachineBuilder",
    "TaskContext",
    "TaskState",
    "Team",
    "TellTheOtherArm",
    "TimingOptions",
    "TopGrasp",
    "UseArm",
    "WaitForWork",
    "YieldToTheOtherArm",
    "around_the_work_area",
    "calibrate_robot",
    "ensure_master",
    "load_scenario",
    "open_cell",
    "pick",
    "pick_and_place",
    "pieces_in_place",
    "place",
    "run_demo",
    "sorting",
    "table_area",
    "top_down_rotation",
]
