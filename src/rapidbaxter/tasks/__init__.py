"""The state-machine framework (thesis §2.5, §4.4), its stock states, and what a
demo is made of: the cell it runs in and the pick-and-place machines."""

from rapidbaxter.tasks.builder import MachineDefinitionError, StateMachineBuilder
from rapidbaxter.tasks.cell import Cell, open_cell
from rapidbaxter.tasks.concurrence import Concurrence
from rapidbaxter.tasks.context import (
    Blackboard,
    BlackboardKey,
    Event,
    GraspTally,
    TaskContext,
    TaskLog,
    TaskState,
)
from rapidbaxter.tasks.keys import ARM, DONE, HELD, LAST_ARM, PROBLEM, SKIPPED, TARGET
from rapidbaxter.tasks.machine import InvalidOutcome, StateMachine, TransitionRecord
from rapidbaxter.tasks.recipes import Where, pick_and_place, sorting, table_area
from rapidbaxter.tasks.state import CANCELLED, FAILURE, SUCCESS, State
from rapidbaxter.tasks.states import (
    ClearTheWayState,
    DecideArmState,
    Done,
    FocusState,
    GraspState,
    LeaveSharedAreaState,
    OtherArmState,
    ParkArm,
    PlaceState,
    SearchState,
    SkipTargetState,
    UseArm,
    reaches_into,
)

__all__ = [
    "ARM",
    "CANCELLED",
    "DONE",
    "FAILURE",
    "HELD",
    "LAST_ARM",
    "PROBLEM",
    "SKIPPED",
    "SUCCESS",
    "TARGET",
    "Blackboard",
    "BlackboardKey",
    "Cell",
    "ClearTheWayState",
    "Concurrence",
    "DecideArmState",
    "Done",
    "Event",
    "FocusState",
    "GraspState",
    "GraspTally",
    "InvalidOutcome",
    "LeaveSharedAreaState",
    "MachineDefinitionError",
    "OtherArmState",
    "ParkArm",
    "PlaceState",
    "SearchState",
    "SkipTargetState",
    "State",
    "StateMachine",
    "StateMachineBuilder",
    "TaskContext",
    "TaskLog",
    "TaskState",
    "TransitionRecord",
    "UseArm",
    "Where",
    "open_cell",
    "pick_and_place",
    "reaches_into",
    "sorting",
    "table_area",
]
