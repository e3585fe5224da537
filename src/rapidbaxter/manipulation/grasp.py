"""Grasps: compound motions, and the strategies that make them (thesis §2.4.4, §4.1).

A :class:`Grasp` has three stages: the pre-grasp (where the approach starts, a minimum
distance back along the approach direction), the grasp (the end-effector pose at which
the gripper closes) and the post-grasp (the retreat direction and distance).

:class:`GraspGenerator` is the strategy a grasp state is given (thesis §4.4). Its
base class fills in what depends on the robot — approach and retreat distances, the
check that a candidate has an IK solution and is collision-free — and leaves what
depends on the object to subclasses (a template method, thesis §4.1).
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Iterable
from contextlib import AbstractContextManager
from dataclasses import dataclass, replace

import numpy as np

from rapidbaxter.errors import ConfigurationError, NoIKSolution, PlanningError
from rapidbaxter.geometry import FloatArray, Pose, rz, yaw_of
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import MoveGroup, PlanningScene
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.scenario.checks import corners, rects_overlap
from rapidbaxter.scenario.fixed import TABLE_TOP
from rapidbaxter.scenario.layout import FINGER_REACH, finger_zone

TABLE = TABLE_TOP  # the planning scene's name of the table top
"""The planning scene's name for the table surface."""
REST_SNAP = 0.01
"""m: an object seen less than this above lying on the table (or anywhere below) is
taken to lie on it."""
DOWN = np.array([0.0, 0.0, -1.0])
PRE_POSTURES = 4
"""Arm postures (IK samples) tried for a pre-grasp before the pose is adjusted."""
ADJUST_YAW = np.radians(8.0)
"""rad a grasp is turned when it has no IK solution (the pads still cover the piece)."""
UP = -DOWN
APPROACH_PADDING = 0.005
"""m the fingers keep from what lies beside the piece (its neighbours, a box's wall) on
the straight approach and the lift, instead of the scene's 1 cm. The 1 cm covers what
moves between the checks of a joint path (2 cm apart); a straight line is checked every
5 mm of the hand's travel, and straight down a neighbour's distance from the fingers
does not change: what is left is the few millimetres a neighbour's estimate is off (as
:data:`~rapidbaxter.motion.scene.HELD_PADDING` for the piece in the hand). Measured: the
open fingers' collision boxes (the URDF's, which the simulator collides too) reach
27-28 mm beyond the long side of the piece they are centred on; at 1 cm, a piece nearer
than 38 mm beside it left it no top grasp."""


def approaching(scene: PlanningScene, side: str) -> AbstractContextManager[object]:
    """``side``'s fingers allowed within :data:`APPROACH_PADDING` of the world's objects."""
    return scene.allow_near(f"{side}_fingers", "world", APPROACH_PADDING)


def crowded(obj: PerceivedObject, others: Iterable[PerceivedObject]) -> bool:
    """Whether another object on the table lies where the fingers closing on ``obj``
    from above go (:data:`~rapidbaxter.scenario.layout.FINGER_REACH` beyond its long
    sides, and :data:`APPROACH_PADDING`), as perception has them: its top grasps wait
    for that one to go. (The side grasp's fingers close across the same sides.)"""
    x, y, z = (float(v) for v in obj.position)
    zone = finger_zone(x, y, yaw_of(obj.pose), FINGER_REACH + APPROACH_PADDING)
    for o in others:
        ox, oy, oz = (float(v) for v in o.position)
        if o.name == obj.name or abs(oz - z) > obj.size[2]:
            continue  # itself, or not on the table beside it (held, in a box, stacked)
        if rects_overlap(zone, corners(ox, oy, yaw_of(o.pose), o.size[0], o.size[1]), 0.0):
            return True
    return False


