"""The simulated workcell: MuJoCo physics, controllers, cameras and the contact audit,
built from a scenario (:mod:`rapidbaxter.scenario`). Only the robot backend and
benchmarks use it directly."""

from rapidbaxter.sim.physics import Simulation

__all__ = ["Simulation"]
