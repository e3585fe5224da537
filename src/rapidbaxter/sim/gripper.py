"""Baxter's electric gripper in the simulator: one motor drives both fingers towards a
set-point that ramps at the fingers' speed; "done" and "gripping" as the real gripper
reports them."""

from __future__ import annotations

import mujoco

from rapidbaxter.model import BaxterDescription
from rapidbaxter.sim.controllers import RampedTarget

# Gripper finger speed when opening or closing (m/s per finger). The URDF's 5 m/s is a
# placeholder; Baxter's electric gripper closes its 2 cm travel in about half a second.
GRIPPER_SPEED = 0.04
# "Gripping": commanded closed, fingers stopped short of closed by an object at least
# this wide (m per finger) and pressing with at least this share of the full force.
GRIP_MIN_GAP = 0.002
# The position error within which a gripper move counts as done, a share of the travel:
# baxter_interface's default dead zone, 5 % (``Gripper.valid_parameters``).
GRIPPER_DEAD_ZONE = 0.05
GRIP_MIN_FORCE_SHARE = 0.5


class GripperPhysics:
    """``side``'s gripper in ``model``: its motor's set-point (:attr:`target`), whether it
    was last told to close (:attr:`closing`), and what its fingers do."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        desc: BaxterDescription,
        side: str,
        actuator: int,
    ) -> None:
        gripper = desc.arms[side].gripper
        self._data = data
        self._actuator = actuator
        self.lo, self.hi = gripper.opening_range
        self.effort = desc.joints[gripper.finger_joints[0]].effort
        driver, follower = (
            int(model.jnt_qposadr[model.joint(j).id]) for j in gripper.finger_joints
        )
        self._driver, self._follower = driver, follower
        self._dof = int(model.jnt_dofadr[model.joint(gripper.finger_joints[0]).id])
        self.target = RampedTarget(self.hi, self.hi, GRIPPER_SPEED)
        self.closing = False

    def command(self, closed: bool) -> None:
        g = self.target
        # Closing aims past the stop so that the full force presses on what is held.
        g.goal = self.lo - 0.01 if closed else self.hi
        # A new command moves the fingers from where they are: the set-point of a
        # squeeze lies past the fingers, and the motor's position loop starts from its
        # measured position, not from there.
        opening = self.opening()
        g.value = min(g.value, opening) if closed else max(g.value, opening)
        self.closing = closed

    def opening(self) -> float:
        """Finger travel from closed, m (0 = closed, 0.0208 = open), the mean of both
        fingers (the follower's joint is negative by the URDF's mimic)."""
        return float(self._data.qpos[self._driver] - self._data.qpos[self._follower]) / 2

    def force(self) -> float:
        """Squeezing force of the gripper motor, N (positive when closing on something)."""
        return float(-self._data.actuator_force[self._actuator])

    def settled(self) -> bool:
        """Whether the gripper's command is done, as Baxter's gripper reports it (the
        blocking test of ``baxter_interface.Gripper.command_position``): the fingers
        within the dead zone of the commanded position, or, closing, gripping."""
        band = GRIPPER_DEAD_ZONE * (self.hi - self.lo)
        opening = self.opening()
        if self.closing:
            return self.gripping() or opening <= self.lo + band
        return opening >= self.hi - band

    def gripping(self) -> bool:
        if not self.closing:
            return False
        opening = self.opening()
        return (
            opening > GRIP_MIN_GAP
            # the motor's set-point past the fingers: something holds them apart (the
            # force alone is the last step's, stale at the instant of a new command)
            and self.target.value < opening
            and self.force() > GRIP_MIN_FORCE_SHARE * self.effort
            and abs(float(self._data.qvel[self._dof])) < 0.01
        )
