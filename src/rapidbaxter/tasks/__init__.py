"""The state-machine framework (thesis §2.5, §4.4) and, later, its stock states."""

from rapidbaxter.tasks.builder import MachineDefinitionError, StateMachineBuilder
from rapidbaxter.tasks.context import Blackboard, BlackboardKey, TaskContext, TaskState
from rapidbaxter.tasks.machine import InvalidOutcome, StateMachine, TransitionRecord
from rapidbaxter.tasks.state import CANCELLED, FAILURE, SUCCESS, State
from rapidbaxter.tasks.states import (
    ARM,
    HELD,
    LAST_ARM,
    TARGET,
    DecideArmState,
    FocusState,
    GraspState,
    LeaveSharedAreaState,
    PlaceState,
    SearchState,
)

__all__ = [
    "ARM",
    "CANCELLED",
    "FAILURE",
    "HELD",
    "LAST_ARM",
    "SUCCESS",
    "TARGET",
    "Blackboard",
    "BlackboardKey",
    "DecideArmState",
    "FocusState",
    "GraspState",
    "InvalidOutcome",
    "LeaveSharedAreaState",
    "MachineDefinitionError",
    "PlaceState",
    "SearchState",
    "State",
    "StateMachine",
    "StateMachineBuilder",
    "TaskContext",
    "TaskState",
    "TransitionRecord",
]
