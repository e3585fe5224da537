"""``rapidbaxter bench ik``: IK success and speed on random reachable poses.

Targets are the forward kinematics of seeded random joint configurations within the
limits, so every one is reachable. Every solver starts from the same seed (the arm's
untucked pose, where a demo's arm usually is) and is judged by the same test:
pinocchio's forward kinematics of its answer within 1 mm and 0.01 rad of the target,
inside the joint limits. Baselines in the same run: our solver without restarts
(a single damped-least-squares solve from the seed) and TRAC-IK (``pytracik``,
installed with the ``bench`` extra) at its default 5 ms timeout.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rapidbaxter.errors import NoIKSolution
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES, load_description, named_pose
from rapidbaxter.motion import ArmIK, IKOptions

POSITION_TOL = 1e-3  # m
ROTATION_TOL = 0.01  # rad

Solver = Callable[[Pose, FloatArray], FloatArray | None]


def _rotation_error(a: FloatArray, b: FloatArray) -> float:
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


def _measure(
    ik: ArmIK, solver: Solver, targets: list[Pose], seed: FloatArray
) -> tuple[list[float], int]:
    """(solve times in s, successes)."""
    times, ok = [], 0
    for target in targets:
        t0 = time.perf_counter()
        q = solver(target, seed)
        times.append(time.perf_counter() - t0)
        if q is None or np.any(q < ik.lower - 1e-9) or np.any(q > ik.upper + 1e-9):
            continue
        got = ik.fk(q)
        if (
            np.linalg.norm(got.position - target.position) <= POSITION_TOL
            and _rotation_error(got.rotation, target.rotation) <= ROTATION_TOL
        ):
            ok += 1
    return times, ok


def _stats(runs: list[tuple[list[float], int]]) -> dict[str, Any]:
    times = [t for ts, _ in runs for t in ts]
    ms = np.array(times) * 1000.0
    return {
        "success_rate": round(sum(ok for _, ok in runs) / len(times), 4),
        "median_ms": round(float(np.median(ms)), 3),
        "p95_ms": round(float(np.percentile(ms, 95)), 3),
        "n": len(times),
    }


def _ours(ik: ArmIK, options: IKOptions, rng: np.random.Generator) -> Solver:
    def solve(target: Pose, seed: FloatArray) -> FloatArray | None:
        try:
            return ik.solve(target, seed, options, rng)
        except NoIKSolution:
            return None

    return solve


def _tracik(side: str) -> Solver | None:
    try:
        import pytracik
    except ImportError:
        return None
    desc = load_description()
    urdf = desc.urdf_path.read_text()
    solver = pytracik.TRAC_IK(
        "base", desc.arm(side).ee_link, urdf, 0.005, 1e-5, pytracik.SolveType.Speed
    )

    def solve(target: Pose, seed: FloatArray) -> FloatArray | None:
        w, x, y, z = target.quaternion
        p = target.position
        out = np.asarray(
            pytracik.ik(solver, np.asarray(seed, dtype=float), p[0], p[1], p[2], x, y, z, w)
        )
        # pytracik returns [status, q0..q6]; a status below 0 is TRAC-IK's failure.
        return out[1:] if out.size == 8 and out[0] >= 0 else None

    return solve


def run(n: int = 1000, seed: int = 0) -> dict[str, Any]:
    """Measure every solver on ``n`` poses per arm; the benchmark's JSON."""
    desc = load_description()
    out: dict[str, Any] = {"arms": {}, "baselines": {}}
    singles, traciks = [], []
    for side in SIDES:
        ik = ArmIK(side, desc)
        rng = np.random.default_rng(seed + (0 if side == "left" else 1))
        targets = [ik.fk(rng.uniform(ik.lower, ik.upper)) for _ in range(n)]
        start = np.array(named_pose(desc, "untucked", side))
        out["arms"][side] = _stats([_measure(ik, _ours(ik, IKOptions(), rng), targets, start)])
        single = IKOptions(max_attempts=1)  # one attempt from the seed, no restarts
        singles.append(_measure(ik, _ours(ik, single, rng), targets, start))
        tracik = _tracik(side)
        if tracik is not None:
            traciks.append(_measure(ik, tracik, targets, start))
    # Baselines pool both arms' poses (the same poses as ours).
    out["baselines"]["single_seed_dls"] = _stats(singles)
    if traciks:
        out["baselines"]["trac_ik"] = _stats(traciks)
    else:
        out["baselines_missing"] = {"trac_ik": "pytracik is not installed (pip install .[bench])"}
    return out
