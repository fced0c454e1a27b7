"""Random formulas and lasso words for the differential tests (in the style of Spot's randltl)."""

from __future__ import annotations

import random

from barrierplan.ltl import (
    FALSE,
    TRUE,
    And,
    Equiv,
    Finally,
    Globally,
    Implies,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
    Xor,
)

UNARY = (Not, Finally, Globally)
BINARY = (Until, WeakUntil, Release, StrongRelease, Implies, Equiv, Xor)
NARY = (And, Or)


def random_formula(rng: random.Random, props: list[str], size: int):
    """A random formula with about ``size`` operators, every operator possible."""
    if size <= 0:
        r = rng.random()
        if r < 0.05:
            return TRUE
        if r < 0.1:
            return FALSE
        return Prop(rng.choice(props))
    kind = rng.random()
    if kind < 0.3:
        return rng.choice(UNARY)(random_formula(rng, props, size - 1))
    left = rng.randint(0, size - 1)
    a = random_formula(rng, props, left)
    b = random_formula(rng, props, size - 1 - left)
    if kind < 0.5:
        return rng.choice(NARY)((a, b))
    return rng.choice(BINARY)(a, b)


def random_lasso(rng: random.Random, props: list[str], max_prefix: int = 4, max_loop: int = 4):
    def letter():
        return frozenset(p for p in props if rng.random() < 0.5)

    prefix = [letter() for _ in range(rng.randint(0, max_prefix))]
    loop = [letter() for _ in range(rng.randint(1, max_loop))]
    return prefix, loop
