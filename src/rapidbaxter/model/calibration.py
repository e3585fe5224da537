"""A kinematic calibration: what a particular Baxter differs by from its URDF.

A real Baxter's joint encoders read a few milliradians off after Rethink's own
calibration drifts, and a hand camera sits a few millimetres and a fraction of a degree
away from where the URDF puts it. Both move every camera pose the robot reports, and so
every marker it perceives. A :class:`KinematicCalibration` holds the two corrections —
each joint's offset (its reported angle minus its true one) and each camera's mount
correction in its link — and :meth:`BaxterDescription.calibrated
<rapidbaxter.model.description.BaxterDescription.calibrated>` folds them into the
description, as a calibrated URDF would: the joint origins turned back by the offsets,
the optical frames moved by the corrections. Everything that reads the description
(forward kinematics, IK, the planning scene, camera poses) is then calibrated at once.

It is measured by :func:`rapidbaxter.perception.calibration.calibrate` and stored as a
JSON file (:meth:`save`, :meth:`load`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose

MAX_JOINT_OFFSET = 0.05
"""rad: an offset this large is not a calibration error but a wrong file or a robot
that wants Rethink's own joint calibration first (a few mrad is the usual drift)."""
MAX_MOUNT_SHIFT = 0.03
"""m: the same for a camera mount's position correction."""
MAX_MOUNT_TURN = 0.1
"""rad: and for its rotation."""
MAX_TABLE_TOP = 2.0
"""m: a surveyed table top further from the base is not a table the arms reach."""
_KEYS = frozenset({"joint_offsets_rad", "camera_mounts", "residual_px", "views", "table_top_m"})


