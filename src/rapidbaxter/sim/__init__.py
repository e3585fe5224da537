"""The simulated workcell: scenarios, MuJoCo physics, controllers, cameras, the contact
audit and realism profiles. Only the robot backend and benchmarks use it directly."""

from rapidbaxter.sim.physics import Simulation
from rapidbaxter.sim.realism import PROFILES, RealismProfile, realism_profile
from rapidbaxter.sim.scenario import (
    BoxSpec,
    PieceSpec,
    RandomPieces,
    Scenario,
    StripSpec,
    TableSpec,
    builtin_scenarios,
    load_scenario,
    scenario_from_dict,
)

__all__ = [
    "PROFILES",
    "BoxSpec",
    "PieceSpec",
    "RandomPieces",
    "RealismProfile",
    "Scenario",
    "Simulation",
    "StripSpec",
    "TableSpec",
    "builtin_scenarios",
    "load_scenario",
    "realism_profile",
    "scenario_from_dict",
]
