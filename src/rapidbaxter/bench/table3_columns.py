"""A column of table 3, and the sum of episodes that makes one."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from rapidbaxter.timeline import OTHER, PARTS


@dataclass
class Column:
    """One column of table 3 (the JSON keys of the issue)."""

    grasps: int = 0
    missed: int = 0
    max_retries: int = 0
    reliability: float = 1.0
    sim_s_per_grasp: float = 0.0
    wall_s_per_grasp: float = 0.0
    pieces_sorted: int = 0
    pieces_total: int = 0
    disallowed_contacts: int = 0
    disturbed_pieces: int = 0
    episodes: int = 0
    breakdown: dict[str, float] = field(default_factory=dict)
    """Robot seconds per grasp by part of the cycle; they add up to ``sim_s_per_grasp``."""
    motion_bound_s_per_grasp: float = 0.0
    """The trajectories' durations alone, per grasp: the cycle if the arm never stopped."""
    planning_wall_s_per_grasp: float = 0.0
    """Wall seconds of planning per grasp (robot time in the simulator: none)."""


class Sum:
    """Adds up episodes into a :class:`Column`."""

    def __init__(self) -> None:
        self.grasps = self.missed = self.max_retries = self.sorted = self.total = 0
        self.contacts = self.disturbed = self.episodes = 0
        self.sim = self.wall = self.motion = self.planning_wall = 0.0
        self.parts: Counter[str] = Counter()

    def add(self, grasps: int, missed: int, retries: int, sorted_: int, total: int,
            contacts: int, disturbed: int, sim: float, wall: float,
            breakdown: dict[str, float], motion: float,
            planning_wall: float) -> None:  # fmt: skip
        self.parts.update(breakdown)
        self.motion += motion
        self.planning_wall += planning_wall
        self.grasps += grasps
        self.missed += missed
        self.max_retries = max(self.max_retries, retries)
        self.sorted += sorted_
        self.total += total
        self.contacts += contacts
        self.disturbed += disturbed
        self.sim += sim
        self.wall += wall
        self.episodes += 1

    def column(self) -> Column:
        n = max(self.grasps, 1)
        return Column(
            grasps=self.grasps,
            missed=self.missed,
            max_retries=self.max_retries,
            reliability=round(1.0 - self.missed / n, 4) if self.grasps else 1.0,
            sim_s_per_grasp=round(self.sim / n, 2),
            wall_s_per_grasp=round(self.wall / n, 2),
            pieces_sorted=self.sorted,
            pieces_total=self.total,
            disallowed_contacts=self.contacts,
            disturbed_pieces=self.disturbed,
            episodes=self.episodes,
            breakdown={k: round(self.parts[k] / n, 3) for k in (*PARTS, OTHER) if self.parts[k]},
            motion_bound_s_per_grasp=round(self.motion / n, 2),
            planning_wall_s_per_grasp=round(self.planning_wall / n, 3),
        )
