"""Manipulation: grasp and place strategies, pick and place (thesis §2.4.4, §4.1)."""

from rapidbaxter.manipulation.grasp import Grasp, GraspChoice, GraspGenerator, TopGrasp
from rapidbaxter.manipulation.pick import MissedGrasp, PickResult, pick
from rapidbaxter.manipulation.place import BoxPlace, PlaceGenerator, SpectrumPlace, place

__all__ = [
    "BoxPlace",
    "Grasp",
    "GraspChoice",
    "GraspGenerator",
    "MissedGrasp",
    "PickResult",
    "PlaceGenerator",
    "SpectrumPlace",
    "TopGrasp",
    "pick",
    "place",
]
