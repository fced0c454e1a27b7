"""Discrete synthesis benchmark: gridworld surveillance vs TuLiP/omega, scaling, 10^5-state abstraction.

Run: ``.venv/bin/python benchmarks/bench_discrete.py [--quick]``.

1. The surveillance mission ``G !obstacle & GF t1 & GF t2 & GF t3`` on an n x n gridworld
   (moves N/S/E/W/stay, box obstacles, targets in three corners). barrierplan's time is the
   whole ``synthesize`` call (determinization, product game, generalized Büchi fixpoint and
   policy extraction). The peer is TuLiP 1.4.0's omega GR(1) solver (BDDs, integer
   encoding of the same grid), run in the same run through a subprocess when
   ``/tmp/tulipenv`` (or ``$TULIP_PYTHON``) has TuLiP installed: ``python -m venv /tmp/tulipenv && /tmp/tulipenv/bin/pip install
   "setuptools>=65.5.1,<70" "wheel<0.44" && /tmp/tulipenv/bin/pip install --no-build-isolation
   tulip==1.4.0`` (omega's sdist needs ``pkg_resources``).
2. Time versus number of edges on growing gridworlds (a table; linear growth expected).
3. An abstraction-shaped system with about 10^5 states: states ξ_ij (tube from waypoint i to
   j, and ξ_ii holding at i), inputs μ_k, transitions ξ_ij →μ_k ξ_jk (paper, Section III-C),
   non-deterministic labels {L_i, L_j} on tubes crossing a region boundary, durations.

Targets (issue 4): 6,400 cells in <= 0.1 s; 10^5-state abstraction in <= 2 s.

Statistics: every timed figure is the median of ``--repeats`` (default 5) repetitions, on
both sides: each of ours builds a fresh system (untimed) and clears the formula caches, so no
repetition reuses what an earlier one computed; each of TuLiP's is a fresh process, of which
the solver call alone is timed (the same span as ours: spec in, verdict and strategy out).
Every row prints wall and CPU time; the load average is printed before and after.
Exits 0 (a benchmark: targets are printed, not enforced).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from timing import Clock, median_time, print_load  # noqa: E402

from barrierplan.discrete import TransitionSystem, synthesize, verify  # noqa: E402
from barrierplan.ltl.simplify import _simp, implies  # noqa: E402

MISSION = "G !obstacle & GF t1 & GF t2 & GF t3"
MOVES = {"stay": (0, 0), "n": (0, 1), "s": (0, -1), "e": (1, 0), "w": (-1, 0)}


def obstacle_boxes(n: int) -> list[tuple[int, int, int, int]]:
    """Box obstacles (x0, x1, y0, y1), inclusive, scaled with the grid (about 10 % of cells)."""
    f = n / 80
    boxes = [(10, 14, 10, 60), (30, 50, 30, 34), (60, 64, 5, 45), (25, 45, 55, 70)]
    return [(int(a * f), int(b * f), int(c * f), int(d * f)) for a, b, c, d in boxes]


def gridworld(n: int) -> TransitionSystem:
    """The n x n surveillance gridworld as a TransitionSystem (deterministic moves)."""
    S = n * n
    xs, ys = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    xs, ys = xs.ravel(), ys.ravel()
    post = []
    for dx, dy in MOVES.values():
        tx, ty = xs + dx, ys + dy
        ok = (tx >= 0) & (tx < n) & (ty >= 0) & (ty < n)
        src = np.flatnonzero(ok)
        post.append(sp.csr_array((np.ones(src.size, bool), (src, tx[ok] * n + ty[ok])), shape=(S, S)))
    obst = np.zeros(S, bool)
    for x0, x1, y0, y1 in obstacle_boxes(n):
        obst |= (xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)
    labels = [frozenset({frozenset()})] * S
    for s in np.flatnonzero(obst):
        labels[s] = frozenset({frozenset({"obstacle"})})
    for name, (x, y) in {"t1": (n - 1, n - 1), "t2": (n - 1, 0), "t3": (0, n - 1)}.items():
        labels[x * n + y] = frozenset({frozenset({name})})
    return TransitionSystem(
        states=tuple(f"c{x}_{y}" for x, y in zip(xs, ys, strict=True)),
        initial=(0,),
        inputs=tuple(MOVES),
        post=tuple(post),
        labels=tuple(labels),
    )


def abstraction(n_side: int, seed: int = 0) -> TransitionSystem:
    """An abstraction-shaped system (Section III-C) on an n_side x n_side waypoint lattice."""
    rng = np.random.default_rng(seed)
    W = n_side * n_side
    wx, wy = np.divmod(np.arange(W), n_side)
    # waypoint graph: 4-neighbour lattice plus some diagonals
    nbrs = [[] for _ in range(W)]
    for dx, dy in ((1, 0), (0, 1), (1, 1)):
        ok = (wx + dx < n_side) & (wy + dy < n_side)
        if (dx, dy) == (1, 1):
            ok &= rng.random(W) < 0.3
        for i in np.flatnonzero(ok):
            j = int((wx[i] + dx) * n_side + wy[i] + dy)
            nbrs[i].append(j)
            nbrs[j].append(int(i))
    # regions: obstacle blocks and three target corners
    region = np.full(W, "", dtype=object)
    f = n_side / 80
    for x0, x1, y0, y1 in obstacle_boxes(80):
        m = (wx >= x0 * f) & (wx <= x1 * f) & (wy >= y0 * f) & (wy <= y1 * f)
        region[m] = "obstacle"
    c = max(2, n_side // 6)
    region[(wx >= n_side - c) & (wy >= n_side - c)] = "t1"
    region[(wx >= n_side - c) & (wy < c)] = "t2"
    region[(wx < c) & (wy >= n_side - c)] = "t3"
    # states: (i, i) and (i, j) for every neighbour j (no waypoint inside an obstacle is kept)
    keep = region != "obstacle"
    pairs = [(i, i) for i in range(W) if keep[i]]
    pairs += [(i, j) for i in range(W) if keep[i] for j in nbrs[i] if keep[j]]
    index = {p: k for k, p in enumerate(pairs)}
    deg = max(len(v) for v in nbrs)
    # input μ_k = "go to the k-th neighbour of the current target waypoint", μ_stay = hold
    inputs = ["stay"] + [f"mu{k}" for k in range(deg)]
    rows = [[] for _ in inputs]
    cols = [[] for _ in inputs]
    dur = np.full((len(pairs), len(inputs)), np.nan)
    for k, (_, j) in enumerate(pairs):
        rows[0].append(k)
        cols[0].append(index[(j, j)])
        dur[k, 0] = 1.0
        for a, t in enumerate(nbrs[j]):
            if keep[t]:
                rows[a + 1].append(k)
                cols[a + 1].append(index[(j, t)])
                dur[k, a + 1] = float(np.hypot(wx[j] - wx[t], wy[j] - wy[t])) * 2.0
    S = len(pairs)
    post = tuple(
        sp.csr_array((np.ones(len(r), bool), (np.array(r, dtype=np.int64), np.array(c_, dtype=np.int64))), shape=(S, S))
        for r, c_ in zip(rows, cols, strict=True)
    )

    def lab(i):
        return frozenset({region[i]}) if region[i] else frozenset()

    labels = tuple(
        frozenset({lab(i)}) if i == j else frozenset({lab(i), lab(j)}) for i, j in pairs
    )
    start = index[(0, 0)]
    return TransitionSystem(
        states=tuple(f"x{i}_{j}" for i, j in pairs),
        initial=(start,),
        inputs=tuple(inputs),
        post=post,
        labels=labels,
        durations=dur,
    )


def timed(build, repeat: int):
    """Median wall and CPU s of ``synthesize(build(), MISSION)`` over ``repeat`` repetitions,
    each on a freshly built system (untimed) with the formula caches cleared."""

    def fresh():
        ts = build()
        _simp.cache_clear()
        implies.cache_clear()
        return (ts,)

    return median_time(lambda ts: synthesize(ts, MISSION), repeat, setup=fresh)


TULIP_SCRIPT = textwrap.dedent(
    """
    import sys, time
    from tulip import spec, synth
    n = int(sys.argv[1]); boxes = eval(sys.argv[2]); with_strategy = sys.argv[3] == "1"
    m = n - 1
    sys_vars = {"x": (0, m), "y": (0, m)}
    move = ("((x' = x) & (y' = y)) | ((x' = x + 1) & (y' = y)) | ((x' = x - 1) & (y' = y)) | "
            "((x' = x) & (y' = y + 1)) | ((x' = x) & (y' = y - 1))")
    bounds = f"(x' >= 0) & (x' <= {m}) & (y' >= 0) & (y' <= {m})"
    safe = [move, bounds] + [f"!((x' >= {a}) & (x' <= {b}) & (y' >= {c}) & (y' <= {d}))" for a, b, c, d in boxes]
    prog = [f"(x = {m}) & (y = {m})", f"(x = {m}) & (y = 0)", f"(x = 0) & (y = {m})"]
    s = spec.GRSpec(sys_vars=sys_vars, sys_init={"(x = 0) & (y = 0)"}, sys_safety=set(safe),
                    sys_prog=set(prog))
    s.moore = True; s.qinit = r"\\E \\A"
    t, c = time.perf_counter(), time.process_time()
    if with_strategy:
        ok = synth.synthesize(s, solver="omega") is not None
    else:
        ok = synth.is_realizable(s, solver="omega")
    print(ok, time.perf_counter() - t, time.process_time() - c)
    """
)


def tulip_python() -> str | None:
    for p in (os.environ.get("TULIP_PYTHON"), "/tmp/tulipenv/bin/python"):
        if p and os.path.exists(p):
            r = subprocess.run([p, "-c", "import tulip, omega"], capture_output=True)
            if r.returncode == 0:
                return p
    return None


def run_tulip(py: str, n: int, with_strategy: bool, timeout: float = 300.0):
    """One TuLiP run in a fresh process: ((realizable, solver wall s, solver CPU s, process
    wall s, process CPU s), "") or (None, reason)."""
    with Clock() as c:
        try:
            r = subprocess.run(
                [py, "-c", TULIP_SCRIPT, str(n), repr(obstacle_boxes(n)), "1" if with_strategy else "0"],
                capture_output=True,
                text=True,
                timeout=timeout,
            )
        except subprocess.TimeoutExpired:
            r = None
    if r is None:
        return None, f"timeout > {timeout:.0f} s"
    if r.returncode != 0:
        return None, r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "failed"
    ok, secs, cpu = r.stdout.split()[-3:]
    return (ok == "True", float(secs), float(cpu), c.wall, c.child_cpu), ""


def run_tulip_median(py: str, n: int, with_strategy: bool, repeats: int):
    """Median over ``repeats`` fresh TuLiP processes (stops at the first failure)."""
    outs = []
    for _ in range(repeats):
        out, err = run_tulip(py, n, with_strategy)
        if out is None:
            return None, err
        outs.append(out)
    med = [float(np.median([o[k] for o in outs])) for k in range(1, 5)]
    return (all(o[0] for o in outs), *med), ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the peer and the largest sizes")
    ap.add_argument("--repeats", type=int, default=5,
                    help="repetitions per timed figure, median, on both sides (default 5)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print_load("before")
    R = args.repeats

    # Warm up the translator so that timings compare solvers, not imports.
    synthesize(gridworld(8), MISSION)

    print("== 1. gridworld surveillance:", MISSION)
    n = 80
    ts = gridworld(n)
    secs, cpu, res = timed(lambda: gridworld(n), R)
    st = res.stats
    print(
        f"barrierplan  n={n}x{n} ({ts.n_states} cells, {ts.n_transitions} transitions): "
        f"{res.status.name}, {secs * 1e3:.1f} ms (automaton {st['time_automaton_s'] * 1e3:.1f}, "
        f"game {st['time_game_s'] * 1e3:.1f}, solve {st['time_solve_s'] * 1e3:.1f}, "
        f"policy {st['time_policy_s'] * 1e3:.1f} ms; memory {st['memory']})  target <= 100 ms"
    )
    print(f"  median of {R}, each on a fresh system with cold formula caches: wall {secs * 1e3:.1f} ms, "
          f"CPU {cpu * 1e3:.1f} ms (the stage times are those of the median repetition)")
    with Clock() as c:
        ok = verify(ts, MISSION, res.policy)
    print(f"independent check of that policy: {'ok' if ok.ok else 'FAILED: ' + ok.reason} ({c.wall:.2f} s, {ok.closed_loop_nodes} nodes; CPU {c.cpu:.2f} s)")
    py = None if args.quick else tulip_python()
    if py is None:
        print("TuLiP/omega: not available (install it in /tmp/tulipenv as this file's docstring says); no ratio")
    else:
        for with_strategy in (False, True):
            out, err = run_tulip_median(py, n, with_strategy, R)
            what = "realizability + strategy" if with_strategy else "realizability"
            if out is None:
                print(f"TuLiP 1.4.0 omega ({what}): {err}")
            else:
                print(
                    f"TuLiP 1.4.0 omega ({what}): realizable={out[0]}, {out[1]:.2f} s;  "
                    f"ratio omega / barrierplan = {out[1] / secs:.0f}x"
                )
                print(
                    f"  median of {R} fresh processes: solver call wall {out[1]:.2f} s, CPU "
                    f"{out[2]:.2f} s (CPU ratio {out[2] / cpu:.0f}x); whole process wall "
                    f"{out[3]:.2f} s, CPU {out[4]:.2f} s"
                )

    print("\n== 2. time vs edges (gridworld, same mission)")
    print(f"(median of {R}, fresh systems)")
    print(f"{'n':>5} {'cells':>8} {'game edges':>11} {'time ms':>9} {'us/edge':>8} {'CPU ms':>9}")
    sizes = [20, 40, 80, 120, 160] if not args.quick else [20, 40, 80]
    rows = []
    for n in sizes:
        secs, cpu, res = timed(lambda n=n: gridworld(n), R)
        e = res.stats["game_edges"]
        rows.append((e, secs))
        print(f"{n:>5} {n * n:>8} {e:>11} {secs * 1e3:>9.1f} {secs / e * 1e6:>8.3f} {cpu * 1e3:>9.1f}")
    e, t_ = np.array(rows).T
    slope = np.polyfit(np.log(e), np.log(t_), 1)[0]
    print(f"log-log slope of time vs edges: {slope:.2f} (1.0 = linear)")

    print("\n== 3. abstraction-shaped system (Section III-C), mission", MISSION)
    side = 146 if not args.quick else 60
    with Clock() as c:
        ab = abstraction(side)
    build, build_cpu = c.wall, c.cpu
    secs, cpu, res = timed(lambda: abstraction(side), R)
    st = res.stats
    nondet = sum(len(h) > 1 for h in ab.labels)
    print(
        f"{ab.n_states} states ({nondet} with two label sets), {ab.n_transitions} transitions, "
        f"durations; built in {build:.1f} s"
    )
    print(f"  (built in {build_cpu:.1f} s CPU; synthesis below: median of {R}, each on a fresh "
          f"system: wall {secs:.2f} s, CPU {cpu:.2f} s)")
    print(
        f"barrierplan: {res.status.name}, {secs:.2f} s (automaton {st['time_automaton_s']:.3f}, "
        f"game {st['time_game_s']:.3f}, solve {st['time_solve_s']:.3f}, policy {st['time_policy_s']:.3f} s; "
        f"game edges {st['game_edges']}, memory {st['memory']})  target <= 2 s"
    )
    print_load("after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
