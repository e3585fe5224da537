"""The exception root of rapidbaxter.

Every error the framework raises on purpose derives from :class:`RapidBaxterError`,
so a demo can catch the framework's failures without catching programming errors.
Messages say what was wrong and how to fix it (thesis §2.5).

Two families:

* *misuse* (:class:`ConfigurationError` and its children): bad input from the user —
  a malformed scenario, a trajectory with a bad point. Raised at once.
* *robot failures* (:class:`RobotFailure` and its children): expected outcomes of
  acting in the world — a trajectory that did not finish, a missed grasp. States turn
  them into transitions.
"""

from __future__ import annotations


class RapidBaxterError(Exception):
    """Root of every error raised by rapidbaxter."""


class ConfigurationError(RapidBaxterError, ValueError):
    """The user gave something malformed; the message says what and how to fix it."""


class DescriptionError(ConfigurationError):
    """The Baxter URDF/SRDF could not be found or does not hold what is needed."""


class ScenarioError(ConfigurationError):
    """A workcell scenario is malformed.

    Attributes:
        field: dotted path of the offending field, e.g. ``pieces[3].color``.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"scenario field '{field}': {message}")


class TrajectoryError(ConfigurationError):
    """A joint trajectory is malformed (names the point and the joint)."""


class UnknownName(ConfigurationError, KeyError):
    """A name (joint, arm, camera, pose) that does not exist; lists the valid ones."""

    def __init__(self, kind: str, name: str, valid: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        super().__init__(f"unknown {kind} '{name}'; valid {kind}s are: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class RobotFailure(RapidBaxterError):
    """An expected failure of acting in the world; recoverable by the caller."""

    fatal = False
    """A failure no retry can mend (the robot is gone): a state machine leaves through
    ``failure`` at once instead of trying again."""


class RobotConnectionLost(RobotFailure):
    """The robot stopped answering (no joint states within the liveness timeout)."""

    fatal = True


class ClockUntrusted(RobotFailure):
    """The robot's time stamps disagree with this computer's clock beyond the
    tolerance: the robot refuses to move until the clocks are synchronised."""

    fatal = True


class RobotUnreachable(ConfigurationError):
    """No robot to connect to (no ROS master, or nothing publishing its state)."""


class ActionCancelled(RobotFailure):
    """A long action was cancelled before it finished."""

    fatal = True  # no retry, no fallback: every caller lets it through to the machine


class ActionTimeout(RobotFailure, TimeoutError):
    """Waiting on a long action ran out of time; the action itself goes on."""


class PlanningError(RobotFailure):
    """Motion planning found no way to the goal; the message names the arm, the goal
    and what was tried."""


class NoIKSolution(PlanningError):
    """No joint values put the end effector at the requested pose within the limits."""


class StartInCollision(PlanningError):
    """The robot's current configuration is already in collision in the planning scene."""


class GoalInCollision(PlanningError):
    """Every goal configuration found is in collision."""


class PlanningTimeout(PlanningError, TimeoutError):
    """The planner used its whole time budget without finding a path."""


class PlanningFailed(PlanningError):
    """Planning or path following failed for another reason (e.g. a Cartesian path
    could not be completed, or the executed motion left the plan)."""


class ExecutionFailed(RobotFailure):
    """The arm did not complete a planned motion (the controller failed, or the arm
    ended away from the goal); the message says how far off it was."""
