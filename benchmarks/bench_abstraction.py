"""Benchmark: planning + abstraction + synthesis for the built-in scenario (target <= 10 s).

Prints, measured in the same run:
* the planner on the built-in scenario (sampling, leg certificates, abstraction, synthesis),
  over several seeds, with the sizes reached, against the 10 s target;
* the same planner restricted to the whole-roadmap abstraction (no route abstraction), the
  in-house peer it improves on;
* the vectorized tube-vs-box test against a per-tube scipy ``minimize_scalar`` peer.

Legs are certified with the control layer's ``certify_leg`` when it is importable, else with a
stand-in that accepts every leg (printed). Run: ``.venv/bin/python benchmarks/bench_abstraction.py``.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np
from scipy import optimize

from barrierplan import pipeline, scenario
from barrierplan.abstraction.planner import PlannerBudget, plan
from barrierplan.abstraction.regions import Box, relations

SEEDS = (0, 1, 2, 3, 4)
TARGET_S = 10.0


def _setup():
    sc = scenario.builtin()
    formula = scenario.check_specification(sc)
    forbidden = pipeline.forbidden_propositions(formula)
    t = time.perf_counter()
    pipeline.leg_duration(sc, np.zeros(3), np.ones(3))  # imports the control layer (JAX) once
    print(f"control-layer import (not counted below): {time.perf_counter() - t:.2f} s")
    try:
        certify = pipeline.leg_certifier(sc)
        certify(np.zeros(3), np.array([5.0, 0.0, 0.0]), 10.0)
        which = "barrierplan.barriers.verify.certify_leg"
    except ImportError:
        certify, which = (lambda a, b, T: True), "stand-in (accepts every leg)"
    return sc, formula, forbidden, certify, which


def _plan(sc, formula, forbidden, certify, seed, skeleton):
    p = sc.planner
    return plan(
        np.asarray(sc.start.position, float),
        Box(np.asarray(sc.workspace.lower), np.asarray(sc.workspace.upper)),
        pipeline.abstraction_regions(sc),
        formula,
        epsilon=sc.barrier.epsilon,
        weights=np.asarray(sc.barrier.norm_weights),
        forbidden=forbidden,
        duration=lambda a, b: pipeline.leg_duration(sc, a, b),
        certify=certify,
        dwell=sc.reference.dwell,
        goals=sorted(pipeline.ltl.propositions(formula) - forbidden),
        required=pipeline.recurrence_targets(formula) or None,
        seed=seed,
        clearance=p.clearance,
        connection_radius=p.connection_radius,
        budget=PlannerBudget(
            initial_samples=p.samples,
            samples_per_round=max(1, p.samples // 2),
            max_waypoints=p.max_samples,
            max_rounds=p.max_rounds,
            max_seconds=p.time_budget,
        ),
        skeleton=skeleton,
    )


def bench_planner():
    sc, formula, forbidden, certify, which = _setup()
    print(f"built-in scenario {sc.name!r}: {sc.specification}; legs certified by {which}")
    rows = {}
    # The whole-roadmap peer certifies every leg (~40-140 s per seed with certify_leg), so it
    # runs on one seed only; the ratio compares that seed.
    for skeleton in (True, False):
        totals = []
        for seed in SEEDS if skeleton else SEEDS[2:3]:
            t = time.perf_counter()
            res = _plan(sc, formula, forbidden, certify, seed, skeleton)
            wall = time.perf_counter() - t
            totals.append(wall)
            st = res.stats
            tm = {k: round(v, 3) for k, v in st.times.items()}
            print(
                f"  {'route' if skeleton else 'whole'} seed {seed}: realizable={res.realizable} "
                f"rounds={st.rounds} waypoints={st.waypoints} edges={st.edges} "
                f"certified_legs={st.certified_legs} states={st.states} transitions={st.transitions} "
                f"wall={wall:.3f}s {tm}"
            )
            if not res.realizable:
                print(f"    diagnosis: {res.diagnosis}")
        rows[skeleton] = statistics.median(totals)
        if skeleton:
            rows["same_seed"] = totals[2]
    print(
        f"planning+abstraction+synthesis, median over seeds {SEEDS}: "
        f"{rows[True]:.3f} s (target {TARGET_S:.0f} s: {rows[True] / TARGET_S:.2f} of budget); "
        f"seed {SEEDS[2]}: route {rows['same_seed']:.3f} s vs whole-roadmap abstraction "
        f"{rows[False]:.3f} s, ratio whole/route = {rows[False] / rows['same_seed']:.1f}"
    )
    return rows[True] <= TARGET_S


def bench_geometry(n=2000):
    rng = np.random.default_rng(0)
    a = rng.uniform(-10, 20, (n, 3))
    b = a + rng.normal(0, 5, (n, 3))
    box = Box([0, 0, 0], [6, 6, 6])
    relations(a[:10], b[:10], 2.0, np.ones(3), box)  # warm-up
    t = time.perf_counter()
    ours = relations(a, b, 2.0, np.ones(3), box)
    t_ours = time.perf_counter() - t

    def dist(k):
        def f(s):
            q = a[k] + s * (b[k] - a[k])
            g = np.maximum(np.maximum(box.lower - q, 0), q - box.upper)
            return float(g @ g)

        return np.sqrt(optimize.minimize_scalar(f, bounds=(0, 1), method="bounded").fun)

    m = 300
    t = time.perf_counter()
    peer = np.array([dist(k) for k in range(m)])
    t_peer = (time.perf_counter() - t) * n / m
    agree = np.mean((peer > 2.0 + 1e-6) == (ours[:m] == 0))
    print(
        f"tube vs box, {n} tubes: vectorized exact {t_ours * 1e3:.2f} ms "
        f"({t_ours / n * 1e6:.2f} us/tube); scipy minimize_scalar peer "
        f"{t_peer * 1e3:.1f} ms (extrapolated from {m}); speed-up {t_peer / t_ours:.0f}x; "
        f"disjointness verdicts agree on {agree:.1%}"
    )


if __name__ == "__main__":
    ok = bench_planner()
    bench_geometry()
    sys.exit(0 if ok else 1)
