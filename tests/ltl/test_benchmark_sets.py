"""Published benchmark formulas (Dwyer et al., Etessami–Holzmann, Somenzi–Bloem, Menghi et
al., BEEM, Liberouter, Lily) pass the same checks as random formulas: semantics, TGBA,
deterministic automaton and SPIN agree on random lassos, and A_φ × A_¬φ is empty."""

import pathlib
import random

import pytest
from ltl_spin import SPIN, NeverClaim, run_spin, to_spin

from barrierplan.ltl import (
    Not,
    accepts_lasso,
    determinize,
    evaluate,
    parse,
    product_is_empty,
    to_string,
    translate,
)

DATA = pathlib.Path(__file__).parent / "data"
SETS = (
    "dwyer",
    "etessami_holzmann",
    "somenzi_bloem",
    "menghi_robotic",
    "beem",
    "liberouter",
    "lily",
)


def load(name: str) -> list[str]:
    lines = (DATA / f"{name}.ltl").read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]


# Formulas SPIN's own translator does not finish in 1 s (4 of them not in 20 s; measured at
# load 1): the Lily arbiters, mutually exclusive outputs under response and fairness
# requirements (lily 15-19 of Spot's numbering, 5 of the 12 kept). The SPIN cross-check runs on the rest; ours is checked on all
# of them against the semantics in test_benchmark_formula.
SPIN_TOO_SLOW = {"lily": 5}

CASES = [(name, i, text) for name in SETS for i, text in enumerate(load(name))]


def _random_lasso(rng, props):
    def letter():
        return frozenset(p for p in props if rng.random() < 0.5)

    return [letter() for _ in range(rng.randint(0, 4))], [
        letter() for _ in range(rng.randint(1, 4))
    ]


def test_sets_are_complete():
    assert {name: len(load(name)) for name in SETS} == {
        "dwyer": 30,
        "etessami_holzmann": 6,
        "somenzi_bloem": 18,
        "menghi_robotic": 15,
        "beem": 20,
        "liberouter": 31,
        "lily": 12,
    }


@pytest.mark.parametrize("name, index, text", CASES, ids=[f"{n}-{i}" for n, i, _ in CASES])
def test_benchmark_formula(name, index, text):
    f = parse(text)
    props = sorted(f.props)
    a = translate(f)
    d = determinize(f)
    assert d.is_deterministic
    assert product_is_empty(a, translate(Not(f), aps=a.aps))
    rng = random.Random(index)
    for _ in range(30):
        prefix, loop = _random_lasso(rng, props)
        v = evaluate(f, prefix, loop)
        assert accepts_lasso(a, prefix, loop) == v, (to_string(f), prefix, loop)
        assert accepts_lasso(d, prefix, loop) == v, (to_string(f), prefix, loop)


@pytest.mark.spin
@pytest.mark.parametrize("name", SETS)
def test_benchmark_set_against_spin(name):
    if SPIN is None:
        pytest.skip("spin is not installed (apt-get install spin)")
    compared = 0
    formulas = load(name)
    for index, text in enumerate(formulas):
        f = parse(text)
        props = sorted(f.props)
        claim, _ = run_spin(to_spin(f), timeout=1.0)
        if claim is None:
            continue
        spin = NeverClaim(claim, props)
        a = translate(f)
        rng = random.Random(index)
        for _ in range(30):
            prefix, loop = _random_lasso(rng, props)
            v = evaluate(f, prefix, loop)
            assert accepts_lasso(spin, prefix, loop) == v, (text, prefix, loop)
            assert accepts_lasso(a, prefix, loop) == v, (text, prefix, loop)
        compared += 1
    # SPIN times out on a few (W expands into U and G; the Lily arbiters above)
    assert compared >= min(0.75 * len(formulas), len(formulas) - SPIN_TOO_SLOW.get(name, 0))
