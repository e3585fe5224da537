"""``rapidbaxter bench table3``: the thesis's table 3 (ch. 7) in simulation.

The framework column runs the ``rainbow`` demo (search, focus, collision-checked
pick and place with retries) on seeded episodes of the scenario until the grasps
asked for are made. The naive column runs the same episodes — the same scenario and
seeds, the same simulated robot, cameras and marker detector — the way the thesis's
first implementation worked: a script, not a state machine, that

- moves by IK alone, straight through joint space, checking no collisions;
- looks at the table once per round from the search views and grasps from what it
  saw there (no focus state, no closer look);
- takes each camera frame's markers as they are (no marker filtering: every
  detection is accepted at once and forgotten at the next frame without it);
- makes one attempt per piece per round and never retries a stage; a piece it
  missed is tried again in a later round, with three retries at most (four tries in
  all: the thesis's naive script saw up to three retries).

What it shares with the framework, because the framework does not add it: the idle
arm parked aside (as the demo's first state does), the grasp height from the table
the piece lies on, the top grasp and the same slow straight approach
(:data:`~rapidbaxter.manipulation.pick.APPROACH_TIMING`).

Pieces sorted are counted from the simulator's ground truth, contacts and disturbed
pieces from its audit, for both columns alike.

With ``--backend ros`` the framework column is measured a second time through ROS
(``framework_ros``): each episode against a ``sim-server`` of its own, in real time.
Its ``sim_s_per_grasp`` is then ROS time, which, unlike simulated time, goes on while
the workstation plans — as on a real robot.
"""

from __future__ import annotations

import time
from collections import Counter
from contextlib import AbstractContextManager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rapidbaxter.demos import DemoOptions, pieces_in_place, run_demo
from rapidbaxter.demos.rainbow import ARM
from rapidbaxter.errors import ConfigurationError, RobotFailure
from rapidbaxter.geometry import Pose, yaw_of
from rapidbaxter.manipulation import SpectrumPlace, TopGrasp
from rapidbaxter.manipulation.pick import APPROACH_TIMING
from rapidbaxter.model import named_pose
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import BlindSearch, MoveGroup, PlanningScene, SearchArea, TimingOptions
from rapidbaxter.perception import PerceivedObject, PerceptionService
from rapidbaxter.perception.filters import MarkerFilterOptions
from rapidbaxter.perception.service import PerceptionOptions
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario import Scenario, load_scenario
from rapidbaxter.sim.contacts import disturbed_pieces
from rapidbaxter.timeline import OTHER, PARTS, Timeline

MAX_TRIES = 4  # the naive script's tries of one piece: 3 retries, as the thesis's script saw
LOOK = 0.5  # s the naive script waits at each search view for frames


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


class _Sum:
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


def episodes(grasps: int, per_episode: int) -> list[int]:
    """Pieces per episode: ``grasps`` in all, ``per_episode`` at most in each."""
    full, rest = divmod(grasps, per_episode)
    return [per_episode] * full + ([rest] if rest else [])


def framework(scenario: str, counts: list[int], seed: int, realism: str | None,
              out: Path, backend: str = "sim") -> Column:  # fmt: skip
    """The rainbow demo on each episode (through ROS: each against a sim-server of
    its own, started for it)."""
    total = _Sum()
    for i, k in enumerate(counts):
        options = DemoOptions(
            demo="rainbow",
            scenario=scenario,
            seed=seed + i,
            pieces=k,
            realism=realism if backend == "sim" else None,  # the sim-server's, through ROS
            out=out / f"framework_{backend}_{i}",
            backend=backend,
        )
        if backend == "ros":
            from rapidbaxter.robot.ros.launch import SimServerProcess

            with SimServerProcess(scenario, seed=seed + i, pieces=k, realism=realism):
                r = run_demo(options)
        else:
            r = run_demo(options)
        # Attempts that found no way to the piece are failures of the grasp too.
        total.add(r.grasps, r.missed + r.failed, r.max_retries, r.pieces_sorted,
                  r.pieces_total, r.disallowed_contacts, r.disturbed_pieces, r.sim_seconds,
                  r.wall_seconds, r.breakdown, r.motion_seconds,
                  r.planning_wall_seconds)  # fmt: skip
    return total.column()


