"""Running a demo: the robot, the cell, the machine, and what a run leaves behind —
``summary.json``, ``events.jsonl`` (every transition, grasp attempt and face with
robot time), a final snapshot PNG and an MP4 video."""

from __future__ import annotations

import functools
import json
import logging
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

from rapidbaxter.demos import boxes, dual, rainbow
from rapidbaxter.demos.video import Recorder, snapshot
from rapidbaxter.errors import ActionTimeout, ConfigurationError, UnknownName
from rapidbaxter.geometry import Pose
from rapidbaxter.hri import FaceLogger
from rapidbaxter.hri.face_logger import Shown
from rapidbaxter.robot import Robot, SimRobot
from rapidbaxter.scenario import Scenario, load_scenario
from rapidbaxter.scenario.fixed import box_body_name
from rapidbaxter.sim.workcell_error import WorkcellError
from rapidbaxter.tasks import (
    PROBLEM,
    Cell,
    Concurrence,
    Event,
    Reserving,
    State,
    StateMachine,
    TransitionRecord,
    open_cell,
)
from rapidbaxter.timeline import Span
from rapidbaxter.view import LiveView, ViewOptions
from rapidbaxter.view.diagram import to_dot
from rapidbaxter.view.frames import RECORDING, FrameSource
from rapidbaxter.view.frames import Recorder as ViewRecorder

log = logging.getLogger(__name__)

DEMOS: dict[str, Any] = {"rainbow": rainbow, "boxes": boxes, "dual": dual}
"""Demo name → its module (``build(cell, scenario[, arm])``)."""
BACKENDS = ("sim", "ros")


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


class _SimReferee:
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


def open_robot(options: DemoOptions) -> tuple[Robot, Callable[[], Referee | None]]:
    """The run's robot, and how to read its ground truth (None on a real robot)."""
    if options.backend == "ros":
        from rapidbaxter.robot.ros.backend import RosRobot

        ros = RosRobot(options.loaded, seed=options.seed)
        return ros, lambda: ros.fresh_ground_truth()
    sim = SimRobot(
        options.loaded, seed=options.seed, realism=options.realism, realtime=options.realtime
    )
    return sim, lambda: _SimReferee(sim)


def pieces_truth(robot: Robot) -> Callable[[], dict[str, tuple[Pose, str]]] | None:
    """Where the pieces truly are, as the live view shows them: the simulator's, or
    the sim-server's latest ground truth through ROS (none on a real robot)."""
    if isinstance(robot, SimRobot):
        referee: Any = _SimReferee(robot)
        return lambda: _with_colours(referee)

    def latest() -> dict[str, tuple[Pose, str]]:
        truth = getattr(robot, "ground_truth", None)
        return _with_colours(truth) if truth is not None else {}

    return latest


def _with_colours(referee: Any) -> dict[str, tuple[Pose, str]]:
    colours = referee.piece_colours()
    return {n: (p, colours.get(n, "")) for n, p in referee.piece_poses().items()}


