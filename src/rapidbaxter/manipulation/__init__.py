"""Manipulation: grasp and place strategies, pick and place (thesis §2.4.4, §4.1)."""

from rapidbaxter.manipulation.aim import AimAcross
from rapidbaxter.manipulation.grasp import (
    FirstOf,
    Grasp,
    GraspChoice,
    GraspGenerator,
    SideGrasp,
    TopGrasp,
    default_grasp,
)
from rapidbaxter.manipulation.pick import (
    ApproachBlocked,
    GraspNotTried,
    MissedGrasp,
    NoGraspReachable,
    PickResult,
    pick,
)
from rapidbaxter.manipulation.place import DroppedPiece, FellOutOfPlace, PlaceNotTried, place
from rapidbaxter.manipulation.place_strategies import (
    BoxPlace,
    HandOver,
    PlaceGenerator,
    PutBack,
    SpectrumPlace,
)

__all__ = [
    "AimAcross",
    "ApproachBlocked",
    "BoxPlace",
    "DroppedPiece",
    "FellOutOfPlace",
    "FirstOf",
    "Grasp",
    "GraspChoice",
    "GraspGenerator",
    "GraspNotTried",
    "HandOver",
    "MissedGrasp",
    "NoGraspReachable",
    "PickResult",
    "PlaceGenerator",
    "PlaceNotTried",
    "PutBack",
    "SideGrasp",
    "SpectrumPlace",
    "TopGrasp",
    "default_grasp",
    "pick",
    "place",
]
