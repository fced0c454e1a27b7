"""Benchmark: planning + abstraction + synthesis for the built-in scenario (target <= 10 s).

Prints, measured in the same run:
* the planner on the built-in scenario (decision, sampling, lazy leg certificates, abstraction,
  synthesis) over several seeds, with the sizes reached, against the 10 s target;
* the vectorized tube-vs-box test against a per-tube scipy ``minimize_scalar`` peer.

The planner on a family of maps against OMPL is ``benchmarks/bench_planning.py``.
Run: ``.venv/bin/python benchmarks/bench_abstraction.py``.

Every timed row prints wall and CPU time; the load average is printed before and after.
Exits 1 if the median planning time misses the 10 s target, else 0.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import sys
import time

import numpy as np
from scipy import optimize

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from timing import Clock, print_load  # noqa: E402

from barrierplan import pipeline, scenario  # noqa: E402
from barrierplan.abstraction.regions import Box, relations  # noqa: E402

SEEDS = (0, 1, 2, 3, 4)
TARGET_S = 10.0


def bench_planner():
    sc = scenario.builtin()
    print(f"built-in scenario {sc.name!r}: {sc.specification}; load {os.getloadavg()[0]:.2f}")
    pipeline.plan(sc)  # compiles the leg certifier once (not counted below)
    totals, cpus = [], []
    for seed in SEEDS:
        t, c = time.perf_counter(), time.process_time()
        res = pipeline.plan(dataclasses.replace(sc, seed=seed)).result
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        totals.append(wall)
        cpus.append(cpu)
        st = res.stats
        tm = {k: round(v, 3) for k, v in st.times.items()}
        print(f"  seed {seed}: realizable={res.realizable} rounds={st.rounds} "
              f"waypoints={st.waypoints} edges={st.edges} certified_legs={st.certified_legs} "
              f"states={st.states} transitions={st.transitions} wall={wall:.3f}s cpu={cpu:.3f}s {tm}")
        if not res.realizable:
            print(f"    diagnosis: {res.diagnosis.message}")
    med = statistics.median(totals)
    print(f"planning+abstraction+synthesis, median over seeds {SEEDS}: {med:.3f} s "
          f"(target {TARGET_S:.0f} s: {med / TARGET_S:.2f} of budget); load {os.getloadavg()[0]:.2f}")
    print(f"  median CPU time over the same seeds: {statistics.median(cpus):.3f} s")
    return med <= TARGET_S


def bench_geometry(n=2000):
    rng = np.random.default_rng(0)
    a = rng.uniform(-10, 20, (n, 3))
    b = a + rng.normal(0, 5, (n, 3))
    box = Box([0, 0, 0], [6, 6, 6])
    relations(a[:10], b[:10], 2.0, np.ones(3), box)  # warm-up
    with Clock() as c:
        ours = relations(a, b, 2.0, np.ones(3), box)
    t_ours, c_ours = c.wall, c.cpu

    def dist(k):
        def f(s):
            q = a[k] + s * (b[k] - a[k])
            g = np.maximum(np.maximum(box.lower - q, 0), q - box.upper)
            return float(g @ g)

        return np.sqrt(optimize.minimize_scalar(f, bounds=(0, 1), method="bounded").fun)

    m = 300
    with Clock() as c:
        peer = np.array([dist(k) for k in range(m)])
    t_peer, c_peer = c.wall * n / m, c.cpu * n / m
    agree = np.mean((peer > 2.0 + 1e-6) == (ours[:m] == 0))
    print(
        f"tube vs box, {n} tubes: vectorized exact {t_ours * 1e3:.2f} ms "
        f"({t_ours / n * 1e6:.2f} us/tube); scipy minimize_scalar peer "
        f"{t_peer * 1e3:.1f} ms (extrapolated from {m}); speed-up {t_peer / t_ours:.0f}x; "
        f"disjointness verdicts agree on {agree:.1%}"
    )
    print(f"  CPU time: vectorized {c_ours * 1e3:.2f} ms, scipy peer {c_peer * 1e3:.1f} ms "
          f"(extrapolated) -> {c_peer / c_ours:.0f}x")


if __name__ == "__main__":
    print_load("before")
    ok = bench_planner()
    bench_geometry()
    print_load("after")
    sys.exit(0 if ok else 1)