@dataclass(frozen=True)
class DemoOptions:
    """How to run a demo (the ``rapidbaxter demo`` options).

    Attributes:
        demo: ``rainbow``, ``boxes`` or ``dual``.
        scenario: a YAML file or shipped scenario name (None: the demo's own).
        seed: seeds the random pieces and the realism draws.
        pieces: number of random pieces (None: the scenario's).
        arm: the arm of a single-arm demo (None: the demo's).
        realism: ``ideal``, ``realistic`` or ``harsh`` (None: the scenario's).
        realtime: pace the simulation to the wall clock.
        video: MP4 to write (None: no video).
        out: folder for the summary, events and snapshot.
        time_limit: robot seconds after which the run is cancelled (and, whatever the
            robot does, after four times as many wall seconds).
        backend: ``sim`` (the simulated Baxter in this process) or ``ros`` (a Baxter on
            ``ROS_MASTER_URI``: a real one, or ``rapidbaxter sim-server``).
        parallel: the dual demo with both arms at once (``dual_parallel`` is the same).
        layout: the family the random pieces are placed by (``scenario.LAYOUTS``;
            None: the scenario's).
        view: serve the live view in a browser while it runs (None: no view). In the
            simulator it paces the run to real time (the page's speed control changes
            it; the results do not).
        record: write ``view.jsonl`` (the robot, pieces, paths and running states
            about ten times a robot second), for ``rapidbaxter view`` to replay.
    """

    demo: str = "rainbow"
    scenario: str | Path | None = None
    seed: int = 0
    pieces: int | None = None
    arm: str | None = None
    realism: str | None = None
    realtime: bool = False
    video: Path | None = None
    out: Path = Path("runs/demo")
    time_limit: float = 900.0
    backend: str = "sim"
    parallel: bool = False
    layout: str | None = None
    view: ViewOptions | None = None
    record: bool = False

    def __post_init__(self) -> None:
        if self.demo == "dual_parallel":
            object.__setattr__(self, "demo", "dual")
            object.__setattr__(self, "parallel", True)
        if self.parallel and self.demo != "dual":
            raise ConfigurationError(
                f"--parallel is for the dual demo (both arms at once), not {self.demo!r}"
            )
        if self.demo not in DEMOS:
            raise UnknownName("demo", self.demo, list(DEMOS))
        if self.backend not in BACKENDS:
            raise UnknownName("backend", self.backend, BACKENDS)
        if self.backend == "ros" and (self.realism is not None or self.realtime):
            raise ConfigurationError(
                "--realism and --realtime belong to the simulator: through ROS the robot "
                "(or `rapidbaxter sim-server --realism …`) decides them"
            )
        if self.backend == "ros" and self.video is not None:
            raise ConfigurationError(
                "--video renders the simulator, which the ros backend does not have: give "
                "--no-video (record the camera topics with rosbag instead)"
            )
        if self.arm is not None:
            if self.demo == "dual":
                raise ConfigurationError("--arm is for the single-arm demos: dual uses both arms")
            if self.arm not in ("left", "right"):
                raise UnknownName("arm", self.arm, ["left", "right"])
        if self.pieces is not None and self.pieces < 1:
            raise ConfigurationError(f"--pieces must be at least 1, got {self.pieces}")

    @functools.cached_property
    def loaded(self) -> Scenario:
        """The scenario the run uses (loaded once)."""
        return load_scenario(
            self.scenario or self.demo, seed=self.seed, pieces=self.pieces, layout=self.layout
        )


@dataclass
class DemoResult:
    """What a run did (``summary.json``). Without ground truth (a real robot), the
    figures only a simulator knows — pieces sorted, contacts, disturbed pieces, false
    reports — are -1."""

    demo: str
    scenario: str
    outcome: str
    pieces_total: int
    pieces_sorted: int
    grasps: int
    missed: int
    failed: int
    max_retries: int
    stage_retries: int
    skipped: int
    reliability: float
    sim_seconds: float
    wall_seconds: float
    disallowed_contacts: int
    disturbed_pieces: int
    false_reports: int
    min_arm_distance_m: float = -1.0
    """The smallest distance between the two arms over the run (the referee's; at
    most its 0.10 m cutoff; -1 without a referee)."""
    backend: str = "sim"
    error: str = ""
    """Why the run failed, if it did: the robot was lost, or which pieces were left
    undone and why."""
    interrupted: bool = False
    """Whether Ctrl-C stopped the run (the robot was stopped and the files written)."""
    files: dict[str, str] = field(default_factory=dict)
    contacts: list[dict[str, Any]] = field(default_factory=list)
    """The disallowed contacts: robot time, the two bodies, deepest penetration (mm)."""
    disturbances: list[dict[str, Any]] = field(default_factory=list)
    """Pieces moved while no gripper held them: robot time, the piece, how far (mm, °)
    and the body whose contact moved it."""
    unsorted: list[dict[str, Any]] = field(default_factory=list)
    """The pieces not where their colour belongs: name, colour, where they lie (m)."""
    breakdown: dict[str, float] = field(default_factory=dict)
    """Robot seconds by part of the cycle (:data:`rapidbaxter.timeline.PARTS`, and
    ``other``), summed over the arms: one arm at a time, they add up to ``sim_seconds``."""
    motion_seconds: float = 0.0
    """Robot seconds of trajectories sent to the arms (the motion alone)."""
    planning_wall_seconds: float = 0.0
    """Wall seconds spent planning (robot time in it is ``breakdown["planning"]``: none
    in the simulator, whose time stands still meanwhile)."""

    @property
    def sim_s_per_grasp(self) -> float:
        return self.sim_seconds / self.grasps if self.grasps else 0.0


