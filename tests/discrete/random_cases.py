"""Seeded random transition systems and LTL\\X missions for the cross-check tests."""

from __future__ import annotations

import itertools

import numpy as np

from barrierplan.discrete import TransitionSystem

PATTERNS = [
    "G !o & GF p & GF q",
    "GF p & GF q",
    "G !o & GF p",
    "F p & G !o",
    "F (p & F q)",
    "G (p -> F q)",
    "GF p -> GF q",
    "(GF p -> GF q) & G !o",
    "FG p",
    "p U q",
    "!o U p",
    "G F p & F G !o",
    "G (o -> F p) & GF q",
    "F p & F q & G !o",
    "(p W q) & GF q",
    "G !o",
]


def random_formula(rng: np.random.Generator, props=("p", "q", "o"), depth: int = 3) -> str:
    """A random LTL\\X formula (Spot syntax), fully parenthesized."""
    if depth == 0 or rng.random() < 0.25:
        return str(rng.choice(props)) if rng.random() > 0.05 else str(rng.choice(["true", "false"]))
    op = rng.choice(["!", "F", "G", "&", "|", "U", "->", "W", "R"])
    a = random_formula(rng, props, depth - 1)
    match op:
        case "!" | "F" | "G":
            return f"{op}({a})"
        case _:
            b = random_formula(rng, props, depth - 1)
            return f"({a}) {op} ({b})"


def random_system(
    rng: np.random.Generator,
    n_states: int,
    n_inputs: int,
    props=("p", "q", "o"),
    p_enabled: float = 0.6,
    p_second: float = 0.35,
    p_nondet_label: float = 0.35,
    p_group: float = 0.3,
) -> TransitionSystem:
    """A random system: every state has an enabled input; labels are 1-2 label sets."""
    states = [f"s{i}" for i in range(n_states)]
    inputs = [f"u{i}" for i in range(n_inputs)]
    trans = []
    for s in range(n_states):
        en = rng.random(n_inputs) < p_enabled
        if not en.any():
            en[rng.integers(n_inputs)] = True
        for u in np.flatnonzero(en):
            k = 2 if (rng.random() < p_second and n_states > 1) else 1
            for t in rng.choice(n_states, size=k, replace=False):
                trans.append((states[s], inputs[u], states[int(t)]))
    subsets = [list(c) for r in range(len(props) + 1) for c in itertools.combinations(props, r)]
    labels = {}
    for s in range(n_states):
        k = 2 if rng.random() < p_nondet_label else 1
        picks = rng.choice(len(subsets), size=k, replace=False)
        # bias towards few propositions per set so targets are not everywhere
        labels[states[s]] = [subsets[int(i)] if rng.random() < 0.7 else [] for i in picks]
    groups = []
    if rng.random() < p_group:
        gu = [inputs[int(i)] for i in rng.choice(n_inputs, size=rng.integers(1, n_inputs + 1), replace=False)]
        gs = [states[int(i)] for i in rng.choice(n_states, size=rng.integers(1, n_states + 1), replace=False)]
        groups.append((gu, gs))
    n_init = 1 if rng.random() < 0.7 else 2
    initial = [states[int(i)] for i in rng.choice(n_states, size=min(n_init, n_states), replace=False)]
    return TransitionSystem.from_edges(states, initial, inputs, trans, labels, groups)
