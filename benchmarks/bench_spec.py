"""Specification-layer benchmark: LTL\\X → automata, both modes, against `spin -f`.

Run: ``.venv/bin/python benchmarks/bench_spec.py [--timeout S] [--max-n N] [--repeats R]``
(a few minutes on the shared 2-core machine).

Formulas: every benchmark formula of ``tests/ltl/data`` (Dwyer et al., Etessami–Holzmann,
Somenzi–Bloem, Menghi et al., BEEM = Spot's p-patterns, Liberouter = hkrss-patterns, Lily;
the X-free ones) and the X-free genltl families (Spot's ``genltl``: and-f, and-fg, and-gf,
or-fg, or-g, or-gf, ccj-alpha, gf-equiv, gf-implies, gh-q, gh-r, go-theta, u-left, u-right,
r-left, r-right), generated here for n = 1..``--max-n`` (default 5).

For each formula, both modes:

* TGBA (``ltl translate``: symbolic tableau, empty states pruned, simulation-reduced) and
  deterministic (``ltl translate --deterministic``, i.e. ``determinize`` over all letters);
* in-process CPU (parse + translate [+ determinize], cold caches, best of ``--repeats``):
  the translator as the pipeline uses it; target ≤ 1 s in both modes;
* whole-process CPU of ``python -m barrierplan ltl translate [--deterministic] FORMULA``
  and of ``spin -f FORMULA`` (``RUSAGE_CHILDREN``; start-up included on both sides): the
  like-for-like comparison; the totals ours vs SPIN are printed over the formulas SPIN
  finished;
* states: our TGBA against SPIN's never claim (target: never larger), our deterministic
  automaton (acceptance in brackets: GBA k, parity k, Streett k, Rabin k or EL k for
  another Emerson–Lei condition over k marks).

``--games`` adds the synthesis side of an Emerson–Lei automaton: for gh-r n = 1..5 on a
gridworld (Safra's side for n ≤ 3 only), the product game built from our deterministic automaton (one Streett state,
played as its Zielonka tree's parity automaton) against the game built from Safra's parity
automaton for the same mission: automaton states, game vertices and CPU of determinize +
build + solve (best of ``--repeats``; compare the two as a ratio, same run).

A child that exceeds ``--timeout`` seconds is a FAIL (ours) or a "timeout" (SPIN). Exits 0:
a benchmark prints misses as FAIL, it does not fail.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import shutil
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "ltl"))

from ltl_spin import NeverClaim, to_spin  # noqa: E402
from timing import print_load, run_process  # noqa: E402

from barrierplan.ltl import determinize, parse, prune, translate  # noqa: E402
from barrierplan.ltl.automata import ExplicitAutomaton, explore, explore_symbolic  # noqa: E402
from barrierplan.ltl.bdd import MANAGER  # noqa: E402
from barrierplan.ltl.hoa import acceptance_name  # noqa: E402
from barrierplan.ltl.simplify import _simp, implies  # noqa: E402
from barrierplan.ltl.simulation import reduce_by_simulation  # noqa: E402

DATA = HERE.parent / "tests" / "ltl" / "data"
SETS = ("dwyer", "etessami_holzmann", "somenzi_bloem", "menghi_robotic", "beem", "liberouter",
        "lily")
OURS = [sys.executable, "-m", "barrierplan", "ltl", "translate"]
TARGET_CPU = 1.0


def load(name):
    lines = (DATA / f"{name}.ltl").read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")]


def _chain(names, op):
    """``n1 op (n2 op (... op nk))`` (right-nested)."""
    out = names[-1]
    for x in reversed(names[:-1]):
        out = f"({x} {op} {out})"
    return out


def _left(names, op):
    out = names[0]
    for x in names[1:]:
        out = f"({out} {op} {x})"
    return out


def _nested_f(names):
    out = names[-1]
    for x in reversed(names[:-1]):
        out = f"{x} & F({out})"
    return f"F({out})"


def genltl(n: int) -> list[tuple[str, str]]:
    """The X-free genltl families at size ``n``: (family, formula) pairs."""
    p = [f"p{i}" for i in range(1, n + 1)]
    q = [f"q{i}" for i in range(1, n + 1)]
    p1 = [f"p{i}" for i in range(1, n + 2)]
    gfa = " & ".join(f"GF a{i}" for i in range(1, n + 1))
    return [
        ("and-f", " & ".join(f"F {x}" for x in p)),
        ("and-fg", " & ".join(f"FG {x}" for x in p)),
        ("and-gf", " & ".join(f"GF {x}" for x in p)),
        ("or-fg", " | ".join(f"FG {x}" for x in p)),
        ("or-g", " | ".join(f"G {x}" for x in p)),
        ("or-gf", " | ".join(f"GF {x}" for x in p)),
        ("ccj-alpha", f"{_nested_f(p)} & {_nested_f(q)}"),
        ("gf-equiv", f"({gfa}) <-> GF z"),
        ("gf-implies", f"({gfa}) -> GF z"),
        ("gh-q", " & ".join(f"(F {a} | G {b})" for a, b in zip(p1, p1[1:], strict=False))),
        ("gh-r", " & ".join(f"(GF {a} | FG {b})" for a, b in zip(p1, p1[1:], strict=False))),
        ("go-theta", f"!(({' & '.join(f'GF {x}' for x in p)}) -> G(q -> F r))"),
        ("u-left", _left(p1, "U")),
        ("u-right", _chain(p1, "U")),
        ("r-left", _left(p1, "R")),
        ("r-right", _chain(p1, "R")),
    ]


def _cold():
    _simp.cache_clear()
    implies.cache_clear()
    MANAGER.clear_caches()


def in_process(text: str, deterministic: bool, repeats: int):
    """Best-of-``repeats`` CPU s of parse + translate (+ determinize), and the automaton."""
    best, aut = None, None
    for _ in range(repeats):
        _cold()
        c0 = time.process_time()
        f = parse(text)
        if deterministic:
            aut = determinize(f)
        else:
            aut = reduce_by_simulation(prune(explore_symbolic(translate(f))))
        cpu = time.process_time() - c0
        best = cpu if best is None else min(best, cpu)
    return best, aut


def process(cmd, timeout):
    """Whole-process (CPU s, stdout) of ``cmd``; (None, "") on a timeout."""
    proc, _wall, cpu = run_process(cmd, timeout=timeout)
    if proc is None:
        return None, ""
    if proc.returncode != 0:
        return None, proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ""
    return cpu, proc.stdout


def _states(hoa: str):
    m = re.search(r"^States: (\d+)", hoa, re.M)
    return int(m.group(1)) if m else None


def _acc(aut) -> str:
    k = aut.acceptance
    if k.kind.name == "EMERSON_LEI":
        return acceptance_name(aut) or f"EL {k.count}"
    return ("GBA" if k.kind.name.startswith("GEN") else "parity") + f" {k.count}"


def run_formula(kind: str, text: str, args, have_spin: bool) -> dict:
    row = {"kind": kind, "text": text}
    for det in (False, True):
        key = "det" if det else "tgba"
        cmd = OURS + (["--deterministic"] if det else []) + [text]
        pcpu, out = process(cmd, args.timeout)
        row[f"{key}_proc"] = pcpu
        if pcpu is None:  # too slow (or refused) as a whole process: not repeated in-process
            row[f"{key}_cpu"], row[f"{key}_states"], row[f"{key}_acc"] = None, None, out[:60]
            continue
        cpu, aut = in_process(text, det, args.repeats)
        row[f"{key}_cpu"], row[f"{key}_states"] = cpu, aut.num_states
        row[f"{key}_acc"] = _acc(aut)
        if _states(out) != aut.num_states:
            row["note"] = f"CLI printed {_states(out)} states, in-process {aut.num_states}"
    row["spin_proc"] = row["spin_states"] = None
    if have_spin:
        f = parse(text)
        scpu, out = process(["spin", "-f", to_spin(f)], args.timeout)
        if scpu is not None:
            row["spin_proc"] = scpu
            row["spin_states"] = NeverClaim(out, sorted(f.props)).num_states
    ok_time = all(row[k] is not None and row[k] <= TARGET_CPU for k in ("tgba_cpu", "det_cpu"))
    ok_size = row["spin_states"] is None or (
        row["tgba_states"] is not None and row["tgba_states"] <= row["spin_states"]
    )
    row["pass"] = ok_time and ok_size
    return row


def _ms(x):
    return "–" if x is None else f"{x * 1e3:.0f}"


def _print_row(r):
    shown = (r["text"] if len(r["text"]) <= 46 else r["text"][:43] + "...").replace("|", "\\|")
    print(
        f"| {r['kind']} | `{shown}` | {_ms(r['tgba_cpu'])} | {r['tgba_states'] or '–'} "
        f"| {_ms(r['det_cpu'])} | {r['det_states'] or '–'} ({r['det_acc']}) "
        f"| {_ms(r['tgba_proc'])} / {_ms(r['det_proc'])} | {_ms(r['spin_proc'])} "
        f"| {r['spin_states'] if r['spin_states'] is not None else '–'} "
        f"| {'PASS' if r['pass'] else 'FAIL'} |",
        flush=True,
    )


def _grid(width: int, props):
    """A width × width gridworld: moves N/E/S/W (walls clamp), and a "slip" input that may
    also stay put (non-deterministic); each cell shows a seeded random subset of ``props``
    (each with probability 0.4), a third of them one of two such sets (non-deterministic
    labels)."""
    import random

    from barrierplan.discrete import TransitionSystem

    cells = [(r, c) for r in range(width) for c in range(width)]
    name = {rc: f"c{rc[0]}_{rc[1]}" for rc in cells}
    moves = {"N": (-1, 0), "E": (0, 1), "S": (1, 0), "W": (0, -1)}
    trans = []
    for r, c in cells:
        for u, (dr, dc) in moves.items():
            t = (min(max(r + dr, 0), width - 1), min(max(c + dc, 0), width - 1))
            trans.append((name[(r, c)], u, name[t]))
            trans.append((name[(r, c)], "slip" + u, name[t]))
            trans.append((name[(r, c)], "slip" + u, name[(r, c)]))
    rng = random.Random(width * 100 + len(props))

    def some():
        return [p for p in props if rng.random() < 0.4]

    labels = {name[rc]: [some(), some()] if rng.random() < 1 / 3 else [some()] for rc in cells}
    inputs = list(moves) + ["slip" + u for u in moves]
    return TransitionSystem.from_edges([name[rc] for rc in cells], [name[(width // 2, width // 2)]],
                                       inputs, trans, labels)


def _safra_automaton(f, letters):
    """Safra–Piterman's parity automaton for ``f`` over ``letters`` (what determinize built
    for gh-r before the Emerson–Lei product)."""
    from barrierplan.ltl.determinize import _degeneralize, _safra, minimize

    tgba = translate(f)
    alphabet = tuple(dict.fromkeys(frozenset(x) & frozenset(tgba.aps) for x in letters))
    ex = reduce_by_simulation(prune(explore(tgba, alphabet)))
    succ, init, order = _degeneralize(ex)
    dpa = _safra(succ, init, alphabet, len(order), 200_000)
    return minimize(ExplicitAutomaton(tgba.aps, dpa.initial, dpa.acceptance, dpa.edges, alphabet, dpa.names))


def games(args) -> None:
    """The ``--games`` table (see the module docstring)."""
    from barrierplan.discrete import build_game, solve

    print("\n| gh-r n | automaton | aut. states | game automaton states | game vertices "
          "| CPU ms (det. + build + solve) | winning |")
    print("|---|---|---:|---:|---:|---:|---|")
    ours = ("ours", lambda f, lt: determinize(f, letters=lt))
    for n in range(1, 6):
        props = [f"p{i}" for i in range(1, n + 2)]
        text = dict(genltl(n))["gh-r"]
        ts = _grid(8, props)
        letters = sorted({L for h in ts.labels for L in h}, key=sorted)
        # Safra's automaton for n ≥ 4 takes longer than the rest of the benchmark
        for label, make in (ours, ("Safra", _safra_automaton)) if n <= 3 else (ours,):
            best = None
            for _ in range(args.repeats):
                _cold()
                c0 = time.process_time()
                f = parse(text)
                aut = make(f, letters)
                game = build_game(ts, aut)
                sol = solve(game)
                cpu = time.process_time() - c0
                best = cpu if best is None else min(best, cpu)
            print(f"| {n} | {label} ({_acc(aut)}) | {aut.num_states} | {game.n_aut} | {game.n_vertices} "
                  f"| {best * 1e3:.0f} | {bool(sol.winning_initial.all())} |", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=10.0, help="per child process, s")
    ap.add_argument("--max-n", type=int, default=5, help="largest genltl family size")
    ap.add_argument("--repeats", type=int, default=2, help="in-process runs, best kept")
    ap.add_argument("--games", action="store_true", help="also the Emerson–Lei vs Safra game table")
    ap.add_argument("--games-only", action="store_true", help="only the game table")
    args = ap.parse_args()
    print_load("before")
    if args.games_only:
        games(args)
        print_load("after")
        return 0
    have_spin = shutil.which("spin") is not None
    if not have_spin:
        print("spin is not installed (apt-get install spin): SPIN columns stay empty")
    formulas = [(name, t) for name in SETS for t in load(name)]
    formulas += [(f"{fam} n={n}", t) for n in range(1, args.max_n + 1) for fam, t in genltl(n)]
    print(f"{len(formulas)} formulas; CPU times in ms; targets: in-process CPU ≤ "
          f"{TARGET_CPU * 1e3:.0f} ms in both modes, TGBA states ≤ SPIN's\n")
    print("| set | formula | TGBA CPU | TGBA states | det. CPU | det. states (acc) "
          "| ours process CPU TGBA / det. | spin process CPU | spin states | target |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---|")
    rows = []
    for kind, text in formulas:
        r = run_formula(kind, text, args, have_spin)
        rows.append(r)
        _print_row(r)
    both = [r for r in rows if r["spin_proc"] is not None and r["tgba_proc"] is not None]
    print()
    print(f"PASS {sum(r['pass'] for r in rows)}/{len(rows)}; "
          f"TGBA CPU ≤ 1 s: {sum(r['tgba_cpu'] is not None and r['tgba_cpu'] <= 1 for r in rows)}"
          f"/{len(rows)}, det. CPU ≤ 1 s: "
          f"{sum(r['det_cpu'] is not None and r['det_cpu'] <= 1 for r in rows)}/{len(rows)}")
    larger = [r for r in rows if r["spin_states"] is not None and r["tgba_states"] is not None
              and r["tgba_states"] > r["spin_states"]]
    print(f"TGBA larger than SPIN's never claim: {len(larger)} "
          + "".join(f"\n  {r['kind']}: {r['text']} ({r['tgba_states']} vs {r['spin_states']})"
                    for r in larger))
    if both:
        ours_t = sum(r["tgba_proc"] for r in both)
        spin_t = sum(r["spin_proc"] for r in both)
        print(f"totals over the {len(both)} formulas SPIN finished (whole processes, CPU): ours "
              f"`ltl translate` {ours_t:.2f} s vs `spin -f` {spin_t:.2f} s (ratio "
              f"{ours_t / max(spin_t, 1e-9):.2f}); states ours {sum(r['tgba_states'] for r in both)}"
              f" vs SPIN {sum(r['spin_states'] for r in both)}")
    timeouts = [r for r in rows if r["spin_proc"] is None] if have_spin else []
    if timeouts:
        print(f"SPIN gave no claim (timeout after {args.timeout:g} s, or an error) on "
              f"{len(timeouts)}: "
              + ", ".join(r["kind"] for r in timeouts))
    for r in rows:
        if r.get("note"):
            print(f"NOTE {r['kind']}: {r['note']}")
        if not r["pass"]:
            print(f"FAIL {r['kind']}: {r['text']} (TGBA {_ms(r['tgba_cpu'])} ms, "
                  f"det. {_ms(r['det_cpu'])} ms {r['det_acc']})")
    if args.games:
        games(args)
    print_load("after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