def run_demo(
    options: DemoOptions,
    on_event: Callable[[Event], None] | None = None,
    on_end: Callable[[Cell, Robot], None] | None = None,
    on_view: Callable[[LiveView], None] | None = None,
) -> DemoResult:
    """Run a demo to the end and write its files into ``options.out``. ``on_end`` is
    called with the cell and robot when the machine has ended, before they close (for
    benchmarks that read more than the summary); ``on_view`` with the live view once it
    serves, before the machine starts."""
    module = DEMOS[options.demo]
    scenario = options.loaded
    arms = list(dual.ARMS) if options.demo == "dual" else [options.arm or module.ARM]
    robot, referee_of = open_robot(options)
    out = options.out
    out.mkdir(parents=True, exist_ok=True)
    face = FaceLogger.get()
    recorder: Recorder | None = None
    view: LiveView | None = None
    recording: ViewRecorder | None = None
    source: FrameSource | None = None
    unsubscribe: list[Callable[[], None]] = []
    cell: Cell | None = None
    try:
        cell = open_cell(robot, seed=options.seed, coordinate=options.parallel)
        ctx = cell.ctx
        machine: StateMachine = (
            dual.build_parallel(cell, scenario) if options.parallel
            else module.build(cell, scenario) if options.demo == "dual"
            else module.build(cell, scenario, arms[0])
        )  # fmt: skip
        events = (out / "events.jsonl").open("w")
        # Robot time: simulated seconds from 0, or ROS time counted from here.
        origin = 0.0 if isinstance(robot, SimRobot) else robot.clock.now()

        def write(event: Event) -> None:
            t = round(event.time - origin, 3)
            events.write(json.dumps({"t": t, "kind": event.kind, **event.data}) + "\n")
            events.flush()  # each event on disk as it happens: a run can be followed live
            if on_event is not None:
                on_event(event)

        unsubscribe.append(ctx.log.subscribe(write))

        def on_span(span: Span) -> None:
            if span.duration < 0.001:
                return  # planning in the simulator: no robot time (its wall time is summed)
            ctx.log.record(span.end, "part", arm=span.arm, part=span.part,
                           start=round(span.start - origin, 3),
                           duration=round(span.duration, 3))  # fmt: skip

        unsubscribe.append(cell.timeline.listeners.subscribe(on_span))

        def on_face(shown: Shown) -> None:
            ctx.record("face", face=shown.face, text=shown.text)

        unsubscribe.append(face.subscribe(on_face))
        for m in _machines(machine):
            unsubscribe.append(m.on_transition(_transition_logger(ctx, m.name)))
        if options.video is not None:
            assert isinstance(robot, SimRobot)  # DemoOptions refuses a video on ros
            recorder = Recorder(robot, options.video, ctx, arms)
        if options.view is not None or options.record:
            source = FrameSource(robot, pieces_truth(robot), origin)
            source.watch(cell, machine)
        if options.record:
            assert source is not None
            recording = ViewRecorder(source, out, robot.workcell, to_dot(machine))
        if options.view is not None:
            view = LiveView(robot, options.view, source=source)
            view.watch(cell, machine)
            if isinstance(robot, SimRobot) and robot.speed is None:
                robot.set_speed(1.0)
            if on_view is not None:
                on_view(view)
        wall0 = time.perf_counter()
        t0 = robot.clock.now()
        machine.start(ctx)
        outcome, interrupted = _join(
            machine, robot, robot.clock.now() + options.time_limit, 4 * options.time_limit
        )
        wall = time.perf_counter() - wall0
        sim_seconds = robot.clock.now() - t0
        if recorder is not None:
            recorder.close()
        if isinstance(robot, SimRobot):
            snapshot(robot, out / "snapshot.png", ctx, arms)
        events.close()
        tally = ctx.log.tally()
        referee = referee_of()
        bad = referee.disallowed_contacts if referee is not None else []
        knocked = referee.disturbances if referee is not None else []
        _merge_referee_events(out / "events.jsonl", bad, knocked)
        in_place = set(pieces_in_place(referee, scenario)) if referee is not None else set()
        poses = referee.piece_poses() if referee is not None else {}
        colours = referee.piece_colours() if referee is not None else {}
        lost = getattr(machine, "fatal_error", None)
        result = DemoResult(
            demo=options.demo,
            scenario=scenario.name,
            outcome=outcome,
            pieces_total=len(scenario.pieces),
            pieces_sorted=len(in_place) if referee is not None else -1,
            grasps=tally.grasps,
            missed=tally.missed,
            failed=tally.failed,
            max_retries=tally.max_retries,
            stage_retries=tally.stage_retries,
            skipped=tally.skipped,
            reliability=round(tally.reliability, 4),
            sim_seconds=round(sim_seconds, 2),
            wall_seconds=round(wall, 2),
            disallowed_contacts=len(bad) if referee is not None else -1,
            disturbed_pieces=len({d["piece"] for d in knocked}) if referee is not None else -1,
            false_reports=referee.false_reports if referee is not None else -1,
            min_arm_distance_m=(
                round(referee.min_arm_distance, 4) if referee is not None else -1.0
            ),
            backend=options.backend,
            # The robot lost, or what the machine said was left undone.
            error=str(lost)
            if lost is not None
            else ctx.blackboard.get(PROBLEM, "")
            if outcome == "failure"
            else "",
            interrupted=interrupted,
            files={
                "events": str(out / "events.jsonl"),
                **({"snapshot": str(out / "snapshot.png")} if isinstance(robot, SimRobot) else {}),
                **({"video": str(options.video)} if options.video is not None else {}),
                **({"replay": str(out / RECORDING)} if options.record else {}),
            },
            contacts=bad,
            disturbances=knocked,
            unsorted=[
                {"piece": n, "colour": colours[n], "at": [round(float(v), 3) for v in p.position]}
                for n, p in poses.items()
                if n not in in_place
            ],
            breakdown={k: round(v, 3) for k, v in cell.timeline.breakdown(sim_seconds).items()},
            motion_seconds=round(sum(cell.timeline.motion.values()), 3),
            planning_wall_seconds=round(cell.timeline.wall().get("planning", 0.0), 3),
        )
        (out / "summary.json").write_text(json.dumps(asdict(result), indent=2) + "\n")
        if on_end is not None:
            on_end(cell, robot)
        return result
    finally:
        for u in unsubscribe:
            u()
        if recorder is not None:
            recorder.close()
        if recording is not None:
            recording.close()
        if view is not None:
            view.close()
        if source is not None:
            source.close()
        if cell is not None:
            cell.close()
        face.detach()
        robot.close()


