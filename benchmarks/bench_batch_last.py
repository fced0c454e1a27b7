"""The batched closed loop batch-last against vmapped, the whole step, in one process (issue #14, item 1).

    .venv/bin/python benchmarks/bench_batch_last.py [--quick] [--runs N] [--duration S]
                                                    [--chunks 64,128,256,1000] [--rounds R]
                                                    [--without-turbulence] [--crazyflow]

The campaign's flights as ``bench_loop.py``'s batched row flies them (the built-in
scenario's plan, ``evidence.flight_for``, ``campaign.draw_runs`` with random and worst-case
winds, the hybrid controller, the CBF-QP, the whole trace logged), flown by the product's
``simulate_batch`` two ways on the same runs:

* ``vmap``: today's batched path, ``jax.vmap`` of the single flight's loop over chunks of
  ``BATCH_CHUNK`` (64) runs (XLA keeps the batch axis first: a run's 12 states contiguous);
* ``last C``: the same loop and the same component functions with the batch axis last
  (``simulate_batch_last`` with ``BatchLast(chunk=C)``: the state (12, C), each component a
  contiguous row of C runs; the hybrid controller's step vmapped over the positions and its
  leg transposed).

First each variant is compiled and its trace compared with the vmapped one (h0, u, position,
mode, within 1e-9); then the variants are timed alternating (A B C A B C ...) for ``--rounds``
rounds, by CPU time of this process, and each round's ratio to the vmapped call of the same
round is printed with the medians. ns per drone-step = CPU time / (runs x integration steps).
The load average is printed before and after. ``--without-turbulence`` drops the
turbulence profile from every run's wind (an ablation: the turbulence's phasors cost both
layouts about the same, so this shows what the layout does for the rest of the step).
``--crazyflow`` also times crazyflow 0.4.0 with as many worlds as runs, in its own venv
(``crazyflow_peer.py``, as ``bench_loop.py``'s row 3), before and after the rounds, and
prints each layout's ratio to it (the issue's target is 1.5x).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from dataclasses import replace

if __name__ == "__main__" and "BARRIERPLAN_JAX_CACHE" not in os.environ:
    os.environ["BARRIERPLAN_JAX_CACHE"] = tempfile.mkdtemp(prefix="bench_batch_last_cache_")

import numpy as np  # noqa: E402
from crazyflow_peer import crazyflow_step_times  # noqa: E402
from timing import Clock, print_load  # noqa: E402

from barrierplan import evidence, pipeline, scenario  # noqa: E402
from barrierplan._jax import jax, jnp  # noqa: E402
from barrierplan.simulation import campaign as C  # noqa: E402
from barrierplan.simulation.simulate import (  # noqa: E402
    BATCH_CHUNK,
    BatchLast,
    simulate_batch_last,
    simulate_batch_vmapped,
    stack,
)
from barrierplan.systems.disturbances import Turbulence, WindModel  # noqa: E402

#: The trace fields compared between the layouts, and the largest difference allowed.
COMPARED = ("h0", "u", "position", "abstract_state")
TOLERANCE = 1e-9


def campaign_batch(n_runs: int, duration: float, turbulence: bool = True):
    """The flight and ``n_runs`` of the campaign's draws (random and worst-case winds), as simulate_batch takes them."""
    sc = scenario.builtin()
    # a larger planning budget that is not hit gives the same plan (bench_loop.py does the same)
    sc = replace(sc, planner=replace(sc.planner, time_budget=max(sc.planner.time_budget, 900.0)))
    planned = pipeline.plan(sc)
    if not planned.result.realizable:
        raise SystemExit("the built-in mission came out unrealizable: nothing to fly")
    flight, _ = evidence.flight_for(sc, planned, duration=duration)
    spec = C.DrawPlan(runs=n_runs, seed=0, wind="both", chunk=n_runs)
    runs = C.draw_runs(spec, flight, range(n_runs))
    x0 = jnp.asarray(np.array([r.x0 for r in runs], float))
    models = [r.wind.model(flight.bound) for r in runs]
    if not turbulence:
        models = [WindModel(profiles=tuple(p for p in m.profiles if not isinstance(p, Turbulence)), bound=m.bound)
                  for m in models]
    return flight, x0, stack(models)


