"""Inverse kinematics of one arm with pinocchio: damped Newton steps with restarts.

From a seed (the arm's current joints, usually) Newton steps on the SE(3) error
(``log6``, with its Jacobian) converge in a handful of iterations when the pose is
near; otherwise random restarts within the joint limits run until the time budget.
A top grasp does not care about the gripper's turn about its own axis, or only
modulo a half turn: ``IKOptions.tool_axis`` says which.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from rapidbaxter.errors import ConfigurationError, NoIKSolution
from rapidbaxter.geometry import FloatArray, Pose, rz
from rapidbaxter.model import BaxterDescription, load_description
from rapidbaxter.model.kinematics import pinocchio_model

ToolAxis = Literal["fixed", "half_turn", "free"]


@dataclass(frozen=True)
class IKOptions:
    """How :class:`ArmIK` solves.

    Attributes:
        position_tolerance: m (the benchmark's 1 mm).
        orientation_tolerance: rad (the benchmark's 0.01 rad).
        tool_axis: the turn about the gripper's z axis: ``fixed`` (as given),
            ``half_turn`` (the pose turned by π about it is as good: a parallel
            gripper on a symmetric piece) or ``free`` (any turn).
        max_attempts: Newton attempts (restarts) before giving up: the limit that makes
            a run repeatable whatever the machine's load.
        time_budget: s of restarts before giving up regardless: a safety cap, far
            above the ~0.2 s that ``max_attempts`` take, so that on a loaded machine
            too the attempts, not the clock, end the search (a run repeats exactly).
        iterations: Newton steps per attempt.
        damping: Levenberg–Marquardt damping of each step.
        max_step: largest joint change of one step, rad.
    """

    position_tolerance: float = 1e-3
    orientation_tolerance: float = 0.01
    tool_axis: ToolAxis = "fixed"
    max_attempts: int = 200
    time_budget: float = 5.0
    iterations: int = 40
    damping: float = 1e-6
    max_step: float = 0.5

    def __post_init__(self) -> None:
        if self.tool_axis not in ("fixed", "half_turn", "free"):
            raise ConfigurationError(
                f"tool_axis must be 'fixed', 'half_turn' or 'free', not {self.tool_axis!r}"
            )
        if min(self.position_tolerance, self.orientation_tolerance, self.time_budget) <= 0:
            raise ConfigurationError("IK tolerances and time budget must be > 0")
        if self.max_attempts < 1:
            raise ConfigurationError(f"IK max_attempts must be ≥ 1, got {self.max_attempts}")


LIBRARY_SIZE = 400  # stored restart seeds per arm
LIBRARY_RESTARTS = 24  # restarts from the library before random ones

_HALF_TURN = pin.SE3(np.diag([-1.0, -1.0, 1.0]), np.zeros(3))


class ArmIK:
    """IK for one arm's 7 joints to its end-effector frame (``<side>_gripper``).

    Not thread-safe (it owns pinocchio data); make one per thread.
    """

    def __init__(self, side: str, desc: BaxterDescription | None = None) -> None:
        desc = desc or load_description()
        self.side = side
        self.arm = desc.arm(side)
        full = pinocchio_model(desc)
        keep = {full.getJointId(j) for j in self.arm.joints}
        lock = [j for j in range(1, full.njoints) if j not in keep]
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(self.arm.ee_link)
        order = [self.model.getJointId(j) for j in self.arm.joints]
        self._iq = np.array([self.model.joints[j].idx_q for j in order])
        # The reduced model holds exactly the arm's 7 joints, shoulder first.
        assert self.model.nq == 7 and self._iq.tolist() == list(range(7))
        self.lower, self.upper = desc.limits(self.arm.joints)
        self.lower = np.maximum(self.lower, self.model.lowerPositionLimit[self._iq])
        self.upper = np.minimum(self.upper, self.model.upperPositionLimit[self._iq])
        self.attempts = 0
        """Newton attempts made by the last :meth:`solve` (for benchmarks)."""
        # Restarts begin from the stored configurations whose end effector is nearest the
        # target (a fixed, seeded sample of the joint space), then go random.
        lib_rng = np.random.default_rng(7)
        self._library = lib_rng.uniform(self.lower, self.upper, size=(LIBRARY_SIZE, 7))
        poses = [self._fk(q) for q in self._library]
        self._lib_pos = np.array([m.translation for m in poses])
        self._lib_rot = np.array([m.rotation for m in poses])

    def fk(self, q: FloatArray) -> Pose:
        """End-effector pose at joints ``q`` (arm order)."""
        m = self._fk(self._to_model(q))
        return Pose.from_rotation(np.array(m.translation), np.array(m.rotation))

    def solve(
        self,
        target: Pose,
        seed: FloatArray | None = None,
        options: IKOptions | None = None,
        rng: np.random.Generator | None = None,
    ) -> FloatArray:
        """Joint values (arm order, within the limits) putting the end effector at
        ``target``; raises :class:`NoIKSolution` when the budget runs out."""
        options = options or IKOptions()
        goal = _target_se3(target, self.side)
        seed_q = self._seed(seed)
        rng = rng or np.random.default_rng(0)
        deadline = time.perf_counter() + options.time_budget
        goals = [goal] if options.tool_axis != "half_turn" else [goal, goal * _HALF_TURN]
        self.attempts = 0
        start = seed_q
        order: Iterator[int] | None = None
        while True:
            found = []
            for g in goals:
                self.attempts += 1
                q = self._attempt(start, g, options)
                if q is not None:
                    found.append(q)
            if found:
                best = min(found, key=lambda q: float(np.sum((q - seed_q) ** 2)))
                return np.array(best[self._iq])
            if self.attempts >= options.max_attempts or time.perf_counter() > deadline:
                break
            if order is None:
                order = self._nearest_seeds(goal, options.tool_axis)
            k = next(order, None)
            start = self._library[k] if k is not None else rng.uniform(self.lower, self.upper)
        p = target.position
        raise NoIKSolution(
            f"no IK solution for the {self.side} arm to position "
            f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m (quaternion "
            f"{np.round(target.quaternion, 3).tolist()}): {self.attempts} attempts within "
            "the joint limits; the pose may be out of reach"
        )

    # ------------------------------------------------------------------ internals

    def _attempt(self, q0: np.ndarray, goal: pin.SE3, o: IKOptions) -> np.ndarray | None:
        # The hot loop of IK: kept to few numpy calls (each costs microseconds).
        q = q0.copy()
        model, data, frame = self.model, self.data, self.frame
        lo, hi = self.lower, self.upper
        damping = o.damping * np.eye(6)
        pos_tol2, rot_tol2 = o.position_tolerance**2, o.orientation_tolerance**2
        free = o.tool_axis == "free"
        best = np.inf
        stalled = 0
        for _ in range(o.iterations):
            pin.computeJointJacobians(model, data, q)  # kinematics and joint Jacobians
            current = pin.updateFramePlacement(model, data, frame)
            if free:
                goal = _closest_about_z(goal, current)
            err_se3 = current.actInv(goal)
            err = pin.log6(err_se3).vector
            t = err_se3.translation
            e_pos, e_rot = t @ t, err[3:] @ err[3:]
            if e_pos < pos_tol2 and e_rot < rot_tol2:
                return q
            # Give up early on an attempt that has stopped improving (a joint limit or a
            # singularity): a restart elsewhere is cheaper.
            size = e_pos + 0.01 * e_rot
            if size < 0.9 * best:
                best, stalled = size, 0
            else:
                stalled += 1
                if stalled >= 6:
                    return None
            J = pin.getFrameJacobian(model, data, frame, pin.LOCAL)
            # LAPACK's Cholesky solve directly: numpy's solve() wrapper costs more than
            # the 6 x 6 solve itself.
            _, x, info = dposv(J @ J.T + damping, err)
            dq = J.T @ (x if info == 0 else np.linalg.lstsq(J @ J.T, err, rcond=None)[0])
            step = np.abs(dq).max()
            if step > o.max_step:
                dq *= o.max_step / step
            q = np.minimum(np.maximum(q + dq, lo), hi)
        return None

    def _nearest_seeds(self, goal: pin.SE3, tool_axis: ToolAxis) -> Iterator[int]:
        """Library seeds by distance of their end effector to ``goal``: position plus
        0.1 m per radian of rotation (position only when the tool axis turn is free)."""
        score = np.linalg.norm(self._lib_pos - goal.translation, axis=1)
        if tool_axis == "fixed":
            cos = (np.einsum("nij,ij->n", self._lib_rot, goal.rotation) - 1.0) / 2.0
            score = score + 0.1 * np.arccos(np.clip(cos, -1.0, 1.0))
        return iter(np.argsort(score)[:LIBRARY_RESTARTS].tolist())

    def _fk(self, q: np.ndarray) -> pin.SE3:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame)

    def _to_model(self, q: FloatArray) -> np.ndarray:
        out = pin.neutral(self.model)
        out[self._iq] = q
        return out

    def _seed(self, seed: FloatArray | None) -> np.ndarray:
        if seed is None:
            return self._to_model(np.clip(np.zeros(7), self.lower, self.upper))
        s = np.asarray(seed, dtype=float).reshape(-1)
        if s.shape != (7,) or not np.all(np.isfinite(s)):
            raise ConfigurationError(f"IK seed for the {self.side} arm must be 7 finite values")
        return self._to_model(np.clip(s, self.lower, self.upper))


def _target_se3(target: Pose, side: str) -> pin.SE3:
    if not isinstance(target, Pose):
        raise ConfigurationError(f"IK target must be a Pose, got {type(target).__name__}")
    if not (np.all(np.isfinite(target.position)) and np.all(np.isfinite(target.quaternion))):
        raise ConfigurationError(f"IK target for the {side} arm is not finite: {target}")
    return pin.SE3(np.array(target.rotation), np.array(target.position))


def _closest_about_z(goal: pin.SE3, current: pin.SE3) -> pin.SE3:
    """``goal`` turned about its own z axis to be nearest ``current``'s orientation."""
    R = goal.rotation.T @ current.rotation
    theta = np.arctan2(R[1, 0] - R[0, 1], R[0, 0] + R[1, 1])
    return pin.SE3(goal.rotation @ rz(theta), goal.translation)
