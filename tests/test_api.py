import importlib

import pytest

import rapidbaxter
import rapidbaxter.hri
import rapidbaxter.manipulation
import rapidbaxter.model
import rapidbaxter.motion
import rapidbaxter.robot
import rapidbaxter.tasks


@pytest.mark.parametrize(
    "module",
    [rapidbaxter, rapidbaxter.model, rapidbaxter.robot, rapidbaxter.hri, rapidbaxter.tasks],
)
def test_every_public_name_resolves(module):
    for name in module.__all__:
        assert getattr(module, name) is not None, name


def test_layers_import_alone():
    for name in (
        "rapidbaxter.model",
        "rapidbaxter.sim.physics",
        "rapidbaxter.robot",
        "rapidbaxter.motion",
        "rapidbaxter.hri",
        "rapidbaxter.tasks",
        "rapidbaxter.cli",
    ):
        importlib.import_module(name)


def test_unknown_top_level_names_fail_clearly():
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        _ = rapidbaxter.Nope
