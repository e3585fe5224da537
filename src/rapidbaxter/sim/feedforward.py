"""The arm controller's inverse-dynamics feed-forward, as Baxter's runs it.

Rethink's joint trajectory action server runs by default in ``position_w_id`` mode: it
sends each arm the trajectory's positions in raw position mode and, beside them, the
point's velocities and accelerations on ``/robot/limb/<side>/inverse_dynamics_command``,
from which the robot adds the torques its own dynamic model says the motion needs
(baxter_interface, ``joint_trajectory_action_server.py``). Without it a position loop
as soft as a series-elastic joint's lags while the arm speeds up and overshoots while
it slows down.

The model is the robot's, not the simulator's: the URDF's link inertias (pinocchio's
joint-space inertia matrix at the *reported* joint angles) plus the geared motors'
reflected inertia, of which the realism profile's ``feedforward_inertia_scale`` is
known (the simulated arm is built from the same URDF, so 1 would be a perfect model,
which no real robot has). Gravity is compensated separately (as on Baxter), and the velocity
terms are left out (at Baxter's speeds they are a few per cent of the inertial ones).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rapidbaxter.geometry import FloatArray
from rapidbaxter.model import SIDES, BaxterDescription
from rapidbaxter.model.kinematics import pinocchio_model
from rapidbaxter.model.mujoco_robot import ARM_ARMATURE


class InverseDynamics:
    """Joint torques that give an arm a commanded acceleration, from the robot's model."""

    def __init__(self, desc: BaxterDescription, scale: float = 1.0) -> None:
        self.scale = scale
        """The share of the true inertia the model knows (the realism profile's)."""
        self._model = pinocchio_model(desc)
        self._data = self._model.createData()
        self._q = pin.neutral(self._model)
        m = self._model
        self._iq = {
            s: np.array([m.idx_qs[m.getJointId(j)] for j in desc.arms[s].joints]) for s in SIDES
        }
        iv = {s: np.array([m.idx_vs[m.getJointId(j)] for j in desc.arms[s].joints]) for s in SIDES}
        # crba fills the upper triangle: an arm's block read from it, (row ≤ column).
        self._block = {s: (np.minimum.outer(v, v), np.maximum.outer(v, v)) for s, v in iv.items()}

    def torques(self, side: str, q: FloatArray, qdd: FloatArray) -> FloatArray:
        """τ = (M(q) + armature) · q̈ for ``side``'s seven joints (N·m)."""
        self._q[self._iq[side]] = q
        full = pin.crba(self._model, self._data, self._q)
        block = full[self._block[side]]
        qdd = np.asarray(qdd, dtype=float)
        return np.asarray(self.scale * (block @ qdd + ARM_ARMATURE * qdd), dtype=float)
