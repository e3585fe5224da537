"""Named arm configurations.

``neutral`` is the SRDF's group state. ``untucked`` (alias ``ready``) is the pose
Rethink's SDK moves to with ``tuck_arms.py -u`` (baxter_tools, ``tuck_arms.py``): arms
raised in front of the body, grippers pointing forward-down over the table, hand
cameras looking at the workspace. ``parked`` turns an arm aside (see below).
"""

from __future__ import annotations

from types import MappingProxyType

from rapidbaxter.errors import UnknownName
from rapidbaxter.model.description import BaxterDescription

# baxter_tools/scripts/tuck_arms.py, 'untuck' (s0, s1, e0, e1, w0, w1, w2).
_UNTUCKED: dict[str, tuple[float, ...]] = {
    "left": (-0.08, -1.0, -1.19, 1.94, 0.67, 1.03, -0.50),
    "right": (0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.50),
}
# ``parked``: untucked with the shoulder turned 0.9 rad outward, so the hand is over the
# table's side, out of the other arm's way (single-arm demos park the idle arm there).
_PARKED: dict[str, tuple[float, ...]] = {
    "left": (0.9, *_UNTUCKED["left"][1:]),
    "right": (-0.9, *_UNTUCKED["right"][1:]),
}
_ALIASES = MappingProxyType({"ready": "untucked"})


def pose_names(desc: BaxterDescription) -> tuple[str, ...]:
    return (*desc.group_states, "untucked", "parked", *_ALIASES)


def named_pose(desc: BaxterDescription, name: str, side: str) -> tuple[float, ...]:
    """The 7 joint values of arm ``side`` in the named pose ``name``."""
    arm = desc.arm(side)
    name = _ALIASES.get(name, name)
    if name == "untucked":
        return _UNTUCKED[arm.side]
    if name == "parked":
        return _PARKED[arm.side]
    if name in desc.group_states:
        state = desc.group_states[name]
        return tuple(state[j] for j in arm.joints)
    raise UnknownName("named pose", name, pose_names(desc))
