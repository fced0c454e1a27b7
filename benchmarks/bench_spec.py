"""Specification-layer benchmark: LTL\\X translation time and automaton size versus `spin -f`.

Run: ``.venv/bin/python benchmarks/bench_spec.py [--spin-timeout S] [--max-k K]
[--process-repeats N]``.

1. Every benchmark formula of ``tests/spec/data`` (Dwyer et al., Etessami–Holzmann,
   Somenzi–Bloem, Menghi et al.): our time to parse, simplify, translate and fully explore the
   TGBA over all letters (with empty-language states removed), its number of states, the
   deterministic automaton's states, and SPIN 6's ``spin -f`` time and never-claim states,
   measured in the same run.
2. The surveillance family ``G !o & GF p1 & ... & GF pk`` for k = 1..8 (SPIN is given
   ``--spin-timeout`` seconds; once it times out, larger k are not attempted).

Two kinds of time, both printed as wall and CPU:
* in-process (ours only: SPIN has no library): parse + translate + explore in this process,
  best of 5 with cold caches; this is what the targets are about (the translator inside the
  pipeline);
* whole processes, the like-for-like comparison and the basis of every ratio ours / SPIN:
  ``python -m barrierplan ltl translate FORMULA`` (the same parse + translate + explore, plus
  the interpreter's start-up, imports and printing the HOA) against ``spin -f FORMULA``, each
  a child process started by this one; wall from start to reaped, CPU the child's user +
  system time (``RUSAGE_CHILDREN`` deltas); median of ``--process-repeats`` (default 3) runs
  on both sides (a run that times out ends that side's repeats).

Targets (issue 3): every benchmark formula ≤ 50 ms; the family ≤ 20 ms for every k (both
in-process CPU time); automata no larger than SPIN's on ≥ 95 % of the benchmark formulas.
Exits 0 (a benchmark: a missed target is printed as MISSED, not an exit status).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import shutil
import statistics
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "spec"))

from ltl_spin import NeverClaim, to_spin  # noqa: E402
from timing import print_load, run_process  # noqa: E402

from barrierplan.ltl import determinize, explore, parse, prune, translate  # noqa: E402
from barrierplan.ltl import simplify as simplify_module  # noqa: E402, F401
from barrierplan.ltl.simplify import _simp, implies  # noqa: E402

DATA = HERE.parent / "tests" / "spec" / "data"
SETS = ("dwyer", "etessami_holzmann", "somenzi_bloem", "menghi_robotic")


def load(name):
    lines = (DATA / f"{name}.ltl").read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")]


def ours(text: str, repeats: int = 5):
    """Best-of-``repeats`` CPU and wall time (s) of parse + translate + full exploration in this
    process, with cold caches (timeit's convention: the machine is shared, the minimum is the
    least noisy). Returns (CPU, wall, explored automaton)."""
    cpus, walls = [], []
    ex = None
    for _ in range(repeats):
        _simp.cache_clear()
        implies.cache_clear()
        t0, c0 = time.perf_counter(), time.process_time()
        f = parse(text)
        ex = prune(explore(translate(f)))
        cpus.append(time.process_time() - c0)
        walls.append(time.perf_counter() - t0)
    return min(cpus), min(walls), ex


def ours_det(text: str, repeats: int = 5):
    """Best-of-``repeats`` CPU time (s) of ``determinize`` over all letters, cold caches."""
    times = []
    d = None
    for _ in range(repeats):
        _simp.cache_clear()
        implies.cache_clear()
        t0 = time.process_time()
        d = determinize(parse(text))
        times.append(time.process_time() - t0)
    return min(times), d


#: The whole-process command for our translator (the CLI's `ltl translate`, HOA output).
OURS_CMD = [sys.executable, "-m", "barrierplan", "ltl", "translate"]


def _median_process(cmd, repeats: int, timeout: float | None):
    """Median (wall, CPU) s of ``repeats`` runs of ``cmd``; None on a timeout. Also the last stdout."""
    walls, cpus, out = [], [], ""
    for _ in range(repeats):
        proc, wall, cpu = run_process(cmd, timeout=timeout, env=os.environ.copy())
        if proc is None:
            return None, None, ""
        if proc.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)!r} exited {proc.returncode}: {proc.stderr[-500:]}")
        walls.append(wall)
        cpus.append(cpu)
        out = proc.stdout
    return statistics.median(walls), statistics.median(cpus), out


def ours_process(text: str, repeats: int):
    """Whole-process (wall, CPU, HOA states) of ``python -m barrierplan ltl translate TEXT``."""
    wall, cpu, out = _median_process(OURS_CMD + [text], repeats, None)
    m = re.search(r"^States: (\d+)", out, re.M)
    return wall, cpu, int(m.group(1)) if m else None


def spin(text: str, timeout: float, repeats: int = 1):
    """Whole-process (CPU, wall, never-claim states) of ``spin -f``; (None, None, None) on a timeout."""
    f = parse(text)
    wall, cpu, out = _median_process(["spin", "-f", to_spin(f)], repeats, timeout)
    if wall is None:
        return None, None, None
    return cpu, wall, NeverClaim(out, sorted(f.props)).num_states


def _ms(x, spec=".1f"):
    return "–" if x is None else f"{x * 1e3:{spec}}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spin-timeout", type=float, default=20.0)
    ap.add_argument(
        "--set-timeout", type=float, default=5.0, help="SPIN timeout for the benchmark sets"
    )
    ap.add_argument("--max-k", type=int, default=8)
    ap.add_argument("--process-repeats", type=int, default=3,
                    help="whole-process runs per formula on each side, median (default 3)")
    args = ap.parse_args()
    print_load("before")
    have_spin = shutil.which("spin") is not None
    if not have_spin:
        print("spin is not installed (apt-get install spin); SPIN columns will be empty")
    reps = args.process_repeats
    floor_w, floor_c, _ = ours_process("p", reps)
    line = (f"process start-up floor (formula `p`, median of {reps}): ours `python -m barrierplan "
            f"ltl translate` {floor_w * 1e3:.0f} ms wall, {floor_c * 1e3:.0f} ms CPU")
    if have_spin:
        sc, sw, _ = spin("p", args.set_timeout, reps)
        line += f"; `spin -f` {_ms(sw)} ms wall, {_ms(sc)} ms CPU"
    print(line)
    print("ratios ours / SPIN: whole processes on both sides (CPU time, and wall where "
          "labelled); 'ours CPU/wall ms' columns: in-process, best of 5, cold caches\n")

    print("## 1. Benchmark formulas: ours (TGBA, explored) vs `spin -f`\n")
    print(
        "| set | # | formula | ours CPU ms | ours wall ms | ours states | det. states (acc) "
        "| ours process CPU ms | ours process wall ms | spin CPU ms | spin wall ms "
        "| spin states | time ratio |"
    )
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    rows = []
    mismatch = []
    for name in SETS:
        for i, text in enumerate(load(name)):
            t, tw, ex = ours(text)
            td, d = ours_det(text)
            pw, pc, ps = ours_process(text, reps)
            if ps != ex.num_states:
                mismatch.append(f"{name} {i}: CLI printed {ps} states, in-process {ex.num_states}")
            st, sw, ss = spin(text, args.set_timeout, reps) if have_spin else (None, None, None)
            acc = (
                "GBA"
                if d.acceptance.kind.name.startswith("GEN")
                else f"parity {d.acceptance.count}"
            )
            ratio = f"{pc / st:.3f}" if st else "–"
            shown = (text if len(text) <= 48 else text[:45] + "...").replace("|", "\\|")
            print(
                f"| {name} | {i} | `{shown}` | {t * 1e3:.2f} | {tw * 1e3:.2f} | {ex.num_states} "
                f"| {d.num_states} ({acc}) | {pc * 1e3:.0f} | {pw * 1e3:.0f} | "
                + (f"{st * 1e3:.1f} | {sw * 1e3:.1f} | {ss} | {ratio} |" if st is not None
                   else "timeout | – | – | – |")
            )
            rows.append((name, text, t, ex.num_states, td, d.num_states, st, ss, tw, pc, pw, sw))
    times = [r[2] for r in rows]
    compared = [r for r in rows if r[7] is not None]
    not_larger = sum(1 for r in compared if r[3] <= r[7])
    smaller = sum(1 for r in compared if r[3] < r[7])
    total_ours = sum(r[3] for r in compared)
    total_spin = sum(r[7] for r in compared)
    ratios = [r[9] / r[6] for r in compared if r[6] > 0]
    ratios_wall = [r[10] / r[11] for r in compared if r[11] > 0]
    ratios_old = [r[2] / r[6] for r in compared if r[6] > 0]
    print()
    print(
        f"formulas: {len(rows)}; max translation time {max(times) * 1e3:.2f} ms "
        f"(target ≤ 50 ms: {'met' if max(times) <= 0.05 else 'MISSED'}); "
        f"median {statistics.median(times) * 1e3:.2f} ms; max determinization "
        f"{max(r[4] for r in rows) * 1e3:.1f} ms"
    )
    print(
        f"  (in-process CPU time, best of 5; wall: max {max(r[8] for r in rows) * 1e3:.2f} ms, "
        f"median {statistics.median(r[8] for r in rows) * 1e3:.2f} ms; whole process "
        f"`ltl translate`: CPU max {max(r[9] for r in rows) * 1e3:.0f} ms, median "
        f"{statistics.median(r[9] for r in rows) * 1e3:.0f} ms, wall max "
        f"{max(r[10] for r in rows) * 1e3:.0f} ms, median "
        f"{statistics.median(r[10] for r in rows) * 1e3:.0f} ms)"
    )
    print(
        f"SPIN finished {len(compared)}/{len(rows)} within {args.set_timeout:g} s; on those, ours has "
        f"≤ states on {not_larger}/{len(compared)} ({100 * not_larger / max(1, len(compared)):.0f} %, "
        f"target ≥ 95 %), strictly fewer on {smaller}; total states ours {total_ours} vs SPIN {total_spin}"
    )
    if ratios:
        print(
            f"time ratio ours/SPIN: median {statistics.median(ratios):.3f}, max {max(ratios):.3f} "
            f"(whole processes, CPU; min {min(ratios):.3f})"
        )
        print(
            f"  whole processes, wall: median {statistics.median(ratios_wall):.3f}, "
            f"max {max(ratios_wall):.3f}, min {min(ratios_wall):.3f}; ours faster on "
            f"{sum(r < 1 for r in ratios)}/{len(ratios)} by CPU, {sum(r < 1 for r in ratios_wall)}"
            f"/{len(ratios_wall)} by wall"
        )
        print(
            f"  for reference only, not like for like (the earlier basis): ours in-process CPU / "
            f"SPIN whole-process CPU: median {statistics.median(ratios_old):.3f}, "
            f"max {max(ratios_old):.3f}"
        )
    for m in mismatch:
        print(f"NOTE: {m}")

    print("\n## 2. `G !o & GF p1 & ... & GF pk`\n")
    print("| k | ours CPU ms | ours wall ms | ours states | det. states | ours process CPU / wall ms "
          "| spin CPU | spin wall | spin states | time ratio |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    spin_dead = None
    worst = 0.0
    for k in range(1, args.max_k + 1):
        text = "G !o & " + " & ".join(f"GF p{i}" for i in range(1, k + 1))
        t, tw, ex = ours(text)
        td, d = ours_det(text)
        pw, pc, _ = ours_process(text, reps)
        worst = max(worst, t, td)
        if spin_dead is None and have_spin:
            st, sw, ss = spin(text, args.spin_timeout, reps)
            if st is None:
                spin_dead = k
        else:
            st, sw, ss = None, None, None
        if st is not None:
            cell = (f"{st * 1e3:.1f} ms | {sw * 1e3:.1f} ms | {ss} | "
                    + (f"{pc / st:.5f}" if st > 0 else "–"))
        elif spin_dead == k:
            cell = f"timeout (> {args.spin_timeout:g} s) | – | – | –"
        else:
            cell = f"not run (timed out at k = {spin_dead}) | – | – | –"
        print(
            f"| {k} | {t * 1e3:.2f} (det. {td * 1e3:.2f}) | {tw * 1e3:.2f} | {ex.num_states} "
            f"| {d.num_states} | {pc * 1e3:.0f} / {pw * 1e3:.0f} | {cell} |"
        )
    print(
        f"\nworst family time {worst * 1e3:.2f} ms (target ≤ 20 ms: {'met' if worst <= 0.02 else 'MISSED'})"
    )
    print_load("after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
