"""The referee of a run: ground truth for scoring it — where the pieces truly are, what
touched what, which pieces were knocked — from the simulator in this process, or from a
sim-server's ground-truth topic through ROS (none on a real robot)."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, Protocol

from rapidbaxter.geometry import Pose
from rapidbaxter.robot import Robot, SimRobot
from rapidbaxter.scenario import Scenario
from rapidbaxter.scenario.fixed import box_body_name
from rapidbaxter.sim.workcell_error import WorkcellError


class Referee(Protocol):
    """Ground truth for scoring a run: where the pieces truly are, what touched what."""

    def piece_poses(self) -> dict[str, Pose]: ...

    def piece_colours(self) -> dict[str, str]: ...

    @property
    def disallowed_contacts(self) -> list[dict[str, Any]]: ...

    @property
    def disturbances(self) -> list[dict[str, Any]]: ...

    @property
    def workcell_error(self) -> WorkcellError: ...

    @property
    def false_reports(self) -> int: ...

    @property
    def min_arm_distance(self) -> float:
        """m; the smallest distance between the two arms over the run."""
        ...


class SimReferee:
    """The in-process simulator's ground truth."""

    def __init__(self, robot: SimRobot) -> None:
        self._robot = robot

    def piece_poses(self) -> dict[str, Pose]:
        return self._robot.sim.piece_poses()

    def piece_colours(self) -> dict[str, str]:
        return dict(self._robot.sim.layout.piece_colors)

    @property
    def disallowed_contacts(self) -> list[dict[str, Any]]:
        return self._robot.sim.audit.disallowed()

    @property
    def disturbances(self) -> list[dict[str, Any]]:
        return [d.summary() for d in self._robot.sim.audit.disturbances]

    @property
    def workcell_error(self) -> WorkcellError:
        return self._robot.sim.workcell_error

    @property
    def false_reports(self) -> int:
        return self._robot.false_reports

    @property
    def min_arm_distance(self) -> float:
        return self._robot.sim.arm_clearance.min_distance


def pieces_truth(robot: Robot) -> Callable[[], dict[str, tuple[Pose, str]]] | None:
    """Where the pieces truly are, as the live view shows them: the simulator's, or
    the sim-server's latest ground truth through ROS (none on a real robot)."""
    if isinstance(robot, SimRobot):
        referee: Any = SimReferee(robot)
        return lambda: _with_colours(referee)

    def latest() -> dict[str, tuple[Pose, str]]:
        truth = getattr(robot, "ground_truth", None)
        return _with_colours(truth) if truth is not None else {}

    return latest


def _with_colours(referee: Any) -> dict[str, tuple[Pose, str]]:
    colours = referee.piece_colours()
    return {n: (p, colours.get(n, "")) for n, p in referee.piece_poses().items()}


def merge_referee_events(
    path: Path, contacts: list[dict[str, Any]], disturbances: list[dict[str, Any]]
) -> None:
    """Put what the referee saw into the run's event log, in time order: a
    ``contact`` event per disallowed contact (its ``contact`` says which kind: ``self``,
    ``robot-world``) and a ``disturbed`` event per piece moved while no gripper held it. (The robot did not know of them as they happened; the
    referee's times are robot times, as the log's.)"""
    if not contacts and not disturbances:
        return
    lines = path.read_text().splitlines()
    events = [json.loads(line) for line in lines if line]
    referee = [{"t": c["t"], "kind": "contact", "bodies": c["bodies"], "contact": c["kind"],
                "depth_mm": c["depth_mm"]} for c in contacts]  # fmt: skip
    referee += [{**d, "kind": "disturbed"} for d in disturbances]
    merged = sorted(events + referee, key=lambda e: e["t"])  # stable: the log's order kept
    path.write_text("".join(json.dumps(e) + "\n" for e in merged))


def pieces_in_place(referee: Referee | SimRobot, scenario: Scenario) -> list[str]:
    """Ground truth, for scoring: the pieces lying in the box of their colour (where
    the box truly is), or on the colour strip in their colour's slot."""
    if isinstance(referee, SimRobot):
        referee = SimReferee(referee)
    out = []
    error = referee.workcell_error
    boxes = {
        b.color: replace(b, x=b.x + dx, y=b.y + dy)
        for i, b in enumerate(scenario.boxes)
        for dx, dy, _ in [error.offset_of(box_body_name(i, b.color))]
    }
    strip, t = scenario.strip, scenario.table
    colours = referee.piece_colours()
    for name, pose in referee.piece_poses().items():
        colour = colours[name]
        x, y = float(pose.position[0]) - t.center_x, float(pose.position[1])
        if colour in boxes:
            b = boxes[colour]
            if abs(x - b.x) < b.size[0] / 2 + 0.01 and abs(y - b.y) < b.size[1] / 2 + 0.01:
                out.append(name)
                continue
        if strip is not None and colour in strip.colors:
            slot = (strip.x_to - strip.x_from) / len(strip.colors)
            lo = strip.x_from + strip.colors.index(colour) * slot
            if lo - 0.01 <= x <= lo + slot + 0.01 and abs(y - strip.y) < strip.width / 2 + 0.02:
                out.append(name)
    return out
