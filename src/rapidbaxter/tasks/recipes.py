"""Machines the demos are made of: the single-arm pick-and-place machine (thesis
figure 38) and the sorting loop around it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.manipulation import GraspGenerator, PlaceGenerator, PutBack
from rapidbaxter.motion import SearchArea
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.scenario import TableSpec
from rapidbaxter.tasks.builder import StateMachineBuilder
from rapidbaxter.tasks.machine import StateMachine
from rapidbaxter.tasks.states import (
    AimAtPlaced,
    ClearTheWayState,
    Done,
    FocusState,
    GraspState,
    LostPieces,
    ParkArm,
    PlaceState,
    SearchState,
    SkipTargetState,
    UseArm,
    YieldToTheOtherArm,
)

Where = PlaceGenerator | Callable[[PerceivedObject], Pose]
"""Where a held piece goes: a place strategy, or any callable from the piece to a pose."""


def table_area(table_centre: tuple[float, float, float], size: tuple[float, float]) -> SearchArea:
    """The search rectangle over the table's working area (base frame)."""
    x, y, z = table_centre
    return SearchArea(Pose(np.array([x - size[0] / 2, y - size[1] / 2, z])), *size)


def pick_and_place(
    side: str,
    where: Where,
    grasp: GraspGenerator | None = None,
    *,
    clear_the_way: bool = False,
    at_once: bool = False,
) -> StateMachine:
    """One arm takes the chosen piece to where it belongs: focus → grasp → place,
    after the other arm turned aside if it reached into the middle (``clear_the_way``:
    where both arms work in turn). With ``at_once`` (both arms working at the same
    time), a focus, grasp or place that finds no way waits for the other arm to move
    on and tries again (:class:`YieldToTheOtherArm`), and a piece that still finds no
    way down goes back where it was found, to be taken again; in turn, a piece that
    finds no way to where it goes is put back where it was found and left for later
    (``skip``). Outcomes: ``placed``;
    ``lost`` (missed or dropped: search again); ``skip`` (it cannot be taken: give up
    on it); ``failure``."""
    b = StateMachineBuilder(f"{side}_arm", outcomes=("placed", "lost", "skip", "failure"))
    b.add("use_arm", UseArm(side), success="clear" if clear_the_way else "focus",
          failure="failure")  # fmt: skip
    if clear_the_way:
        b.add("clear", ClearTheWayState(), success="focus", failure="failure")
    no_grasp, no_place = ("yield_grasp", "yield_place") if at_once else ("skip", "put_back")
    b.add("focus", FocusState(), success="grasp", failure=no_grasp)
    b.add("grasp", GraspState(grasp), success="place", missed="lost", failure=no_grasp)
    b.add("place", PlaceState(where), success="placed", dropped="lost", failure=no_place)
    if at_once:
        b.add("yield_grasp", YieldToTheOtherArm(side), again="focus", stuck="skip",
              failure="failure")  # fmt: skip
        # Still no way down: back where it was found, to be taken again later.
        b.add("yield_place", YieldToTheOtherArm(side), again="place", stuck="put_back",
              failure="failure")  # fmt: skip
        b.add("put_back", PlaceState(PutBack()), success="lost", dropped="lost",
              failure="failure")  # fmt: skip
    else:
        # No way to put it where it goes: back where it was found, and left for later
        # (or for the other arm), instead of ending the demo with it in the hand.
        b.add("put_back", PlaceState(PutBack()), success="later", dropped="lost",
              failure="failure")  # fmt: skip
        b.add("later", AimAtPlaced(), success="skip", failure="failure")
    return b.initial("use_arm").build()


def sorting(
    name: str, area: SearchArea, arm: str, worker: StateMachine, wider: SearchArea | None = None
) -> StateMachine:
    """Park the other arm, search the table, let ``worker`` take the piece found, again
    until none is left (thesis figure 38). With ``wider``, a piece that slipped out of
    the gripper and was not found again is looked for there (once) before the end;
    one that perception holds outside the areas (seen beside the box it fell out of)
    is taken from where it lies.

    The working arm's camera searches alone. Tried (6a4cbb6 and after): both cameras,
    each arm its side, the other arm parked again before the worker went. Searching
    and parking took 13.0 robot s against 15.0 in the rainbow demo's seed 0, but 18.6
    against 17.9 in the boxes demo's seed 1: not worth the other arm's trips (and two
    arms sweeping at once had met, see ``BlindSearch``)."""
    other = "right" if arm == "left" else "left"
    b = StateMachineBuilder(name)
    b.add("park", ParkArm(other), success="search", failure="failure")
    b.add("search", SearchState(area, sides=[arm]), found=worker.name,
          not_found="lost" if wider is not None else "done", failure="failure")  # fmt: skip
    if wider is not None:
        b.add("lost", LostPieces(), found=worker.name, lost="look_further", none="done")
        b.add("look_further", SearchState(wider, sides=[arm]), found=worker.name,
              not_found="done", failure="failure")  # fmt: skip
    b.add("done", Done(), success="success", failure="failure")
    b.add(worker.name, worker, placed="search", lost="search", skip="skip", failure="failure")
    b.add("skip", SkipTargetState(), success="search", failure="failure")
    return b.initial("park").build()


WIDER = 0.10
"""m beyond the working area that a piece lost out of a gripper is looked for."""


def around_the_work_area(table: TableSpec, margin: float = WIDER) -> SearchArea:
    """The table top within ``margin`` of the working area (where a piece flung out of a
    gripper lands), as a search area (base frame)."""
    wx, wy = table.work_area[0] / 2, table.work_area[1] / 2
    x0 = max(table.near_edge, table.center_x - wx - margin)
    x1 = min(table.near_edge + table.size[0], table.center_x + wx + margin)
    y = min(table.size[1] / 2, wy + margin)
    return SearchArea(Pose(np.array([x0, -y, table.top_z])), x1 - x0, 2 * y)