@dataclass(frozen=True)
class Grasp:
    """A grasp of one object.

    Attributes:
        pose: end-effector pose when the gripper closes (base frame).
        approach: unit direction the gripper moves in for the last part.
        pre_distance: m back along ``approach`` where the straight approach starts.
        retreat: unit direction of the retreat after closing.
        retreat_distance: m of the retreat.
        label: what kind of grasp (for logs).
    """

    pose: Pose
    approach: tuple[float, float, float] = (0.0, 0.0, -1.0)
    pre_distance: float = 0.10
    retreat: tuple[float, float, float] = (0.0, 0.0, 1.0)
    retreat_distance: float = 0.10
    label: str = "grasp"

    @property
    def pregrasp(self) -> Pose:
        """Where the approach starts."""
        return Pose(
            self.pose.position - self.pre_distance * np.asarray(self.approach), self.pose.quaternion
        )

    @property
    def postgrasp(self) -> Pose:
        """Where the retreat ends."""
        return Pose(
            self.pose.position + self.retreat_distance * np.asarray(self.retreat),
            self.pose.quaternion,
        )


@dataclass(frozen=True)
class GraspChoice:
    """A grasp chosen for an arm, with the joint values of its stages."""

    grasp: Grasp
    q_pregrasp: FloatArray
    q_grasp: FloatArray


def _lying_height(obj: PerceivedObject, scene: PlanningScene) -> float | None:
    """m: the height of ``obj``'s centre lying on the scene's table (None: no table)."""
    table = scene.objects().get(TABLE)
    return None if table is None else table.top + obj.size[2] / 2


class GraspGenerator(ABC):
    """The grasp strategy. Subclasses say where the gripper can hold an object
    (:meth:`poses`); the base class makes them grasps and picks a feasible one."""

    def __init__(self, pre_distance: float = 0.10, retreat_distance: float = 0.10) -> None:
        self.pre_distance = pre_distance
        self.retreat_distance = retreat_distance
        self.lower = 0.0
        """m the grasps go below where :meth:`poses` puts them (see :meth:`lowered`)."""

    def lowered(self, dz: float) -> GraspGenerator:
        """This strategy with its grasps ``dz`` m lower: for a piece where the fingers
        were found too high (the arm's own height error there; see
        :class:`~rapidbaxter.manipulation.pick.MissedGrasp`)."""
        out = copy.copy(self)
        out.lower = self.lower + dz
        return out

    @abstractmethod
    def poses(self, obj: PerceivedObject) -> list[tuple[Pose, FloatArray, str]]:
        """Candidate (end-effector pose, approach direction, label), best first."""

    def resting(self, obj: PerceivedObject, scene: PlanningScene) -> PerceivedObject:
        """``obj`` with its height taken from the table it lies on: the table is a
        measured fixture, and a marker's height from a hand camera is its least certain
        coordinate (a few mm in the realistic profile, enough to put fingertips into
        the table). Objects seen more than ``REST_SNAP`` above lying on it are left as
        seen (on another piece, say); one seen lower lies on it, however low: nothing
        lies below the table (measured, crowded boxes seed 4: a piece across the body
        seen 10.2 mm low was grasped 1 cm low, and both fingers touched the table)."""
        centre = _lying_height(obj, scene)
        if centre is None or float(obj.position[2]) - centre > REST_SNAP:
            return obj
        at = np.array([obj.position[0], obj.position[1], centre])
        return replace(obj, pose=Pose(at, obj.pose.quaternion))

    def seen_below(self, obj: PerceivedObject, scene: PlanningScene) -> float | None:
        """m ``obj``'s estimate lies below where it would rest on the table (negative:
        above; None: no table in the scene). For a piece lying on the table, that is
        the error of the camera that saw it (see :meth:`resting`)."""
        centre = _lying_height(obj, scene)
        return None if centre is None else centre - float(obj.position[2])

    def candidates(self, obj: PerceivedObject) -> list[Grasp]:
        out = []
        for pose, approach, label in self.poses(obj):
            if self.lower:
                pose = Pose(pose.position - np.array([0.0, 0.0, self.lower]), pose.quaternion)
                label = f"{label}, {self.lower * 1000:.0f} mm lower"
            a = np.asarray(approach, dtype=float)
            a = a / np.linalg.norm(a)
            out.append(
                Grasp(
                    pose,
                    (a[0], a[1], a[2]),
                    self.pre_distance,
                    (0.0, 0.0, 1.0),
                    self.retreat_distance,
                    label,
                )
            )
        return out

    def adjusted(self, grasp: Grasp) -> list[Grasp]:
        """The grasp with its pose changed slightly, for when it has no IK solution
        (thesis §2.4.4): turned by ±``ADJUST_YAW`` about the vertical through the grasp
        point, approach and retreat turned with it (a parallel gripper still holds)."""
        out = []
        for d in (ADJUST_YAW, -ADJUST_YAW):
            Rz = rz(d)
            a = Rz @ np.asarray(grasp.approach)
            out.append(
                replace(
                    grasp,
                    pose=Pose.from_rotation(grasp.pose.position, Rz @ grasp.pose.rotation),
                    approach=(float(a[0]), float(a[1]), float(a[2])),
                    label=f"{grasp.label} turned {np.degrees(d):+.0f}°",
                )
            )
        return out

    interchangeable = False
    """Whether the candidates hold the object equally well (then the one the arm reaches
    soonest is chosen, not the first)."""

    def choose(self, obj: PerceivedObject, group: MoveGroup) -> GraspChoice | None:
        """The first candidate, best first, with a collision-free pre-grasp posture from
        which the straight approach is possible (the fingers may touch the object and
        the table on the way, nothing else: a piece between posts closer than the
        fingers has none). Several arm postures are tried for each pre-grasp (new IK
        samples), the quickest to reach first; a candidate without one is adjusted
        slightly (an IK failure always adjusts the pose) before the next candidate is
        tried. With :attr:`interchangeable` candidates, every one is tried and the
        quickest to reach is chosen (measured, five rainbow pieces from the focus
        view: the first candidate took 0.45–0.90 s at full speed, the quickest
        0.10–0.51 s; the wrist turned by up to 2.8 rad for nothing)."""
        start = group.sync()
        best: GraspChoice | None = None
        for g in self.candidates(self.resting(obj, group.scene)):
            found = self._feasible(g, obj, group, start)
            if found is None:
                continue
            if not self.interchangeable:
                return found
            if best is None or group.travel_time(found.q_pregrasp, start) < group.travel_time(
                best.q_pregrasp, start
            ):
                best = found
        return best

    def _feasible(
        self, grasp: Grasp, obj: PerceivedObject, group: MoveGroup, start: FloatArray
    ) -> GraspChoice | None:
        """``grasp`` (or it adjusted) with the quickest free pre-grasp posture from
        which the straight approach is possible; None if it has none."""
        side = group.side
        for variant in (grasp, *self.adjusted(grasp)):
            try:
                postures = group.ik_goals(variant.pregrasp, start)[:PRE_POSTURES]
            except NoIKSolution:
                continue
            free = [q for q in postures if group.scene.is_free(side, q)]
            for q_pre in sorted(free, key=lambda q: group.travel_time(q, start)):
                with (
                    group.scene.allow(f"{side}_fingers", obj.name),
                    group.scene.allow(f"{side}_fingers", TABLE),
                    approaching(group.scene, side),
                ):
                    try:
                        approach = group.plan_cartesian([variant.pose], start=q_pre)
                    except PlanningError:
                        continue
                return GraspChoice(variant, q_pre, approach.path[-1])
        return None


