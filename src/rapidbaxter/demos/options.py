"""How to run a demo, and what a run did."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rapidbaxter.demos import boxes, dual, rainbow
from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.model import as_calibration
from rapidbaxter.scenario import Scenario, load_scenario
from rapidbaxter.view import ViewOptions

DEMOS: dict[str, Any] = {"rainbow": rainbow, "boxes": boxes, "dual": dual}
"""Demo name → its module (``build(cell, scenario[, arm])``)."""
BACKENDS = ("sim", "ros")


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
        calibration: the robot's kinematic calibration file (``rapidbaxter
            calibrate``), folded into its description (None: the URDF as shipped).
        liveness_timeout: with ``backend="ros"``, wall seconds without a joint state
            before the robot counts as lost (None: the backend's, 2 s). Raise it for a
            sim-server on a machine too busy to publish on time.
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
    calibration: Path | None = None
    liveness_timeout: float | None = None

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
        if self.liveness_timeout is not None and not (
            np.isfinite(self.liveness_timeout) and self.liveness_timeout > 0
        ):
            raise ConfigurationError(
                f"--liveness-timeout must be a finite number of seconds > 0, got "
                f"{self.liveness_timeout}"
            )
        if self.liveness_timeout is not None and self.backend != "ros":
            raise ConfigurationError(
                "--liveness-timeout is the ros backend's (how long the robot may be silent); "
                "give --backend ros, or leave it out"
            )
        if self.calibration is not None:
            as_calibration(self.calibration)  # a bad file says so now, not mid-run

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
    ``other``); they add up to ``sim_seconds`` (an instant two arms spend in parts at
    once is shared between them)."""
    motion_seconds: float = 0.0
    """Robot seconds in which some arm had a trajectory to follow (the motion alone; two
    arms moving at once count once)."""
    planning_wall_seconds: float = 0.0
    """Wall seconds spent planning (robot time in it is ``breakdown["planning"]``: none
    in the simulator, whose time stands still meanwhile)."""

    @property
    def sim_s_per_grasp(self) -> float:
        return self.sim_seconds / self.grasps if self.grasps else 0.0
