"""Running a demo: the robot, the cell, the machine, and what a run leaves behind —
``summary.json``, ``events.jsonl`` (every transition, grasp attempt and face with
robot time), a final snapshot PNG and an MP4 video."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from dataclasses import asdict
from typing import Any

from rapidbaxter.demos import dual
from rapidbaxter.demos.options import DEMOS, DemoOptions, DemoResult
from rapidbaxter.demos.referee import (
    Referee,
    SimReferee,
    merge_referee_events,
    pieces_in_place,
    pieces_truth,
)
from rapidbaxter.demos.video import Recorder, snapshot
from rapidbaxter.errors import ActionTimeout
from rapidbaxter.hri import FaceLogger
from rapidbaxter.hri.face_logger import Shown
from rapidbaxter.robot import Robot, SimRobot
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
from rapidbaxter.view import LiveView
from rapidbaxter.view.diagram import to_dot
from rapidbaxter.view.frames import RECORDING, FrameSource
from rapidbaxter.view.frames import Recorder as ViewRecorder

log = logging.getLogger(__name__)


def open_robot(options: DemoOptions) -> tuple[Robot, Callable[[], Referee | None]]:
    """The run's robot, and how to read its ground truth (None on a real robot)."""
    if options.backend == "ros":
        from rapidbaxter.robot.ros.backend import LIVENESS_TIMEOUT, RosRobot

        ros = RosRobot(
            options.loaded,
            seed=options.seed,
            calibration=options.calibration,
            liveness_timeout=options.liveness_timeout or LIVENESS_TIMEOUT,
        )
        return ros, lambda: ros.fresh_ground_truth()
    sim = SimRobot(
        options.loaded,
        seed=options.seed,
        realism=options.realism,
        realtime=options.realtime,
        calibration=options.calibration,
    )
    return sim, lambda: SimReferee(sim)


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
        merge_referee_events(out / "events.jsonl", bad, knocked)
        in_place = set(pieces_in_place(referee, scenario)) if referee is not None else set()
        poses = referee.piece_poses() if referee is not None else {}
        colours = referee.piece_colours() if referee is not None else {}
        # The referee's piece → its marker, to tell the pieces left that the demo named.
        markers = robot.sim.layout.piece_markers if isinstance(robot, SimRobot) else {}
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
                {
                    "piece": n,
                    "colour": colours[n],
                    "at": [round(float(v), 3) for v in p.position],
                    **({"marker": markers[n]} if n in markers else {}),
                }
                for n, p in poses.items()
                if n not in in_place
            ],
            breakdown={k: round(v, 3) for k, v in cell.timeline.breakdown(sim_seconds).items()},
            motion_seconds=round(cell.timeline.motion_union(), 3),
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
