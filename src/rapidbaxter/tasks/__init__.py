"""The state-machine framework (thesis §2.5, §4.4) and its stock states."""

from rapidbaxter.tasks.builder import MachineDefinitionError, StateMachineBuilder
from rapidbaxter.tasks.context import (
    Blackboard,
    BlackboardKey,
    Event,
    GraspTally,
    TaskContext,
    TaskLog,
    TaskState,
)
from rapidbaxter.tasks.machine import InvalidOutcome, StateMachine, TransitionRecord
from rapidbaxter.tasks.state import CANCELLED, FAILURE, SUCCESS, State
from rapidbaxter.tasks.states import (
    ARM,
    DONE,
    HELD,
    LAST_ARM,
    PROBLEM,
    SKIPPED,
    TARGET,
    DecideArmState,
    FocusState,
    GraspState,
    LeaveSharedAreaState,
    PlaceState,
    SearchState,
    SkipTargetState,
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
    "DecideArmState",
    "Event",
    "FocusState",
    "GraspState",
    "GraspTally",
    "InvalidOutcome",
    "LeaveSharedAreaState",
    "MachineDefinitionError",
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
]
