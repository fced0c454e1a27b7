"""The docstring examples of the spec layer are executed (and must stay true)."""

import doctest
import importlib

import pytest

MODULES = ["syntax", "parse", "semantics", "simplify", "translate", "determinize", "monitor", "hoa"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(f"barrierplan.ltl.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