def _merge_referee_events(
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


def _machines(machine: StateMachine) -> list[StateMachine]:
    """The machine and the machines nested in it."""
    out = [machine]
    for state in machine.states.values():
        for inner in _inside(state):
            out += _machines(inner)
    return out


def _inside(state: State) -> list[StateMachine]:
    """The machines a state is or holds (concurrent ones, one held by a reservation)."""
    if isinstance(state, StateMachine):
        return [state]
    if isinstance(state, Concurrence):
        return [m for child in state.children.values() for m in _inside(child)]
    if isinstance(state, Reserving):
        return _inside(state.child)
    return []


def _transition_logger(ctx: Any, name: str) -> Callable[[TransitionRecord], None]:
    def log(r: TransitionRecord) -> None:
        ctx.record("transition", machine=name, source=r.source, outcome=r.outcome, target=r.target)

    return log


def _join(
    machine: StateMachine, robot: Robot, deadline: float, wall_limit: float
) -> tuple[str, bool]:
    """Wait for the machine; cancel it at the robot-time deadline, or after
    ``wall_limit`` wall seconds (a machine going round without moving the robot never
    reaches a robot-time deadline), or on Ctrl-C. Returns the outcome and whether it
    was Ctrl-C; a second Ctrl-C while the robot stops is not caught."""
    wall_end = time.perf_counter() + wall_limit
    while True:
        try:
            return machine.join(timeout=0.5), False
        except ActionTimeout:
            if robot.clock.now() > deadline or time.perf_counter() > wall_end:
                machine.cancel()
                return machine.join(), False
        except KeyboardInterrupt:
            log.warning("interrupted: stopping the robot and writing the summary")
            machine.cancel()
            return machine.join(), True


def pieces_in_place(referee: Referee | SimRobot, scenario: Scenario) -> list[str]:
    """Ground truth, for scoring: the pieces lying in the box of their colour (where
    the box truly is), or on the colour strip in their colour's slot."""
    if isinstance(referee, SimRobot):
        referee = _SimReferee(referee)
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