class TopGrasp(GraspGenerator):
    """From above, the fingers closing across the piece's short side (its x axis);
    the yaw turned by π is the second candidate (the same grip, the other way round):
    the two are interchangeable, the one the arm reaches sooner is chosen."""

    interchangeable = True

    def __init__(self, height: float = 0.002, **kwargs: float) -> None:
        super().__init__(**kwargs)
        # m above the piece's centre for the end-effector frame: low enough for the pads
        # to hold the brick, high enough that the fingers clear the table, with the
        # margins balanced against the arm's height error. Measured with an ideal arm
        # at 5 mm (the old height): the fingers held the top 8.1 mm of the
        # 19.2 mm brick and cleared the table by 9.4 mm. An uncalibrated realistic arm
        # puts the hand -6.0 to +9.1 mm off the height planned (30 seeds, grasp points
        # over the boxes table: the encoder bias less the told table's error; 1st-99th
        # percentile -5.5 to +8.4), and a brick held by its top 1.4 mm (+6.7 mm, the
        # far reach of crowded boxes seed 8) slipped out on the lift. At 2 mm: 11.1 mm
        # held, 6.4 mm clear. The approach stops within 1 mm of its pose (pick's
        # APPROACH_TIMING; before the controller's feed-forward it dipped by more).
        self.height = height

    def poses(self, obj: PerceivedObject) -> list[tuple[Pose, FloatArray, str]]:
        yaw = yaw_of(obj.pose) + np.pi / 2  # the gripper's closing axis along the piece's x
        at = obj.position + np.array([0.0, 0.0, self.height])
        return [
            (Pose.from_rotation(at, top_down_rotation(yaw + flip)), DOWN, f"top {name}")
            for flip, name in ((0.0, "0°"), (np.pi, "180°"))
        ]


