"""The public API: every exported name resolves, is documented, and importing stays light."""

import subprocess
import sys

import pytest

import barrierplan


@pytest.mark.parametrize("name", [n for n in barrierplan.__all__ if n != "__version__"])
def test_every_public_name_resolves_and_is_documented(name):
    value = getattr(barrierplan, name)
    assert (value.__doc__ or "").strip(), f"barrierplan.{name} has no docstring"


def test_unknown_names_are_attribute_errors():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        barrierplan.nope  # noqa: B018


def test_import_is_light_and_ltl_needs_no_jax():
    code = ("import sys, barrierplan as bp; bp.parse_formula('GF a'); "
            "print('jax' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
