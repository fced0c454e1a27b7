"""The docstring examples of the plant layer (the protocol's plants, the loop, the barrier) run and stay true."""

import doctest
import importlib

import pytest

MODULES = ["controllers.plants", "controllers.closed_loop", "barriers.quadrotor", "barriers.barrier",
           "systems.double_integrator", "systems.quadrotor"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(f"barrierplan.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
