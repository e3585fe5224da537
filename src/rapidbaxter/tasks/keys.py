"""The blackboard keys the stock states read and write, so that a machine of them
needs no glue: search chooses ``TARGET``, focus refines it, grasp holds it
(``HELD``), place puts it down and adds it to ``DONE``."""

from __future__ import annotations

from dataclasses import dataclass, field

from rapidbaxter.motion import SweepMemory
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.tasks.blackboard import BlackboardKey


@dataclass
class Swept:
    """The views the searches of a machine have looked at (``memory``), and how many
    of the run's events there were when they last did (``mark``): the views hold while
    none of the events since can have moved a piece."""

    memory: SweepMemory = field(default_factory=SweepMemory)
    mark: int = 0


TARGET = BlackboardKey("target", PerceivedObject)
"""The object the next states work on."""
TARGET_ROOM = BlackboardKey("target_room", bool)
"""Whether the search chose ``TARGET`` as having room for the fingers beside it, as far
as it then knew (``FocusState`` reads it: a neighbour its closer view shows there
leaves the piece for later; the next search sets it again)."""
HELD = BlackboardKey("held", PerceivedObject)
"""The object in a gripper."""
ARM = BlackboardKey("arm", str)
"""The arm that works on ``TARGET`` (set by ``DecideArmState``; default: the only one)."""
LAST_ARM = BlackboardKey("last_arm", str)
"""The arm that worked last (for ``LeaveSharedAreaState``)."""
PLACED = BlackboardKey("placed", PerceivedObject)
"""The object put down last (in its place, or for the other arm)."""
DONE = BlackboardKey("done", tuple)
"""Marker ids of the pieces placed (a search looks past them)."""
SKIPPED = BlackboardKey("skipped", tuple)
"""Marker ids of the pieces given up on for good (``SkipTargetState``; a search looks
past them)."""
DEFERRED = BlackboardKey("deferred", tuple)
"""(marker id, pieces placed by then) for each time a piece could not be taken and was
left for later (``SkipTargetState``): a search looks past it until another piece has
been placed since, and the scene has changed."""
IN_THE_WAY = BlackboardKey("in_the_way", bool)
"""After a grasp that found no way with both arms at once: whether the other arm may be
what is in the way (``GraspState`` sets it; ``YieldToTheOtherArm`` waits only then)."""
PROBLEM = BlackboardKey("problem", str)
"""Why the last state that failed did (for the face, the log and the user)."""
SWEPT = BlackboardKey("swept", Swept)
"""What the searches have looked at since the scene last changed (``SearchState``)."""
