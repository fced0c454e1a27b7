"""Specification-layer benchmark: LTL\\X translation time and automaton size versus `spin -f`.

Run: ``.venv/bin/python benchmarks/bench_spec.py [--spin-timeout S] [--max-k K]``.

1. Every benchmark formula of ``tests/spec/data`` (Dwyer et al., Etessami–Holzmann,
   Somenzi–Bloem, Menghi et al.): our time to parse, simplify, translate and fully explore the
   TGBA over all letters (with empty-language states removed), its number of states, the
   deterministic automaton's states, and SPIN 6's ``spin -f`` time and never-claim states,
   measured in the same run. Ratios are ours / SPIN.
2. The surveillance family ``G !o & GF p1 & ... & GF pk`` for k = 1..8 (SPIN is given
   ``--spin-timeout`` seconds; once it times out, larger k are not attempted).

Targets (issue 3): every benchmark formula ≤ 50 ms; the family ≤ 20 ms for every k;
automata no larger than SPIN's on ≥ 95 % of the benchmark formulas. Our times are best of
5 with cold caches; SPIN's are one run (it is 100–10,000× slower, so noise does not matter).
"""

from __future__ import annotations

import argparse
import pathlib
import resource
import shutil
import statistics
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "spec"))

from ltl_spin import NeverClaim, to_spin  # noqa: E402

from barrierplan.spec import determinize, explore, parse, prune, translate  # noqa: E402
from barrierplan.spec import simplify as simplify_module  # noqa: E402, F401
from barrierplan.spec.simplify import _simp, implies  # noqa: E402

DATA = HERE.parent / "tests" / "spec" / "data"
SETS = ("dwyer", "etessami_holzmann", "somenzi_bloem", "menghi_robotic")


def load(name):
    lines = (DATA / f"{name}.ltl").read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")]


def ours(text: str, repeats: int = 5):
    """Best-of-``repeats`` wall time (s) of parse + translate + full exploration, with cold
    caches (timeit's convention: the machine is shared, the minimum is the least noisy)."""
    times = []
    ex = None
    for _ in range(repeats):
        _simp.cache_clear()
        implies.cache_clear()
        t0 = time.process_time()
        f = parse(text)
        ex = prune(explore(translate(f)))
        times.append(time.process_time() - t0)
    return min(times), ex


def ours_det(text: str, repeats: int = 5):
    """Best-of-``repeats`` wall time (s) of ``determinize`` over all letters, cold caches."""
    times = []
    d = None
    for _ in range(repeats):
        _simp.cache_clear()
        implies.cache_clear()
        t0 = time.process_time()
        d = determinize(parse(text))
        times.append(time.process_time() - t0)
    return min(times), d


def spin(text: str, timeout: float):
    f = parse(text)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        out = subprocess.run(
            ["spin", "-f", to_spin(f)], capture_output=True, text=True, timeout=timeout, check=False
        )
    except subprocess.TimeoutExpired:
        return None, None
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    dt = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dt, NeverClaim(out.stdout, sorted(f.props)).num_states


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spin-timeout", type=float, default=20.0)
    ap.add_argument(
        "--set-timeout", type=float, default=5.0, help="SPIN timeout for the benchmark sets"
    )
    ap.add_argument("--max-k", type=int, default=8)
    args = ap.parse_args()
    if shutil.which("spin") is None:
        print("spin is not installed (apt-get install spin); SPIN columns will be empty")

    print("## 1. Benchmark formulas: ours (TGBA, explored) vs `spin -f`\n")
    print(
        "| set | # | formula | ours CPU ms | ours states | det. states (acc) | spin CPU ms | spin states | time ratio |"
    )
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    rows = []
    for name in SETS:
        for i, text in enumerate(load(name)):
            t, ex = ours(text)
            td, d = ours_det(text)
            st, ss = spin(text, args.set_timeout) if shutil.which("spin") else (None, None)
            acc = (
                "GBA"
                if d.acceptance.kind.name.startswith("GEN")
                else f"parity {d.acceptance.count}"
            )
            ratio = f"{t / st:.3f}" if st else "–"
            shown = (text if len(text) <= 48 else text[:45] + "...").replace("|", "\\|")
            print(
                f"| {name} | {i} | `{shown}` | {t * 1e3:.2f} | {ex.num_states} | {d.num_states} ({acc}) | "
                + (f"{st * 1e3:.1f} | {ss} | {ratio} |" if st is not None else "timeout | – | – |")
            )
            rows.append((name, text, t, ex.num_states, td, d.num_states, st, ss))
    times = [r[2] for r in rows]
    compared = [r for r in rows if r[7] is not None]
    not_larger = sum(1 for r in compared if r[3] <= r[7])
    smaller = sum(1 for r in compared if r[3] < r[7])
    total_ours = sum(r[3] for r in compared)
    total_spin = sum(r[7] for r in compared)
    ratios = [r[2] / r[6] for r in compared if r[6] > 0]
    print()
    print(
        f"formulas: {len(rows)}; max translation time {max(times) * 1e3:.2f} ms "
        f"(target ≤ 50 ms: {'met' if max(times) <= 0.05 else 'MISSED'}); "
        f"median {statistics.median(times) * 1e3:.2f} ms; max determinization "
        f"{max(r[4] for r in rows) * 1e3:.1f} ms"
    )
    print(
        f"SPIN finished {len(compared)}/{len(rows)} within {args.set_timeout:g} s; on those, ours has "
        f"≤ states on {not_larger}/{len(compared)} ({100 * not_larger / max(1, len(compared)):.0f} %, "
        f"target ≥ 95 %), strictly fewer on {smaller}; total states ours {total_ours} vs SPIN {total_spin}"
    )
    if ratios:
        print(
            f"time ratio ours/SPIN: median {statistics.median(ratios):.3f}, max {max(ratios):.3f}"
        )

    print("\n## 2. `G !o & GF p1 & ... & GF pk`\n")
    print("| k | ours CPU ms | ours states | det. states | spin CPU | spin states | time ratio |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    spin_dead = None
    worst = 0.0
    for k in range(1, args.max_k + 1):
        text = "G !o & " + " & ".join(f"GF p{i}" for i in range(1, k + 1))
        t, ex = ours(text)
        td, d = ours_det(text)
        worst = max(worst, t, td)
        if spin_dead is None and shutil.which("spin"):
            st, ss = spin(text, args.spin_timeout)
            if st is None:
                spin_dead = k
        else:
            st, ss = None, None
        if st is not None:
            cell = f"{st * 1e3:.1f} ms | {ss} | " + (f"{t / st:.5f}" if st > 0 else "–")
        elif spin_dead == k:
            cell = f"timeout (> {args.spin_timeout:g} s) | – | –"
        else:
            cell = f"not run (timed out at k = {spin_dead}) | – | –"
        print(
            f"| {k} | {t * 1e3:.2f} (det. {td * 1e3:.2f}) | {ex.num_states} | {d.num_states} | {cell} |"
        )
    print(
        f"\nworst family time {worst * 1e3:.2f} ms (target ≤ 20 ms: {'met' if worst <= 0.02 else 'MISSED'})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
