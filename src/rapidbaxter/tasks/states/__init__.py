"""The stock states (thesis §4.4): search, focus, grasp, place, decide arm, leave the
shared area. They read and write the blackboard under the keys of
:mod:`rapidbaxter.tasks.keys`, so that a machine of them needs no glue."""

from rapidbaxter.tasks.keys import (
    ARM,
    DEFERRED,
    DONE,
    HELD,
    LAST_ARM,
    PLACED,
    PROBLEM,
    SKIPPED,
    TARGET,
)
from rapidbaxter.tasks.states.arms import (
    ClearTheWayState,
    DecideArmState,
    LeaveSharedAreaState,
    OtherArmState,
    ParkArm,
    UseArm,
    reaches_into,
)
from rapidbaxter.tasks.states.flow import Branch
from rapidbaxter.tasks.states.handling import (
    AimAtPlaced,
    Done,
    GraspState,
    LostPieces,
    PlaceState,
    SkipTargetState,
)
from rapidbaxter.tasks.states.looking import (
    FocusState,
    LookWhileWaiting,
    SearchState,
    put_down_anywhere,
)
from rapidbaxter.tasks.states.team import (
    Busy,
    Finished,
    HandToTheOtherArm,
    Reserving,
    Team,
    TellTheOtherArm,
    WaitForWork,
    YieldToTheOtherArm,
)

__all__ = [
    "ARM",
    "DEFERRED",
    "DONE",
    "HELD",
    "LAST_ARM",
    "PLACED",
    "PROBLEM",
    "SKIPPED",
    "TARGET",
    "AimAtPlaced",
    "Branch",
    "Busy",
    "ClearTheWayState",
    "DecideArmState",
    "Done",
    "Finished",
    "FocusState",
    "GraspState",
    "HandToTheOtherArm",
    "LeaveSharedAreaState",
    "LookWhileWaiting",
    "LostPieces",
    "OtherArmState",
    "ParkArm",
    "PlaceState",
    "Reserving",
    "SearchState",
    "SkipTargetState",
    "Team",
    "TellTheOtherArm",
    "UseArm",
    "WaitForWork",
    "YieldToTheOtherArm",
    "put_down_anywhere",
    "reaches_into",
]
