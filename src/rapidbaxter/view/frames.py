"""What the view draws at one instant (a :class:`Frame`), read off a running cell, and
its recording: ``view.jsonl`` in the run's folder, from which ``rapidbaxter view``
replays the run.

A recording is JSON lines: a ``header`` (the workcell, the machine's diagram), then
``frame`` lines (robot time, joints, perceived and true pieces, the running states,
the tally) and ``path`` lines (a trajectory's gripper path, when it was sent). It is
written from a thread of its own, never from the run's, at about
:data:`RECORD_EVERY` robot seconds.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.model import SIDES, Kinematics, load_description
from rapidbaxter.robot import JointTrajectory, Robot
from rapidbaxter.scenario.fixed import FixedObject
from rapidbaxter.tasks import Cell, StateMachine
from rapidbaxter.view.diagram import active_nodes
from rapidbaxter.workpieces import DUPLO_SIZE

log = logging.getLogger(__name__)

RECORDING = "view.jsonl"
RECORD_EVERY = 0.1
"""Robot s between two recorded frames."""
PATH_SAMPLES = 40

Truth = Callable[[], dict[str, tuple[Pose, str]]]
"""Where the pieces truly are and their colours (the simulator's referee)."""


@dataclass(frozen=True)
class PieceView:
    """A piece as drawn: a box of its colour with a label."""

    name: str
    colour: str
    size: tuple[float, float, float]
    pose: Pose
    label: str = ""


@dataclass(frozen=True)
class Frame:
    """The robot and the world at robot time ``t``."""

    t: float
    joints: dict[str, float]
    perceived: list[PieceView] = field(default_factory=list)
    truth: list[PieceView] = field(default_factory=list)
    active: list[str] = field(default_factory=list)
    tally: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"kind": "frame", "t": round(self.t, 3),
                "joints": {k: round(v, 5) for k, v in self.joints.items()},
                "perceived": [_piece_json(p) for p in self.perceived],
                "truth": [_piece_json(p) for p in self.truth],
                "active": self.active, "tally": self.tally}  # fmt: skip

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Frame:
        return cls(d["t"], d["joints"], [_piece(p) for p in d["perceived"]],
                   [_piece(p) for p in d["truth"]], d["active"], d["tally"])  # fmt: skip


def _piece_json(p: PieceView) -> dict[str, Any]:
    return {"name": p.name, "colour": p.colour, "size": list(p.size), "label": p.label,
            "position": [round(float(v), 5) for v in p.pose.position],
            "quaternion": [round(float(v), 5) for v in p.pose.quaternion]}  # fmt: skip


def _piece(d: dict[str, Any]) -> PieceView:
    pose = Pose(np.array(d["position"]), np.array(d["quaternion"]))
    return PieceView(d["name"], d["colour"], tuple(d["size"]), pose, d["label"])


class FrameSource:
    """Reads frames off a running robot (and, once :meth:`watch` ed, its cell and
    machine); keeps the trajectories sent as gripper paths. Reads only."""

    def __init__(self, robot: Robot, truth: Truth | None = None, origin: float = 0.0) -> None:
        self.robot, self.truth, self.origin = robot, truth, origin
        self.desc = load_description()
        self._kinematics = Kinematics(self.desc)
        self.cell: Cell | None = None
        self.machine: StateMachine | None = None
        self._sent: list[tuple[float, str, tuple[str, ...], np.ndarray]] = []
        self._paths: list[tuple[float, str, np.ndarray]] = []
        self._lock = threading.Lock()
        self._unsubscribe: list[Callable[[], None]] = []

    def watch(self, cell: Cell, machine: StateMachine) -> None:
        self.cell, self.machine = cell, machine
        for side, group in cell.ctx.moves.items():
            self._unsubscribe.append(group.sending.subscribe(self._sent_by(side)))

    def close(self) -> None:
        for u in self._unsubscribe:
            u()

    def _sent_by(self, side: str) -> Callable[[JointTrajectory], None]:
        def sent(traj: JointTrajectory) -> None:
            q = np.array([p.positions for p in traj.points], dtype=float)
            with self._lock:
                now = self.robot.clock.now() - self.origin
                self._sent.append((now, side, tuple(traj.joint_names), q))

        return sent

    def paths_since(self, seen: int) -> tuple[list[tuple[float, str, np.ndarray]], int]:
        """The trajectories sent after the first ``seen``, as (robot time, arm, gripper
        path), and how many there are in all (each reader keeps its own count)."""
        with self._lock:
            sent, self._sent = self._sent, []
            for t, side, names, q in sent:
                idx = np.linspace(0, len(q) - 1, min(PATH_SAMPLES, len(q))).round().astype(int)
                tips = np.array([
                    self._kinematics.frame_pose(f"{side}_gripper",
                                                dict(zip(names, q[i], strict=True))).position
                    for i in idx
                ])  # fmt: skip
                self._paths.append((t, side, tips))
            return self._paths[seen:], len(self._paths)

    def frame(self) -> Frame:
        robot, desc = self.robot, self.desc
        t = robot.clock.now() - self.origin
        joints = {desc.head_pan: float(robot.head.pan)}
        for side in SIDES:
            arm = robot.arm(side)
            joints.update(zip(arm.joint_names, (float(v) for v in arm.joint_positions),
                              strict=True))  # fmt: skip
            grip = desc.arms[side].gripper
            lo, hi = grip.opening_range
            driver = lo + (hi - lo) * float(arm.gripper.position) / 100.0
            joints[grip.finger_joints[0]] = driver
            mimic = desc.joint(grip.finger_joints[1]).mimic
            joints[grip.finger_joints[1]] = driver * (mimic[1] if mimic else -1.0)
        perceived, tally = [], ""
        if self.cell is not None:
            perceived = [PieceView(o.name, o.colour, o.size, o.pose, str(o.marker_id))
                         for o in self.cell.perception.world.objects()]  # fmt: skip
            k = self.cell.ctx.log.tally()
            tally = f"grasps {k.grasps}, placed {k.placed}, missed {k.missed}"
        truth = [PieceView(n, colour, DUPLO_SIZE, pose)
                 for n, (pose, colour) in (self.truth() if self.truth else {}).items()]  # fmt: skip
        active = active_nodes(self.machine) if self.machine is not None else []
        return Frame(t, joints, perceived, truth, active, tally)


