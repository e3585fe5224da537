"""Rigid transforms shared by every layer.

:class:`Pose` is a frozen value object: a position in metres and a unit quaternion
``(w, x, y, z)`` (MuJoCo's and pinocchio's scalar-first convention), expressed in the
frame the caller names — by default the world frame, which is Baxter's URDF ``base``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rapidbaxter.errors import ConfigurationError

FloatArray = NDArray[np.float64]


def _unit_quat(q: ArrayLike) -> FloatArray:
    arr = np.asarray(q, dtype=float).reshape(4)
    n = float(np.linalg.norm(arr))
    if not np.isfinite(arr).all() or n < 1e-9:
        raise ConfigurationError(f"quaternion {arr.tolist()} is not a finite non-zero (w, x, y, z)")
    arr = arr / n
    # One canonical sign so that equal rotations compare equal.
    return -arr if arr[0] < 0 else arr


def quat_to_matrix(q: ArrayLike) -> FloatArray:
    w, x, y, z = _unit_quat(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: ArrayLike) -> FloatArray:
    m = np.asarray(R, dtype=float).reshape(3, 3)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return _unit_quat(q)


def rz(yaw: float) -> FloatArray:
    """The rotation by ``yaw`` rad about z (the one place it is written)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of(R: ArrayLike | Pose) -> float:
    """The heading of a rotation (or a pose's): the angle of its x axis about z, in
    (-π, π]; for a rotation about z alone, the inverse of :func:`rz`."""
    m = R.rotation if isinstance(R, Pose) else np.asarray(R, dtype=float)
    return float(np.arctan2(m[1, 0], m[0, 0]))


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> FloatArray:
    """URDF convention: fixed-axis X, then Y, then Z (R = Rz · Ry · Rx)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    return rz(yaw) @ ry @ rx


@dataclass(frozen=True)
class Pose:
    """A rigid transform.

    Attributes:
        position: translation (x, y, z) in metres.
        quaternion: rotation as a unit quaternion (w, x, y, z).
    """

    position: FloatArray = field(default_factory=lambda: np.zeros(3))
    quaternion: FloatArray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise ConfigurationError(f"pose position must be 3 finite numbers, got {p.tolist()}")
        p.setflags(write=False)
        q = _unit_quat(self.quaternion)
        q.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quaternion", q)

    @classmethod
    def from_matrix(cls, T: ArrayLike) -> Pose:
        m = np.asarray(T, dtype=float).reshape(4, 4)
        return cls(m[:3, 3].copy(), matrix_to_quat(m[:3, :3]))

    @classmethod
    def from_rotation(cls, position: ArrayLike, R: ArrayLike) -> Pose:
        return cls(np.asarray(position, dtype=float), matrix_to_quat(R))

    @property
    def rotation(self) -> FloatArray:
        return quat_to_matrix(self.quaternion)

    def matrix(self) -> FloatArray:
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position
        return T

    def __matmul__(self, other: Pose) -> Pose:
        return Pose.from_matrix(self.matrix() @ other.matrix())

    def inverse(self) -> Pose:
        R = self.rotation
        return Pose.from_rotation(-R.T @ self.position, R.T)

    def transform_point(self, point: ArrayLike) -> FloatArray:
        return self.rotation @ np.asarray(point, dtype=float) + self.position

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Pose):
            return NotImplemented
        return bool(
            np.array_equal(self.position, other.position)
            and np.array_equal(self.quaternion, other.quaternion)
        )

    def __hash__(self) -> int:
        return hash((self.position.tobytes(), self.quaternion.tobytes()))

    def __repr__(self) -> str:
        p = ", ".join(f"{v:.4f}" for v in self.position)
        q = ", ".join(f"{v:.4f}" for v in self.quaternion)
        return f"Pose(position=[{p}], quaternion=[{q}])"
