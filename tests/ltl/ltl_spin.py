"""SPIN's LTL translator as an outside reference: formula → `spin -f` → never claim → automaton.

`spin -f 'φ'` prints a never claim accepting exactly the words that satisfy φ (a state-based
Büchi automaton: states whose labels start with ``accept`` are accepting). This module writes
formulas in SPIN's syntax (``[]``, ``<>``, ``U``, ``V``, ``&&``, ``||``, ``!``, ``->``,
``<->``; ``W`` and ``M`` expanded), runs SPIN with a timeout and parses the claim itself.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import time

from barrierplan.ltl import (
    And,
    Equiv,
    FalseConst,
    Finally,
    Globally,
    Implies,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    TrueConst,
    Until,
    WeakUntil,
    Xor,
)
from barrierplan.ltl.automata import AbstractAutomaton, Acceptance, AcceptanceKind, Edge

SPIN = shutil.which("spin")


def to_spin(f) -> str:
    """The formula in SPIN's syntax, fully parenthesized; W, M and xor expanded."""
    match f:
        case TrueConst():
            return "true"
        case FalseConst():
            return "false"
        case Prop(name):
            if not re.fullmatch(r"[a-z_][a-z0-9_]*", name):
                raise ValueError(f"SPIN needs lower-case proposition names, got {name!r}")
            return name
        case Not(o):
            return f"!({to_spin(o)})"
        case And(ops):
            return "(" + " && ".join(f"({to_spin(o)})" for o in ops) + ")"
        case Or(ops):
            return "(" + " || ".join(f"({to_spin(o)})" for o in ops) + ")"
        case Implies(a, b):
            return f"(({to_spin(a)}) -> ({to_spin(b)}))"
        case Equiv(a, b):
            return f"(({to_spin(a)}) <-> ({to_spin(b)}))"
        case Xor(a, b):
            return f"!(({to_spin(a)}) <-> ({to_spin(b)}))"
        case Until(a, b):
            return f"(({to_spin(a)}) U ({to_spin(b)}))"
        case Release(a, b):
            return f"(({to_spin(a)}) V ({to_spin(b)}))"
        case WeakUntil(a, b):
            x, y = to_spin(a), to_spin(b)
            return f"((({x}) U ({y})) || ([]({x})))"
        case StrongRelease(a, b):
            x, y = to_spin(a), to_spin(b)
            return f"(({y}) U (({x}) && ({y})))"
        case Finally(o):
            return f"<>({to_spin(o)})"
        case Globally(o):
            return f"[]({to_spin(o)})"
        case _:
            raise TypeError(f"not a formula: {f!r}")


