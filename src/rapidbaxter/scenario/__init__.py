"""Workcell scenarios as data: what a demo's cell contains (the table, the pieces,
the boxes, the colour strip, obstacles, decoy markers), the arms it uses and the
realism profile the simulated robot errs by. A YAML file or the equivalent frozen
dataclasses; loading validates everything and names the offending field.

Below the robot layer: the simulator builds a scenario's cell, and a real robot's
backend plans around its fixed parts."""

from rapidbaxter.scenario.cell import Scenario
from rapidbaxter.scenario.checks import reachable_by, validate
from rapidbaxter.scenario.files import (
    builtin_scenario_dir,
    builtin_scenarios,
    load_scenario,
    scenario_from_dict,
)
from rapidbaxter.scenario.layout import LAYOUTS, assign_markers, place_random
from rapidbaxter.scenario.parts import (
    BOX_WALL,
    RANDOM_PIECE_CLEARANCE,
    STRIP_SLOT,
    BoxSpec,
    DecoySpec,
    ObstacleSpec,
    PieceSpec,
    RandomPieces,
    StripSpec,
    TableSpec,
)
from rapidbaxter.scenario.realism import PROFILES, RealismProfile, realism_profile

__all__ = [
    "BOX_WALL",
    "LAYOUTS",
    "PROFILES",
    "RANDOM_PIECE_CLEARANCE",
    "STRIP_SLOT",
    "BoxSpec",
    "DecoySpec",
    "ObstacleSpec",
    "PieceSpec",
    "RandomPieces",
    "RealismProfile",
    "Scenario",
    "StripSpec",
    "TableSpec",
    "assign_markers",
    "builtin_scenario_dir",
    "builtin_scenarios",
    "load_scenario",
    "place_random",
    "reachable_by",
    "realism_profile",
    "scenario_from_dict",
    "validate",
]