class NaivePicker:
    """The thesis's first implementation, on the same robot interface."""

    def __init__(self, robot: SimRobot, scenario: Scenario, side: str = ARM) -> None:
        self.robot, self.side = robot, side
        # The scene holds the workcell for the grasp height rule; the move group is
        # used for its IK and timing only (no motion is collision-checked).
        self.scene = PlanningScene()
        self.scene.add_workcell(robot.workcell)
        self.timeline = Timeline(robot.clock.now)
        self.group = MoveGroup(robot, side, self.scene, timeline=self.timeline)
        other = "right" if side == "left" else "left"
        self.idle = MoveGroup(robot, other, self.scene, timeline=self.timeline)
        raw = MarkerFilterOptions(add_after=0, remove_after=1, max_height=10.0,
                                  max_mean_jump=1e9, alpha=1.0)  # fmt: skip
        self.perception = PerceptionService(
            robot, options=PerceptionOptions(filters=raw), cameras=[side]
        ).start()
        t, s = scenario.table, scenario.strip
        if s is None:
            raise ConfigurationError(
                f"table3 sorts along a colour strip; scenario {scenario.name!r} has none"
            )
        self.strip = SpectrumPlace(
            s.y, t.center_x + s.x_from, t.center_x + s.x_to, s.colors, t.top_z, s.width
        )
        x, y, z = t.center_x, 0.0, t.top_z
        w, h = t.work_area
        area = SearchArea(Pose(np.array([x - w / 2, y - h / 2, z])), w, h)
        search = BlindSearch([self.group])
        self.views = [search.ee_targets(side, p, area)[0] for p in search.views(area, [side])[side]]
        self.grasp = TopGrasp()
        self.tries: Counter[int] = Counter()
        self.placed: set[int] = set()
        self.missed = 0
        self.grasps = 0

    def close(self) -> None:
        self.perception.stop()

    def part(self, name: str) -> AbstractContextManager[None]:
        return self.timeline.part(self.side, name)

    def move(self, pose: Pose, timing: TimingOptions | None = None) -> None:
        """IK from where the arm is, then straight there in joint space."""
        q0 = self.group.sync()
        with self.part("planning"):
            q = self.group.ik.solve(pose, q0)
        self.group.execute(self.group.timed(np.array([q0, q]), timing=timing))

    def park_idle_arm(self) -> None:
        """The other arm turned aside, straight in joint space (as the demo's first
        state parks it, there by a planned move)."""
        q0 = self.idle.sync()
        q = np.array(named_pose(self.robot.sim.desc, "parked", self.idle.side))
        with self.timeline.part(self.idle.side, "park"):
            self.idle.execute(self.idle.timed(np.array([q0, q])))

    def look(self) -> list[PerceivedObject]:
        """The pieces seen from the search views (the last frame's markers of each)."""
        seen: dict[int, PerceivedObject] = {}
        for view in self.views:
            with self.part("search"):
                try:
                    self.move(view)
                except RobotFailure:
                    continue
                self.robot.clock.sleep(LOOK)
            for o in self.perception.world.objects():
                seen[o.marker_id] = o
        return [
            o for o in seen.values()
            if o.marker_id not in self.placed and self.tries[o.marker_id] < MAX_TRIES
        ]  # fmt: skip

    def pick_and_place(self, obj: PerceivedObject) -> None:
        self.tries[obj.marker_id] += 1
        self.grasps += 1
        pose, _, _ = self.grasp.poses(self.grasp.resting(obj, self.scene))[0]
        up = np.array([0.0, 0.0, 0.10])
        gripper = self.group.arm.gripper
        part = self.part
        try:
            with part("open"):
                gripper.open().wait(timeout=3.0)
            with part("pregrasp"):
                self.move(Pose(pose.position + up, pose.quaternion))
            with part("approach"):
                self.move(pose, APPROACH_TIMING)
            with part("close"):
                gripper.close().wait(timeout=3.0)
            with part("lift"):
                self.move(Pose(pose.position + up, pose.quaternion))
        except RobotFailure:
            self.missed += 1
            return
        if not gripper.is_gripping:
            self.missed += 1
            return
        target = self.strip(obj)
        yaw = yaw_of(target) + np.pi / 2
        R = top_down_rotation(yaw)
        down = target.position + np.array([0.0, 0.0, self.grasp.height + 0.01])
        try:
            with part("transport"):
                self.move(Pose.from_rotation(down + up, R))
            with part("place_descent"):
                self.move(Pose.from_rotation(down, R))
            with part("release"):
                gripper.open().wait(timeout=3.0)
            with part("retreat"):
                self.move(Pose.from_rotation(down + up, R))
        except RobotFailure:
            with part("release"):
                gripper.open().wait(timeout=3.0)
        self.placed.add(obj.marker_id)

    def run(self, time_limit: float) -> None:
        end = self.robot.clock.now() + time_limit
        self.park_idle_arm()
        while self.robot.clock.now() < end:
            todo = self.look()
            if not todo:
                return
            for obj in todo:
                self.pick_and_place(obj)


def naive(scenario: str, counts: list[int], seed: int, realism: str | None,
          time_limit: float = 900.0) -> Column:  # fmt: skip
    total = _Sum()
    for i, k in enumerate(counts):
        sc = load_scenario(scenario, seed=seed + i, pieces=k)
        robot = SimRobot(sc, seed=seed + i, realism=realism)
        picker = NaivePicker(robot, sc)
        try:
            wall0 = time.perf_counter()
            t0 = robot.clock.now()
            picker.run(time_limit)
            wall = time.perf_counter() - wall0
            sim = robot.clock.now() - t0
            timeline = picker.timeline
            retries = max((n - 1 for m, n in picker.tries.items() if m in picker.placed), default=0)
            total.add(picker.grasps, picker.missed, retries,
                      len(pieces_in_place(robot, sc)), len(sc.pieces),
                      len(robot.sim.audit.disallowed()),
                      len(disturbed_pieces(robot.sim.audit.disturbances)), sim, wall,
                      timeline.breakdown(sim), sum(timeline.motion.values()),
                      timeline.wall().get("planning", 0.0))  # fmt: skip
        finally:
            picker.close()
            robot.close()
    return total.column()