def run_spin(formula_text: str, timeout: float = 10.0) -> tuple[str | None, float]:
    """Run ``spin -f`` with a CPU-time limit; return (never claim or None if over, seconds).

    The limit is on CPU time (``ulimit -t``, i.e. RLIMIT_CPU), not wall-clock time, so that a
    busy machine does not turn a formula SPIN can do into a skipped one; a generous wall-clock
    limit backs it up. The limit is set by a shell that then execs SPIN, not by a
    ``preexec_fn``: once JAX's threads run in the test process, a Python-level fork hook in
    the child is unsafe (and pytest turns its complaint into an error).
    """
    t0 = time.perf_counter()
    seconds = max(1, math.ceil(timeout))
    try:
        out = subprocess.run(
            ["/bin/sh", "-c", f'ulimit -t {seconds} && exec "$0" -f "$1"', SPIN, formula_text],
            capture_output=True,
            text=True,
            timeout=10 * timeout + 10,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return None, time.perf_counter() - t0
    dt = time.perf_counter() - t0
    if out.returncode < 0:  # killed by SIGXCPU / SIGKILL at the CPU limit
        return None, dt
    if out.returncode != 0 or "never" not in out.stdout:
        raise RuntimeError(f"spin failed on {formula_text!r}: {out.stdout}{out.stderr}")
    return out.stdout, dt


_GUARD_TOKEN = re.compile(r"\s*(&&|\|\||!|\(|\)|[A-Za-z_][A-Za-z0-9_]*|[01])")


def _compile_guard(text: str):
    """Compile a never-claim guard (props, 0/1/true/false, !, &&, ||, parentheses)."""
    pieces = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        m = _GUARD_TOKEN.match(text, pos)
        if m is None:
            raise ValueError(f"cannot read guard {text!r} at {pos}")
        tok = m.group(1)
        pos = m.end()
        if tok == "&&":
            pieces.append(" and ")
        elif tok == "||":
            pieces.append(" or ")
        elif tok == "!":
            pieces.append(" not ")
        elif tok in ("(", ")"):
            pieces.append(tok)
        elif tok in ("1", "true"):
            pieces.append(" True ")
        elif tok in ("0", "false"):
            pieces.append(" False ")
        else:
            pieces.append(f" ({tok!r} in L) ")
    code = compile("".join(pieces), "<guard>", "eval")
    return lambda letter: eval(code, {}, {"L": letter})  # noqa: S307 - our own compiled guard


class NeverClaim(AbstractAutomaton):
    """A never claim as a transition-based Büchi automaton (mark 0 on edges leaving accept_ states)."""

    def __init__(self, text: str, aps):
        self.aps = tuple(aps)
        self.acceptance = Acceptance(AcceptanceKind.GENERALIZED_BUCHI, 1)
        self.is_deterministic = False
        body = text[text.index("{") + 1 : text.rindex("}")]
        body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
        lines = [ln.strip() for ln in body.splitlines() if ln.strip()]
        states: list[
            dict
        ] = []  # {"labels": [...], "options": [(guard_text, target or ACCEPT_ALL)], "skip": bool}
        current = None
        for ln in lines:
            m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*):", ln)
            if m:
                if current is None or current["options"] or current["skip"] or current["closed"]:
                    current = {"labels": [], "options": [], "skip": False, "closed": False}
                    states.append(current)
                current["labels"].append(m.group(1))
                continue
            if ln in ("do", "if"):
                continue
            if ln in ("od;", "fi;", "od", "fi"):
                current["closed"] = True
                continue
            if ln in ("skip", "skip;"):
                current["skip"] = True
                continue
            if ln in ("false;", "false"):
                current["closed"] = True
                continue
            m = re.fullmatch(r"::\s*atomic\s*\{\s*(.*)\s*->\s*assert\(.*\)\s*\}", ln)
            if m:
                current["options"].append((m.group(1), None))
                continue
            m = re.fullmatch(r"::\s*(.*?)\s*->\s*goto\s+([A-Za-z_][A-Za-z0-9_]*)", ln)
            if m:
                current["options"].append((m.group(1), m.group(2)))
                continue
            raise ValueError(f"cannot parse never-claim line {ln!r}")
        index = {lab: i for i, st in enumerate(states) for lab in st["labels"]}
        accept_all = len(states)
        self._accepting = [any(lab.startswith("accept") for lab in st["labels"]) for st in states]
        self._accepting.append(True)
        self._options: list[list] = []
        for st in states:
            opts = []
            if st["skip"]:
                opts.append((lambda letter: True, accept_all))
            for guard, target in st["options"]:
                opts.append(
                    (_compile_guard(guard), accept_all if target is None else index[target])
                )
            self._options.append(opts)
        self._options.append([(lambda letter: True, accept_all)])
        self.initial = (0,)
        self.num_states = len(states)  # SPIN's own states (accept_all counted if labelled)

    def successors(self, state: int, letter: frozenset[str]) -> tuple[Edge, ...]:
        marks = frozenset({0}) if self._accepting[state] else frozenset()
        return tuple(sorted({Edge(t, marks) for guard, t in self._options[state] if guard(letter)}))
