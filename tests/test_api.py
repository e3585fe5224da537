import importlib

import pytest

import rapidbaxter.model
import rapidbaxter.robot


@pytest.mark.parametrize("module", [rapidbaxter.model, rapidbaxter.robot])
def test_every_public_name_resolves(module):
    for name in module.__all__:
        assert getattr(module, name) is not None, name


def test_layers_import_alone():
    for name in (
        "rapidbaxter.model",
        "rapidbaxter.sim.physics",
        "rapidbaxter.robot",
        "rapidbaxter.cli",
    ):
        importlib.import_module(name)
