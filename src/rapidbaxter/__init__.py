"""rapidbaxter: rapid prototyping of demo scenarios on the Rethink Baxter.

The names users write most are available here (``rapidbaxter.StateMachineBuilder``,
``rapidbaxter.FaceLogger``, ``rapidbaxter.SimRobot``); each is imported on first use,
so ``import rapidbaxter`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_PUBLIC = {
    # robot
    "SimRobot": "rapidbaxter.robot",
    "Robot": "rapidbaxter.robot",
    "JointTrajectory": "rapidbaxter.robot",
    "ActionStatus": "rapidbaxter.robot",
    # geometry and scenarios
    "Pose": "rapidbaxter.geometry",
    "load_scenario": "rapidbaxter.sim.scenario",
    # motion
    "MoveGroup": "rapidbaxter.motion",
    "PlanningScene": "rapidbaxter.motion",
    "PlannerOptions": "rapidbaxter.motion",
    "TimingOptions": "rapidbaxter.motion",
    # hri
    "FaceLogger": "rapidbaxter.hri",
    "Faces": "rapidbaxter.hri",
    "Face": "rapidbaxter.hri",
    # tasks
    "State": "rapidbaxter.tasks",
    "TaskState": "rapidbaxter.tasks",
    "TaskContext": "rapidbaxter.tasks",
    "StateMachine": "rapidbaxter.tasks",
    "StateMachineBuilder": "rapidbaxter.tasks",
    "BlackboardKey": "rapidbaxter.tasks",
    "SUCCESS": "rapidbaxter.tasks",
    "FAILURE": "rapidbaxter.tasks",
    "CANCELLED": "rapidbaxter.tasks",
    # errors
    "RapidBaxterError": "rapidbaxter.errors",
    "ConfigurationError": "rapidbaxter.errors",
    "RobotFailure": "rapidbaxter.errors",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'rapidbaxter' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_PUBLIC])
