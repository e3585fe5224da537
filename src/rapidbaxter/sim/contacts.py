"""The contact audit: every contact between the robot and anything else, classified.

A contact is recorded once per body pair while it lasts (start, end, deepest
penetration). It is *allowed* when a finger touches a piece (grasping) or a held
piece touches the world (placing); every other robot contact — an arm brushing the
table, a knocked piece, a self-collision the SRDF does not excuse — is not. A piece
that moves while no gripper holds it is recorded as *disturbed*.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass
class ContactRecord:
    """One contact episode between two bodies.

    Attributes:
        start, end: sim times, s (end is None while it lasts).
        body1, body2: the bodies (robot side first).
        max_depth: deepest penetration seen, m (positive = interpenetrating).
        allowed: whether the contact is part of grasping or placing.
        kind: ``grasp``, ``place``, ``gripper`` (a gripper's own fingertips meeting),
            ``self`` or ``robot-world``.
    """

    start: float
    end: float | None
    body1: str
    body2: str
    max_depth: float
    allowed: bool
    kind: str

    def summary(self) -> dict[str, object]:
        """For people and JSON: when it began (s), the two bodies, kind, depth (mm)."""
        return {"t": round(self.start, 3), "bodies": [self.body1, self.body2],
                "kind": self.kind, "depth_mm": round(self.max_depth * 1000, 2)}  # fmt: skip


@dataclass(frozen=True)
class Disturbance:
    """A piece that moved without a finger on it. Attributes: time (s), piece,
    displacement (m) from where it rested."""

    time: float
    piece: str
    displacement: float


# Contacts between the same two bodies that break for less than this (s) are one
# episode: resting contacts flicker at the millimetre scale every few steps.
CONTACT_GAP = 0.05
# A piece counts as moved past this displacement from its rest pose (m).
DISTURB_DISTANCE = 0.005
# A piece held (both fingers of one gripper on it) within this time (s) is being
# manipulated — picked, carried or just released — not disturbed. A piece pushed by a
# single finger is disturbed.
TOUCH_MEMORY = 0.5


class ContactAudit:
    """Watches ``data.contact`` every step (vectorised; the Python work is per robot
    contact only)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        robot_bodies: set[int],
        finger_bodies: dict[int, str],
        piece_bodies: dict[int, str],
    ) -> None:
        self.model = model
        self._robot_geom = np.isin(model.geom_bodyid, list(robot_bodies))
        self._finger = finger_bodies  # body id -> side
        self._pieces = piece_bodies
        self._piece_geom = np.isin(model.geom_bodyid, list(piece_bodies))
        self.records: list[ContactRecord] = []
        self.disturbances: list[Disturbance] = []
        self._active: dict[tuple[int, int], ContactRecord] = {}
        self._recent: dict[tuple[int, int], ContactRecord] = {}  # ended within CONTACT_GAP
        self._last_touch: dict[int, float] = {}
        self._held_by: dict[int, str] = {}  # piece body -> gripper side
        self._rest: dict[int, np.ndarray] = {}
        self._disturbed_now: set[int] = set()

    def held_pieces(self) -> dict[str, str]:
        """Piece name -> side of the gripper whose two fingers touch it now."""
        return {self._pieces[b]: side for b, side in self._held_by.items()}

    def update(self, data: mujoco.MjData) -> None:
        now = float(data.time)
        n = data.ncon
        seen: set[tuple[int, int]] = set()
        held: dict[int, set[int]] = {}
        if n:
            g1 = data.contact.geom1[:n]
            g2 = data.contact.geom2[:n]
            interesting = (
                self._robot_geom[g1]
                | self._robot_geom[g2]
                | (self._piece_geom[g1] | self._piece_geom[g2])
            )
            bodies = self.model.geom_bodyid
            # First pass: which pieces do fingers touch (so the second pass knows
            # which pieces are held).
            contacts = []
            for k in np.flatnonzero(interesting):
                b1, b2 = int(bodies[g1[k]]), int(bodies[g2[k]])
                depth = -float(data.contact.dist[k])
                contacts.append((b1, b2, depth))
                for fb, pb in ((b1, b2), (b2, b1)):
                    if fb in self._finger and pb in self._pieces:
                        held.setdefault(pb, set()).add(fb)
            self._held_by = {
                pb: self._finger[next(iter(fs))]
                for pb, fs in held.items()
                if len({self._finger[f] for f in fs}) == 1 and len(fs) >= 2
            }
            for pb in self._held_by:
                self._last_touch[pb] = now
            for b1, b2, depth in contacts:
                kind = self._classify(b1, b2)
                if kind is None:
                    continue
                r1, r2 = (b1, b2) if self._is_robot(b1) or b1 in self._held_by else (b2, b1)
                key = (r1, r2)
                seen.add(key)
                rec = self._active.get(key)
                if rec is None and key in self._recent:
                    rec = self._recent.pop(key)
                    if now - (rec.end or now) <= CONTACT_GAP:
                        rec.end = None
                        self._active[key] = rec
                    else:
                        rec = None
                if rec is None:
                    rec = ContactRecord(
                        start=now,
                        end=None,
                        body1=self._name(r1),
                        body2=self._name(r2),
                        max_depth=depth,
                        allowed=kind in ("grasp", "place", "gripper"),
                        kind=kind,
                    )
                    self._active[key] = rec
                    self.records.append(rec)
                else:
                    rec.max_depth = max(rec.max_depth, depth)
        else:
            self._held_by = {}
        for key in [k for k in self._active if k not in seen]:
            rec = self._active.pop(key)
            rec.end = now
            self._recent[key] = rec

    def check_disturbance(self, data: mujoco.MjData, piece_qpos: dict[int, int]) -> None:
        """Compare each untouched piece with where it rested (call a few times a second)."""
        now = float(data.time)
        for body, adr in piece_qpos.items():
            pos = np.array(data.qpos[adr : adr + 3])
            touched = now - self._last_touch.get(body, -np.inf) < TOUCH_MEMORY
            rest = self._rest.get(body)
            if rest is None or touched:
                self._rest[body] = pos
                self._disturbed_now.discard(body)
                continue
            moved = float(np.linalg.norm(pos - rest))
            if moved > DISTURB_DISTANCE and body not in self._disturbed_now:
                self.disturbances.append(Disturbance(now, self._pieces[body], moved))
                self._disturbed_now.add(body)
            if body in self._disturbed_now:
                speed = np.linalg.norm(data.qvel[self._dof(body) : self._dof(body) + 3])
                if speed < 1e-3:  # at rest again: this is its new rest pose
                    self._rest[body] = pos
                    self._disturbed_now.discard(body)

    def _dof(self, body: int) -> int:
        return int(self.model.jnt_dofadr[self.model.body_jntadr[body]])

    def _is_robot(self, body: int) -> bool:
        return (
            bool(self._robot_geom[self.model.body_geomadr[body]])
            if self.model.body_geomnum[body]
            else False
        )

    def _name(self, body: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"

    def _classify(self, b1: int, b2: int) -> str | None:
        r1, r2 = self._is_robot(b1), self._is_robot(b2)
        if r1 and r2:
            if b1 in self._finger and b2 in self._finger and self._finger[b1] == self._finger[b2]:
                return "gripper"  # one gripper's fingertips meet when it closes on nothing
            return "self"
        if r1 or r2:
            robot, other = (b1, b2) if r1 else (b2, b1)
            if robot in self._finger and other in self._pieces:
                return "grasp"
            return "robot-world"
        if b1 in self._held_by or b2 in self._held_by:
            return "place"
        return None  # world with world (a piece on the table): not the robot's doing
