"""Differential tests in the style of Spot's ltlcross.

Random formulas (every operator, 2–5 propositions) are checked on random lassos by four
independent routes that must agree: the lasso semantics, the TGBA (product with the lasso,
accepting-cycle search), the deterministic automaton (generalized Büchi or parity), and SPIN's
translator (``spin -f``, never claim parsed here). For every formula the product
A_φ × A_¬φ must be empty.
"""

import random

import pytest
from ltl_random import random_formula, random_lasso
from ltl_spin import SPIN, NeverClaim, run_spin, to_spin

from barrierplan.ltl import (
    Not,
    accepts_lasso,
    determinize,
    evaluate,
    product_is_empty,
    to_string,
    translate,
)

LASSOS = 20


def _check_formula(rng, f, props, spin_claim=None):
    a = translate(f)
    d = determinize(f)
    assert d.is_deterministic, to_string(f)
    assert product_is_empty(a, translate(Not(f), aps=a.aps)), (
        f"A_f x A_!f non-empty: {to_string(f)}"
    )
    for _ in range(LASSOS):
        prefix, loop = random_lasso(rng, props)
        expected = evaluate(f, prefix, loop)
        got = {
            "tgba": accepts_lasso(a, prefix, loop),
            "deterministic": accepts_lasso(d, prefix, loop),
        }
        if spin_claim is not None:
            got["spin"] = accepts_lasso(spin_claim, prefix, loop)
        for route, value in got.items():
            assert value == expected, (
                f"{route} says {value} but the semantics says {expected} for "
                f"{to_string(f)} on prefix={[sorted(x) for x in prefix]} loop={[sorted(x) for x in loop]}"
            )


@pytest.mark.parametrize("seed", range(8))
def test_random_formulas_semantics_tgba_deterministic(seed):
    rng = random.Random(1000 + seed)
    for _ in range(30):
        props = [f"p{i}" for i in range(rng.randint(2, 5))]
        f = random_formula(rng, props, rng.randint(1, 8))
        _check_formula(rng, f, props)


@pytest.mark.spin
@pytest.mark.parametrize("seed", range(5))
def test_random_formulas_against_spin(seed):
    if SPIN is None:
        pytest.skip("spin is not installed (apt-get install spin)")
    rng = random.Random(2000 + seed)
    compared = 0
    for _ in range(30):
        props = [f"p{i}" for i in range(rng.randint(2, 5))]
        f = random_formula(rng, props, rng.randint(1, 6))
        claim, _ = run_spin(to_spin(f), timeout=1.0)
        if claim is None:
            continue  # SPIN blows up on some formulas; skip those it cannot do in time
        _check_formula(rng, f, props, NeverClaim(claim, props))
        compared += 1
    assert compared >= 20  # the comparison must really happen for most formulas