class SideGrasp(GraspGenerator):
    """From the piece's short side (thesis figure 12): the hand comes in along the
    piece's long axis, tilted ``tilt`` from the vertical (a horizontal hand would put
    its palm on the table), the fingers closing across the piece's short side. The two
    ends of the piece are the two candidates, the one facing the robot first."""

    def __init__(
        self, tilt: float = np.radians(35.0), height: float = 0.017, **kwargs: float
    ) -> None:
        super().__init__(**kwargs)
        if not 0.0 < tilt < np.pi / 2:
            raise ConfigurationError(
                f"SideGrasp tilt must be between 0 and 90° from the vertical, "
                f"got {np.degrees(tilt):.0f}°"
            )
        self.tilt = tilt
        # m above the piece's centre: the tilted fingertips' lower edges dip below the
        # hand frame (measured in the simulation, realistic profile: 13 mm still grazed
        # the table at 35°, 17 mm cleared it and the pads still hold the piece's top half).
        self.height = height

    def poses(self, obj: PerceivedObject) -> list[tuple[Pose, FloatArray, str]]:
        yaw = yaw_of(obj.pose) + np.pi / 2
        at = obj.position + np.array([0.0, 0.0, self.height])
        c, s = np.cos(self.tilt), np.sin(self.tilt)
        tilt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about the closing axis
        out = []
        for flip in (0.0, np.pi):
            R = top_down_rotation(yaw + flip) @ tilt
            out.append((Pose.from_rotation(at, R), R[:, 2], f"side {np.degrees(flip):.0f}°"))
        # The end nearer the robot first (the hand comes in moving away from it).
        out.sort(key=lambda p: -float(p[1][0]))
        return out


class FirstOf(GraspGenerator):
    """Strategies in turn: the first with a feasible grasp of the piece, so that a
    piece one strategy cannot take is tried with the next before it is given up."""

    def __init__(self, *strategies: GraspGenerator) -> None:
        if not strategies:
            raise ConfigurationError("FirstOf needs at least one grasp strategy")
        super().__init__(strategies[0].pre_distance, strategies[0].retreat_distance)
        self.strategies = strategies

    def poses(self, obj: PerceivedObject) -> list[tuple[Pose, FloatArray, str]]:
        return [p for s in self.strategies for p in s.poses(obj)]

    def choose(self, obj: PerceivedObject, group: MoveGroup) -> GraspChoice | None:
        for strategy in self.strategies:
            found = strategy.choose(obj, group)
            if found is not None:
                return found
        return None

    def lowered(self, dz: float) -> GraspGenerator:
        out = FirstOf(*(s.lowered(dz) for s in self.strategies))
        out.lower = self.lower + dz  # what the pick reads (its own poses' are each one's)
        return out


LEANING = np.radians(15.0)
"""rad the fallback top grasp leans from the vertical, its fingertips away from the
robot: it reaches further. Measured, edge boxes seed 1: a piece at (0.70, 0.20) m, the
far corner for the right arm, had no upright top grasp even where it truly lay (with
the uncalibrated arm's estimate 6 mm further, as the campaigns' failure); leaning 10°
it had one up to 6 mm further, 15° up to 12 mm."""


def default_grasp() -> GraspGenerator:
    """The grasp states' strategy: from above; failing that, from above leaning
    :data:`LEANING` (the pads 3.5 mm above the piece's centre clear the table as the
    upright grasp's do: measured 6.54 mm and 6.45 mm)."""
    return FirstOf(TopGrasp(), SideGrasp(tilt=LEANING, height=0.0035))