class Recorder:
    """Writes ``view.jsonl`` for a run as it goes, from its own thread."""

    def __init__(
        self, source: FrameSource, out: Path, workcell: tuple[FixedObject, ...], dot: str
    ) -> None:
        self.source = source
        self._file: IO[str] = (out / RECORDING).open("w")
        self._write({"kind": "header", "dot": dot,
                     "workcell": [{"name": o.name, "size": list(o.size),
                                   "position": list(map(float, o.pose.position)),
                                   "quaternion": list(map(float, o.pose.quaternion))}
                                  for o in workcell]})  # fmt: skip
        self.frames = 0
        self._paths_seen = 0
        self._last = -np.inf
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="view-recorder", daemon=True)
        self._thread.start()

    def _write(self, line: dict[str, Any]) -> None:
        self._file.write(json.dumps(line) + "\n")

    def _loop(self) -> None:
        while not self._stop.wait(0.02):
            self.record()

    def record(self, final: bool = False) -> None:
        try:
            paths, self._paths_seen = self.source.paths_since(self._paths_seen)
            for t, side, tips in paths:
                self._write({"kind": "path", "t": round(t, 3), "side": side,
                             "tips": np.round(tips, 4).tolist()})  # fmt: skip
            now = self.source.robot.clock.now() - self.source.origin
            if final or now - self._last >= RECORD_EVERY:
                frame = self.source.frame()
                self._last = frame.t
                self._write(frame.to_json())
                self.frames += 1
        except Exception:  # a recording never takes the run down with it
            log.exception("view recording: a frame failed (the run goes on)")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.record(final=True)
        self._file.close()


@dataclass
class Recording:
    """A run's recording, read back."""

    workcell: list[FixedObject]
    dot: str
    frames: list[Frame]
    paths: list[tuple[float, str, np.ndarray]]
    events: list[dict[str, Any]]

    def at(self, t: float) -> Frame:
        """The last frame at or before robot time ``t`` (the first, before it)."""
        times = [f.t for f in self.frames]
        i = int(np.searchsorted(times, t, side="right")) - 1
        return self.frames[max(i, 0)]

    def paths_at(self, t: float) -> dict[str, np.ndarray]:
        """Each arm's latest path sent at or before ``t``."""
        latest: dict[str, np.ndarray] = {}
        for sent, side, tips in self.paths:
            if sent <= t:
                latest[side] = tips
        return latest


def load_recording(run: Path) -> Recording:
    """Read ``run/view.jsonl`` (and the run's ``events.jsonl``)."""
    path = run / RECORDING
    if not path.is_file():
        raise ConfigurationError(
            f"{run} has no {RECORDING}: replay a run made by `rapidbaxter demo` (it records "
            "one in its folder), or give the folder of such a run"
        )
    header: dict[str, Any] | None = None
    frames, paths = [], []
    for line in _lines(path):
        if line["kind"] == "header":
            header = line
        elif line["kind"] == "frame":
            frames.append(Frame.from_json(line))
        elif line["kind"] == "path":
            paths.append((line["t"], line["side"], np.array(line["tips"])))
    if header is None or not frames:
        raise ConfigurationError(f"{path} is not a whole recording (no header or no frame)")
    workcell = [FixedObject(o["name"], tuple(o["size"]),
                            Pose(np.array(o["position"]), np.array(o["quaternion"])))
                for o in header["workcell"]]  # fmt: skip
    events_file = run / "events.jsonl"
    events = list(_lines(events_file)) if events_file.is_file() else []
    return Recording(workcell, header["dot"], frames, paths, events)


def _lines(path: Path) -> Iterator[dict[str, Any]]:
    for n, text in enumerate(path.read_text().splitlines(), 1):
        if not text.strip():
            continue
        try:
            yield json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigurationError(f"{path}:{n} is not JSON ({exc.msg})") from None