def variants(chunks) -> dict:
    """``{name: how}``: the vmapped path (None) first, then batch-last with each chunk size (a BatchLast)."""
    out = {f"vmap {BATCH_CHUNK}": None}
    out.update({f"last {c}": BatchLast(chunk=c) for c in chunks})
    return out


def max_differences(ref, trace) -> dict:
    """The largest absolute difference of each compared field between two batched traces."""
    return {k: float(np.max(np.abs(np.asarray(getattr(ref, k), float) - np.asarray(getattr(trace, k), float))))
            for k in COMPARED}


def crazyflow_rate(worlds: int):
    """crazyflow's drone-steps per CPU-second with ``worlds`` worlds (None, with the reason printed, without its venv)."""
    rows, why = crazyflow_step_times(worlds=(worlds,), steps=2000)
    if rows is None:
        print(f"crazyflow: skipped ({why})")
        return None
    return rows[worlds]["drone_steps_per_cpu_s"]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="128 runs of 1 s, 2 rounds (smoke)")
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=2.0, help="s per flight")
    ap.add_argument("--chunks", default="64,128,256,1000", help="batch-last runs per chunk, comma-separated")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--without-turbulence", action="store_true", help="ablation: no turbulence in the winds")
    ap.add_argument("--crazyflow", action="store_true", help="time crazyflow with as many worlds, before and after")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.duration, args.rounds, args.chunks = 128, 1.0, 2, "64,128"
    chunks = [int(c) for c in args.chunks.split(",") if c]
    print_load("before")
    flight, x0, winds = campaign_batch(args.runs, args.duration, turbulence=not args.without_turbulence)
    steps = args.runs * flight.steps_per_run

    def fly(how):
        if how is None:
            return jax.block_until_ready(simulate_batch_vmapped(flight.loop, flight.supervisor, winds, x0,
                                                                float(flight.duration)))
        return jax.block_until_ready(simulate_batch_last(flight.loop, flight.supervisor, winds, x0,
                                                         float(flight.duration), how))

    layouts = variants(chunks)
    ref, ok = None, True
    for name, layout in layouts.items():
        with Clock() as c:
            trace = fly(layout)
        line = f"{name}: first call (compile + fly) {c.cpu:.1f} s CPU"
        if ref is None:
            ref = trace
        else:
            diff = max_differences(ref, trace)
            ok &= all(v <= TOLERANCE for v in diff.values())
            line += "; max |difference| from vmap: " + ", ".join(f"{k} {v:.1e}" for k, v in diff.items())
        print(line, flush=True)
    del ref, trace
    print(f"same traces within {TOLERANCE:g}: {'yes' if ok else 'NO'}")

    peer = [crazyflow_rate(args.runs)] if args.crazyflow else []
    cpu = {name: [] for name in layouts}
    for _ in range(args.rounds):
        for name, layout in layouts.items():
            with Clock() as c:
                fly(layout)
            cpu[name].append(c.cpu)
    base = np.array(cpu[next(iter(layouts))])
    wind = "random + worst-case wind" + (" WITHOUT turbulence" if args.without_turbulence else "")
    print(f"{args.runs} campaign flights of {args.duration:g} s ({steps} drone-steps per call; hybrid "
          f"controller, {wind}, QP, trace logged), {args.rounds} rounds alternating, CPU:")
    for name, times in cpu.items():
        t = np.array(times)
        ns = t / steps * 1e9
        print(f"  {name:>9}: {np.median(ns):6.0f} ns per drone-step (median; rounds "
              + " ".join(f"{v:.0f}" for v in ns) + f"), {steps / np.median(t) / 1e6:.2f} M drone-steps "
              f"per CPU-second; speed-up over vmap {np.median(base / t):.2f}x (per round "
              + " ".join(f"{v:.2f}" for v in base / t) + ")")
    if args.crazyflow:
        peer.append(crazyflow_rate(args.runs))
        rates = [r for r in peer if r is not None]
        if rates:
            print(f"  crazyflow 0.4.0, {args.runs} worlds (float32, Euler, no controller), before / after the "
                  "rounds: " + " / ".join(f"{r / 1e6:.2f}" for r in rates) + " M drone-steps per CPU-second")
            for name, times in cpu.items():
                ours = steps / np.median(np.array(times))
                print(f"  {name:>9} / crazyflow: " + " / ".join(f"{ours / r:.2f}x" for r in rates))
    print_load("after")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
