"""The state-machine framework (thesis §2.5, §4.4) and, later, its stock states."""

from rapidbaxter.tasks.builder import MachineDefinitionError, StateMachineBuilder
from rapidbaxter.tasks.context import Blackboard, BlackboardKey, TaskContext, TaskState
from rapidbaxter.tasks.machine import InvalidOutcome, StateMachine, TransitionRecord
from rapidbaxter.tasks.state import CANCELLED, FAILURE, SUCCESS, State

__all__ = [
    "CANCELLED",
    "FAILURE",
    "SUCCESS",
    "Blackboard",
    "BlackboardKey",
    "InvalidOutcome",
    "MachineDefinitionError",
    "State",
    "StateMachine",
    "StateMachineBuilder",
    "TaskContext",
    "TaskState",
    "TransitionRecord",
]
