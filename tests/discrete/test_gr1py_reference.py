"""GR(1)-shaped missions against an outside solver: gr1py 0.3.1 (enumerative GR(1), test dependency).

The game is encoded in gr1c's language: the environment owns the state ``x`` and moves it
to any successor of (x, u); the system owns the input ``u`` and must pick an input enabled
at the next state. Labels are deterministic (gr1py has no stuttering labels; for one label
set per state the word of eq. (2) is stutter-equivalent to the usual one, and LTL\\X is
stutter-invariant), there are no progress groups, and the initial state shows no obstacle.
Mission: ``(GF p -> GF q) & G !o`` and its special cases.
"""

from __future__ import annotations

import contextlib
import io
import warnings

import numpy as np
import pytest
from gr1py.cli import loads
from gr1py.solve import check_realizable
from random_cases import random_system

from barrierplan.discrete import synthesize

MISSIONS = ["(GF p -> GF q) & G !o", "GF q & G !o", "GF p -> GF q", "GF q"]


def _states_with(ts, prop):
    return [s for s in range(ts.n_states) if any(prop in L for L in ts.labels[s])]


def _disj(terms):
    return "(" + " | ".join(terms) + ")" if terms else "False"


def gr1c_spec(ts, mission: str) -> str:
    n, m = ts.n_states, ts.n_inputs
    (s0,) = ts.initial
    env_trans = []
    for s in range(n):
        for u in range(m):
            succ = ts.successors(s, u).tolist()
            if succ:
                nxt = _disj(["x'=" + str(t) for t in succ])
                env_trans.append(f"((x={s} & u={u}) -> {nxt})")
    sys_trans = [
        f"((x'={s}) -> " + _disj(["u'=" + str(u) for u in np.flatnonzero(ts.enabled[s])]) + ")"
        for s in range(n)
    ]
    if "G !o" in mission:
        sys_trans += [f"!(x'={s})" for s in _states_with(ts, "o")]
    assume = _disj([f"x={s}" for s in _states_with(ts, "p")]) if "GF p" in mission else "True"
    goal = _disj([f"x={s}" for s in _states_with(ts, "q")])
    return "\n".join(
        [
            f"ENV: x [0,{n - 1}];",
            f"SYS: u [0,{m - 1}];",
            f"ENVINIT: x={s0};",
            f"ENVTRANS: []({' & '.join(env_trans)});",
            f"ENVGOAL: []<>{assume};",
            f"SYSINIT: {_disj([f'u={u}' for u in np.flatnonzero(ts.enabled[s0])])};",
            f"SYSTRANS: []({' & '.join(sys_trans)});",
            f"SYSGOAL: []<>{goal};",
        ]
    )


def gr1py_realizable(text: str) -> bool:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        tsys, exprtab = loads(text)
        return bool(check_realizable(tsys, exprtab))


def _cases(seed, n):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        ts = random_system(
            rng, int(rng.integers(2, 6)), int(rng.integers(1, 4)), p_nondet_label=0.0, p_group=0.0
        )
        if len(ts.initial) != 1 or any("o" in L for L in ts.labels[ts.initial[0]]):
            continue
        out.append(ts)
    return out


@pytest.mark.parametrize("seed", range(3))
def test_gr1_cases_agree_with_gr1py(seed):
    agree = {True: 0, False: 0}
    for i, ts in enumerate(_cases(seed, 40)):
        mission = MISSIONS[i % len(MISSIONS)]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ours = synthesize(ts, mission, diagnose=False).realizable
        theirs = gr1py_realizable(gr1c_spec(ts, mission))
        assert ours == theirs, (mission, ts.to_dict(), gr1c_spec(ts, mission))
        agree[ours] += 1
    assert agree[True] >= 5 and agree[False] >= 5


def test_hand_encoding_matches_gr1py():
    # x0 -u0-> {x1, x2}; x2 is an obstacle: the environment may always go there.
    text = gr1c_spec(
        __import__("discrete_helpers").system(
            ["x0", "x1", "x2"],
            ["x0"],
            ["u0"],
            [("x0", "u0", "x1"), ("x0", "u0", "x2"), ("x1", "u0", "x0"), ("x2", "u0", "x0")],
            {"x1": [["q"]], "x2": [["o"]]},
        ),
        "GF q & G !o",
    )
    assert "!(x'=2)" in text
    assert gr1py_realizable(text) is False


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10, 14))
def test_gr1_cases_agree_with_gr1py_many(seed):
    for i, ts in enumerate(_cases(seed, 250)):
        mission = MISSIONS[i % len(MISSIONS)]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ours = synthesize(ts, mission, diagnose=False).realizable
        assert ours == gr1py_realizable(gr1c_spec(ts, mission)), (mission, ts.to_dict())
