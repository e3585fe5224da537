"""Table 3's naive column: the same episodes — the same scenario and seeds, the same
simulated robot, cameras and marker detector — run the way the thesis's first
implementation worked: a script, not a state machine, that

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
the piece lies on, the top grasp and the same straight approach
(:data:`~rapidbaxter.manipulation.pick.APPROACH_TIMING`).
"""

from __future__ import annotations

import time
from collections import Counter
from contextlib import AbstractContextManager

import numpy as np

from rapidbaxter.bench.table3_columns import Column, Sum
from rapidbaxter.demos import pieces_in_place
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
from rapidbaxter.timeline import Timeline

MAX_TRIES = 4  # the naive script's tries of one piece: 3 retries, as the thesis's script saw
LOOK = 0.5  # s the naive script waits at each search view for frames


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
    total = Sum()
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
                      timeline.breakdown(sim), timeline.motion_union(),
                      timeline.wall().get("planning", 0.0))  # fmt: skip
        finally:
            picker.close()
            robot.close()
    return total.column()
