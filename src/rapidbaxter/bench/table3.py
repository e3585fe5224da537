"""``rapidbaxter bench table3``: the thesis's table 3 (ch. 7) in simulation.

The framework column runs the ``rainbow`` demo (search, focus, collision-checked
pick and place with retries) on seeded episodes of the scenario until the grasps
asked for are made. The naive column runs the same episodes the way the thesis's
first implementation worked (:mod:`~rapidbaxter.bench.naive`).

Pieces sorted are counted from the simulator's ground truth, contacts and disturbed
pieces from its audit, for both columns alike.

With ``--backend ros`` the framework column is measured a second time through ROS
(``framework_ros``): each episode against a ``sim-server`` of its own, in real time.
Its ``sim_s_per_grasp`` is then ROS time, which, unlike simulated time, goes on while
the workstation plans — as on a real robot.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

from rapidbaxter.bench.naive import naive
from rapidbaxter.bench.table3_chart import chart as chart
from rapidbaxter.bench.table3_chart import columns as columns
from rapidbaxter.bench.table3_columns import Column, Sum
from rapidbaxter.demos import DemoOptions, run_demo
from rapidbaxter.demos.calibration import calibrate_twin
from rapidbaxter.scenario import load_scenario


def episodes(grasps: int, per_episode: int) -> list[int]:
    """Pieces per episode: ``grasps`` in all, ``per_episode`` at most in each."""
    full, rest = divmod(grasps, per_episode)
    return [per_episode] * full + ([rest] if rest else [])


def framework(scenario: str, counts: list[int], seed: int, realism: str | None,
              out: Path, backend: str = "sim",
              calibrations: list[dict[str, Any]] | None = None,
              liveness_timeout: float | None = None) -> Column:  # fmt: skip
    """The rainbow demo on each episode (through ROS: each against a sim-server of
    its own, started for it). With ``calibrations`` (a list to fill), each episode's
    robot is calibrated first (:func:`calibrate_twin`) and runs with it."""
    total = Sum()
    for i, k in enumerate(counts):
        calibration = None
        if calibrations is not None:
            twin = load_scenario(scenario, seed=seed + i, pieces=k)
            calibration, about = calibrate_twin(twin, seed + i, realism,
                                                out / f"calibration_{i}.json")  # fmt: skip
            calibrations.append(about)
        options = DemoOptions(
            demo="rainbow",
            scenario=scenario,
            seed=seed + i,
            pieces=k,
            realism=realism if backend == "sim" else None,  # the sim-server's, through ROS
            out=out / f"framework_{backend}{'_calibrated' if calibration else ''}_{i}",
            backend=backend,
            calibration=calibration,
            liveness_timeout=liveness_timeout,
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


def run(
    grasps: int = 40,
    seed: int = 0,
    scenario: str = "rainbow",
    realism: str | None = None,
    out: Path = Path("runs/table3"),
    backend: str = "sim",
    calibrate: bool = False,
    liveness_timeout: float | None = None,
) -> dict[str, Any]:
    """Table 3. With ``backend="ros"`` the framework column is also measured through
    ROS (``framework_ros``: demo → ROS backend → roscore → sim-server), beside the
    direct one, with the trajectory start latency through ROS. With ``calibrate``, a
    ``framework_calibrated`` column beside them: the same episodes, each robot
    calibrated first (the calibration's own time is not in the column's).
    ``liveness_timeout``: the ROS robot's (None: the backend's default)."""
    per_episode = len(load_scenario(scenario, seed=seed).pieces)
    counts = episodes(grasps, per_episode)
    result: dict[str, Any] = {
        "scenario": scenario,
        "seed": seed,
        "realism": realism or load_scenario(scenario).realism,
        "framework": asdict(framework(scenario, counts, seed, realism, out)),
    }
    if calibrate:
        calibrations: list[dict[str, Any]] = []
        result["framework_calibrated"] = asdict(
            framework(scenario, counts, seed, realism, out, calibrations=calibrations)
        )
        result["calibrations"] = calibrations
    if backend == "ros":
        from rapidbaxter.bench import ros_latency
        from rapidbaxter.robot.ros.launch import ensure_master

        with ensure_master():
            ros = framework(scenario, counts, seed, realism, out, backend="ros",
                            liveness_timeout=liveness_timeout)  # fmt: skip
            result["framework_ros"] = asdict(ros)
            result["start_latency"] = ros_latency.run(liveness_timeout=liveness_timeout)
    result["naive"] = asdict(naive(scenario, counts, seed, realism))
    return result