@dataclass(frozen=True)
class KinematicCalibration:
    """Per-joint offsets and per-camera mount corrections (hashable, immutable).

    Attributes:
        joint_offsets: ``(joint, offset)`` pairs: the reported angle minus the true
            one, rad.
        camera_mounts: ``(camera, (x, y, z, rx, ry, rz))`` pairs: the true optical
            frame is this pose (a translation in m and a rotation vector in rad, in the
            camera's link) times the URDF's optical frame.
        residual_px: the RMS reprojection error the calibration left, px (0 if not
            measured).
        views: how many images it was measured from.
        table_top: the table top's height in the base frame as the calibration
            surveyed it (the markers' fitted poses less the pieces' height), m; None:
            not surveyed. The cell was measured with the arm before it was calibrated,
            and its told table carries that arm's error; a calibrated robot works on
            this one instead (see :func:`~rapidbaxter.scenario.fixed.resurveyed`).
    """

    joint_offsets: tuple[tuple[str, float], ...] = ()
    camera_mounts: tuple[tuple[str, tuple[float, float, float, float, float, float]], ...] = ()
    residual_px: float = 0.0
    views: int = 0
    table_top: float | None = None

    def __post_init__(self) -> None:
        if self.table_top is not None and not (
            math.isfinite(self.table_top) and abs(self.table_top) < MAX_TABLE_TOP
        ):
            raise ConfigurationError(
                f"calibration table_top_m is {self.table_top} m; it must be a finite height "
                f"within ±{MAX_TABLE_TOP} m of the robot's base (or left out)"
            )
        for joint, offset in self.joint_offsets:
            if not math.isfinite(offset) or abs(offset) > MAX_JOINT_OFFSET:
                raise ConfigurationError(
                    f"calibration offset of {joint} is {offset} rad; it must be finite and "
                    f"within ±{MAX_JOINT_OFFSET} rad (run the robot's own joint calibration "
                    "first if it is further off)"
                )
        for camera, mount in self.camera_mounts:
            if len(mount) != 6 or not all(math.isfinite(v) for v in mount):
                raise ConfigurationError(
                    f"calibration mount of {camera} must be six finite numbers "
                    f"(x, y, z in m, then a rotation vector in rad), got {mount}"
                )
            shift, turn = np.linalg.norm(mount[:3]), np.linalg.norm(mount[3:])
            if shift > MAX_MOUNT_SHIFT or turn > MAX_MOUNT_TURN:
                raise ConfigurationError(
                    f"calibration mount of {camera} moves it {shift * 1000:.1f} mm and "
                    f"{turn:.3f} rad; at most {MAX_MOUNT_SHIFT * 1000:.0f} mm and "
                    f"{MAX_MOUNT_TURN} rad are believable (is the camera loose?)"
                )

    @classmethod
    def of(
        cls,
        joint_offsets: Mapping[str, float] | None = None,
        camera_mounts: Mapping[str, Pose] | None = None,
        *,
        residual_px: float = 0.0,
        views: int = 0,
        table_top: float | None = None,
    ) -> KinematicCalibration:
        """From mappings (offsets in rad, mounts as poses in the camera link)."""
        mounts = tuple(
            (
                cam,
                (
                    *map(float, p.position),
                    *map(float, Rotation.from_matrix(p.rotation).as_rotvec()),
                ),
            )
            for cam, p in sorted((camera_mounts or {}).items())
        )
        return cls(
            tuple((j, float(v)) for j, v in sorted((joint_offsets or {}).items())),
            mounts,  # type: ignore[arg-type]
            float(residual_px),
            int(views),
            None if table_top is None else float(table_top),
        )

    def offset(self, joint: str) -> float:
        """The joint's offset (reported − true), rad; 0 for a joint not calibrated."""
        return dict(self.joint_offsets).get(joint, 0.0)

    def mount(self, camera: str) -> Pose | None:
        """The camera's mount correction in its link, or None."""
        m = dict(self.camera_mounts).get(camera)
        if m is None:
            return None
        return Pose.from_rotation(np.array(m[:3]), Rotation.from_rotvec(m[3:]).as_matrix())

    # ------------------------------------------------------------------ files

    def to_dict(self) -> dict[str, Any]:
        return {
            "joint_offsets_rad": dict(self.joint_offsets),
            "camera_mounts": {
                cam: {"position_m": list(m[:3]), "rotation_vector_rad": list(m[3:])}
                for cam, m in self.camera_mounts
            },
            "residual_px": self.residual_px,
            "views": self.views,
            **({"table_top_m": self.table_top} if self.table_top is not None else {}),
        }

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], source: str = "calibration"
    ) -> KinematicCalibration:
        unknown = sorted(set(data) - _KEYS)
        if unknown:
            raise ConfigurationError(
                f"{source}: unknown key(s) {unknown}; a calibration has {sorted(_KEYS)}"
            )
        try:
            offsets = {str(k): float(v) for k, v in data.get("joint_offsets_rad", {}).items()}
            mounts = tuple(
                (str(cam), (*map(float, m["position_m"]), *map(float, m["rotation_vector_rad"])))
                for cam, m in sorted(data.get("camera_mounts", {}).items())
            )
            return cls(
                tuple(sorted(offsets.items())),
                mounts,  # type: ignore[arg-type]
                float(data.get("residual_px", 0.0)),
                int(data.get("views", 0)),
                None if data.get("table_top_m") is None else float(data["table_top_m"]),
            )
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise ConfigurationError(
                f"{source} is not a calibration: {exc!r}. It wants "
                '{"joint_offsets_rad": {joint: rad}, "camera_mounts": {camera: '
                '{"position_m": [x, y, z], "rotation_vector_rad": [rx, ry, rz]}}}, as '
                "`rapidbaxter calibrate` writes it"
            ) from exc

    def save(self, path: Path | str) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path

    @classmethod
    def load(cls, path: Path | str) -> KinematicCalibration:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError as exc:
            raise ConfigurationError(
                f"no calibration file {path}; `rapidbaxter calibrate --out {path}` measures one"
            ) from exc
        except json.JSONDecodeError as exc:
            raise ConfigurationError(f"calibration file {path} is not JSON: {exc}") from exc
        if not isinstance(data, dict):
            raise ConfigurationError(f"calibration file {path} holds no JSON object")
        return cls.from_dict(data, str(path))


def as_calibration(
    calibration: KinematicCalibration | Path | str | None,
) -> KinematicCalibration | None:
    """A calibration given as itself, a file written by :meth:`KinematicCalibration.save`,
    or None (the URDF as shipped)."""
    if calibration is None or isinstance(calibration, KinematicCalibration):
        return calibration
    return KinematicCalibration.load(calibration)