def run(
    grasps: int = 40,
    seed: int = 0,
    scenario: str = "rainbow",
    realism: str | None = None,
    out: Path = Path("runs/table3"),
    backend: str = "sim",
) -> dict[str, Any]:
    """Table 3. With ``backend="ros"`` the framework column is also measured through
    ROS (``framework_ros``: demo → ROS backend → roscore → sim-server), beside the
    direct one, with the trajectory start latency through ROS."""
    per_episode = len(load_scenario(scenario, seed=seed).pieces)
    counts = episodes(grasps, per_episode)
    result: dict[str, Any] = {
        "scenario": scenario,
        "seed": seed,
        "realism": realism or load_scenario(scenario).realism,
        "framework": asdict(framework(scenario, counts, seed, realism, out)),
    }
    if backend == "ros":
        from rapidbaxter.bench import ros_latency
        from rapidbaxter.robot.ros.launch import ensure_master

        with ensure_master():
            result["framework_ros"] = asdict(
                framework(scenario, counts, seed, realism, out, backend="ros")
            )
            result["start_latency"] = ros_latency.run()
    result["naive"] = asdict(naive(scenario, counts, seed, realism))
    return result


def columns(result: dict[str, Any]) -> list[str]:
    """The columns a result holds, in table order."""
    return [c for c in ("framework", "framework_ros", "naive") if c in result]


def chart(result: dict[str, Any], path: Path) -> Path:
    """A bar chart of the columns (reliability, s per grasp, sorted, contacts, disturbed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("reliability", "grasp reliability", 1.0),
        ("sim_s_per_grasp", "robot-time s per grasp", None),
        ("pieces_sorted", "pieces sorted", None),
        ("disallowed_contacts", "disallowed contacts", None),
        ("disturbed_pieces", "disturbed pieces", None),
    ]
    fig = plt.figure(figsize=(15, 6.4))
    grid = fig.add_gridspec(2, len(panels), height_ratios=[1.0, 0.9])
    axes = [fig.add_subplot(grid[0, i]) for i in range(len(panels))]
    names = columns(result)
    colours = {"framework": "#2a7ab9", "framework_ros": "#5fa35f", "naive": "#c0504d"}
    for ax, (key, title, top) in zip(axes, panels, strict=True):
        values = [result[c][key] for c in names]
        labels = [c.replace("framework_ros", "via ROS") for c in names]
        bars = ax.bar(labels, values, color=[colours[c] for c in names])
        ax.bar_label(bars, labels=[f"{v:g}" for v in values])
        ax.set_title(title)
        if key == "pieces_sorted":
            ax.axhline(result["framework"]["pieces_total"], color="grey", ls="--", lw=1)
        if top is not None:
            ax.set_ylim(0, top * 1.1)
    _breakdown_panel(fig.add_subplot(grid[1, :]), result, names)
    fig.suptitle(
        f"table 3 in simulation: {result['framework']['grasps']} framework grasps, "
        f"{result['naive']['grasps']} naive ({result['scenario']}, {result['realism']})"
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _breakdown_panel(ax: Any, result: dict[str, Any], names: list[str]) -> None:
    """Each column's robot seconds per grasp as a stacked bar of its parts, with the
    motion-only bound marked."""
    import matplotlib.pyplot as plt

    parts = [p for p in (*PARTS, OTHER) if any(result[c]["breakdown"].get(p) for c in names)]
    colours = plt.get_cmap("tab20")(np.linspace(0.0, 1.0, max(len(parts), 2)))
    labels = [c.replace("framework_ros", "via ROS") for c in names]
    left = np.zeros(len(names))
    for part, colour in zip(parts, colours, strict=False):
        widths = np.array([result[c]["breakdown"].get(part, 0.0) for c in names])
        ax.barh(labels, widths, left=left, color=colour, label=part, edgecolor="white", lw=0.5)
        for i, w in enumerate(widths):
            if w >= 0.6:
                ax.text(left[i] + w / 2, i, f"{w:.1f}", ha="center", va="center", fontsize=7)
        left += widths
    for i, c in enumerate(names):
        bound = result[c]["motion_bound_s_per_grasp"]
        ax.plot([bound, bound], [i - 0.4, i + 0.4], color="black", lw=1.5)
        ax.text(left[i] + 0.1, i, f"{left[i]:.1f} s (motion alone {bound:.1f} s)", va="center",
                fontsize=8)  # fmt: skip
    ax.invert_yaxis()
    ax.set_xlim(0, max(left) * 1.3 if len(left) else 1.0)
    ax.set_xlabel("robot seconds per grasp, by part (black line: the trajectories alone)")
    ax.legend(ncol=9, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.28))
