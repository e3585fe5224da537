"""Manipulation: grasp strategies and the pick (thesis §2.4.4, §4.1). Place strategies
and the stock states that use them come with the rest of the pick-and-place issue."""

from rapidbaxter.manipulation.grasp import Grasp, GraspChoice, GraspGenerator, TopGrasp
from rapidbaxter.manipulation.pick import MissedGrasp, PickResult, pick

__all__ = [
    "Grasp",
    "GraspChoice",
    "GraspGenerator",
    "MissedGrasp",
    "PickResult",
    "TopGrasp",
    "pick",
]
