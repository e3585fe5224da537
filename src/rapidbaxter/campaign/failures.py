"""Failure modes, named from a run's event log and summary.

Every failed grasp, dropped piece, planning failure, place without room, timeout,
disallowed contact, disturbed piece and unsorted piece of an episode is one
:class:`Failure`; a demo that ends ``success`` with pieces left on the table is one
too (``false_success``: the face said "All done!" when it was not), and so is each
piece left that a demo ending in failure did not name as left (``unreported_piece``:
it took the piece as put, or never saw it)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

FAILURE_MODES: dict[str, str] = {
    "failed_grasp": "the gripper closed on nothing",
    "planning_failure": "no reachable grasp, or no plan to the piece or its place",
    "place_without_room": "no room to put the piece down (a full hand-over border)",
    "dropped_piece": "the piece slipped out of the gripper on the way",
    "fell_out": "the piece let go was seen outside its box or slot, to be taken again",
    "gave_up": "a piece given up on (skipped for good)",
    "timeout": "the run was stopped at its time limit",
    "demo_failure": "the demo ended in failure",
    "crash": "the episode raised an error (a bug)",
    "contact": "a disallowed contact (robot and world, or the robot with itself)",
    "disturbance": "a piece moved while no gripper held it",
    "unsorted_piece": "a piece left where its colour does not belong",
    "held_at_end": "an arm ended the run holding a piece",
    "false_success": "the demo said it was done with pieces unsorted",
    "unreported_piece": "a piece left unsorted that the demo's end did not name as left",
}
"""Mode → what it means (the report's legend)."""

HELD_HEIGHT = 0.05
"""m above the table top: an unsorted piece higher than this is in a gripper."""


@dataclass(frozen=True)
class Failure:
    """One thing that went wrong: its mode, robot time (s; -1 at the run's end), the
    piece's marker (-1 when none) and what the log said."""

    mode: str
    t: float = -1.0
    marker: int = -1
    detail: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def classify(
    events: Iterable[Mapping[str, Any]], summary: Mapping[str, Any], table_z: float
) -> list[Failure]:
    """The failures of a run, in time order, from its ``events.jsonl`` records and its
    ``summary.json`` (``table_z``: the table top's height, for pieces left in the air)."""
    out: list[Failure] = []
    for e in events:
        kind, result, t = e.get("kind"), e.get("result"), float(e.get("t", -1.0))
        marker, message = int(e.get("marker", -1)), str(e.get("message", ""))
        if kind == "grasp" and result == "missed":
            out.append(Failure("failed_grasp", t, marker, message))
        elif kind == "grasp" and result == "failure":
            out.append(Failure("planning_failure", t, marker, message))
        elif kind == "place" and result == "dropped":
            mode = "fell_out" if e.get("fell_out") else "dropped_piece"
            out.append(Failure(mode, t, marker, message))
        elif kind == "place" and result == "failure":
            mode = "place_without_room" if "no room" in message else "planning_failure"
            out.append(Failure(mode, t, marker, message))
        elif kind == "skip":
            out.append(Failure("gave_up", t, marker, str(e.get("reason", ""))))
        elif kind == "contact":
            out.append(Failure("contact", t, -1, " – ".join(e.get("bodies", []))))
        elif kind == "disturbed":
            detail = f"{e.get('piece')} moved {e.get('moved_mm')} mm by {e.get('by') or '?'}"
            out.append(Failure("disturbance", t, -1, detail))
    outcome = summary.get("outcome")
    if outcome == "cancelled" and not summary.get("interrupted"):
        out.append(Failure("timeout", detail=f"{summary.get('sim_seconds')} robot s"))
    elif outcome == "failure":
        out.append(Failure("demo_failure", detail=str(summary.get("error", ""))))
    unsorted = list(summary.get("unsorted", []))
    for u in unsorted:
        held = float(u["at"][2]) > table_z + HELD_HEIGHT
        mode = "held_at_end" if held else "unsorted_piece"
        out.append(Failure(mode, detail=f"{u['colour']} {u['piece']} at {u['at']} m"))
    if outcome == "success" and unsorted:
        out.append(Failure("false_success", detail=f"{len(unsorted)} pieces unsorted"))
    named = [e for e in events if e.get("kind") == "left"]
    if outcome != "success" and named:
        said = {p.get("marker") for p in named[-1].get("pieces", [])}
        for u in unsorted:
            marker = u.get("marker")
            if marker is not None and marker not in said:
                at = u["at"]
                out.append(Failure("unreported_piece", marker=int(marker),
                                   detail=f"{u['colour']} {u['piece']} at {at} m"))  # fmt: skip
    return out
