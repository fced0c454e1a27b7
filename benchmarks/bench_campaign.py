"""Campaign throughput: flights/s and closed-loop steps/s of the synthesized controller.

Measured in one run on this machine:
1. the built-in scenario's hybrid controller (planned once), campaign chunks of K runs as one
   vmapped batch with the per-run reductions, locally in one process and in 2 worker
   processes (the CLI's default, one per core), steady state (the first chunk of each
   process, which compiles, is excluded);
2. the same chunks on a Dask LocalCluster with 2 single-threaded worker processes;
3. the peer: RotorPy 3.0.0 Multirotor + SE3Control at 1 kHz (no barrier, no QP), one drone.

Prints drone-steps per second, the ratio against RotorPy, and what fits in 10 minutes here:
the projected wall time of ``barrierplan campaign --runs 1000`` with 300 s flights.

Usage: ``.venv/bin/python benchmarks/bench_campaign.py [--duration 5] [--chunk 64] [--no-dask]``

Besides the steady rate (``ChunksResult.steady_runs_per_s``: the median per-chunk rate times
the number of processes), each executor's row has the whole ``run_campaign`` call: its wall
time, the CPU time of this process and of the worker processes it waited for, and the
flights per wall second over the whole call (compilation included: a lower bound).
Every timed row prints wall and CPU time; the load average is printed before and after.
Always exits 0 (no target is enforced here).
"""

from __future__ import annotations

import argparse
import os
import tempfile

from rotorpy_peer import rotorpy_step_times
from timing import Clock, print_load


def bench_rotorpy(n_steps: int) -> tuple[float, float] | None:
    """RotorPy closed-loop steps per wall second and per CPU second (the peer)."""
    s = rotorpy_step_times(n_steps)
    return None if s is None else (1.0 / s[0], 1.0 / s[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="seconds per flight (default 5)")
    ap.add_argument("--chunk", type=int, default=64, help="runs per batch (default 64, the CLI's)")
    ap.add_argument("--chunks", type=int, default=3, help="chunks per measurement (default 3)")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    print_load("before")

    from barrierplan import evidence, pipeline, scenario
    from barrierplan.simulation import campaign as C

    sc = scenario.builtin()
    with Clock() as c:
        planned = pipeline.plan(sc)
    print(f"plan: {c.wall:.1f} s, {planned.result.abstraction.n_states} abstract states "
          f"(CPU {c.cpu:.1f} s)")
    flight, _ = evidence.flight_for(sc, planned, duration=args.duration)
    spec = C.DrawPlan(runs=args.chunk * args.chunks, seed=0, wind="both", chunk=args.chunk)
    steps = flight.steps_per_run
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        with Clock() as c:
            res = C.run_campaign(flight, spec, os.path.join(tmp, "local"))
        local = res.steady_runs_per_s
        first = res.finished_at[0][0]
        rows.append(("local, 1 process", local, first, c, spec.runs))
        spec2 = C.DrawPlan(runs=args.chunk * (args.chunks + 1), seed=0, wind="both",
                               chunk=args.chunk)
        with Clock() as c:
            res = C.run_campaign(flight, spec2, os.path.join(tmp, "pool"), workers=2)
        rows.append(("local, 2 worker processes", res.steady_runs_per_s, res.finished_at[0][0], c,
                     spec2.runs))
        if not args.no_dask:
            from dask.distributed import Client, LocalCluster

            with Clock() as c:  # the cluster's start and stop are in it: its workers are reaped then
                with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, Client(cluster) as client:
                    spec2 = C.DrawPlan(runs=args.chunk * (args.chunks + 1), seed=0, wind="both",
                                           chunk=args.chunk)
                    res = C.run_campaign(flight, spec2, os.path.join(tmp, "dask"), executor="dask",
                                         client=client)
            rows.append(("dask, 2 workers (whole call incl. cluster start/stop)", res.steady_runs_per_s,
                         res.finished_at[0][0], c, spec2.runs))
    rp = bench_rotorpy(2000)
    peer = None if rp is None else rp[0]
    print(f"\nflights of {args.duration:g} s ({steps} closed-loop steps each), chunks of {args.chunk}:")
    print("| executor | flights/s | closed-loop steps/s | us per drone-step | vs RotorPy | first chunk (compile) s "
          "| whole call wall s | whole call CPU s (this + workers) | flights/s over the whole call |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, rate, first, c, runs in rows:
        whole = f"{c.wall:.1f} | {c.cpu:.1f} + {c.child_cpu:.1f} | {runs / c.wall:.3g}"
        if rate is None:
            print(f"| {name} | n/a | n/a | n/a | n/a | {first:.1f} | {whole} |")
            continue
        sps = rate * steps
        ratio = f"{sps / peer:.1f}x" if peer else "n/a"
        print(f"| {name} | {rate:.3g} | {sps:.3g} | {1e6 / sps:.1f} | {ratio} | {first:.1f} | {whole} |")
    if peer:
        print(f"| peer: RotorPy 3.0.0 Multirotor + SE3Control, 1 drone | | {peer:.3g} | {1e6 / peer:.1f} | 1.0x | "
              f"| | CPU: {1e6 / rp[1]:.1f} us per step | |")
    best = max((r[1] for r in rows if r[1]), default=None)
    if best:
        sps = best * steps
        full = 1000 * 300_000 / sps
        print(f"\n`campaign --runs 1000` with 300 s flights: {full / 60:.0f} min at the best rate "
              f"({sps:.3g} steps/s); 10 min fits {600 * sps / 300_000:.0f} flights of 300 s or "
              f"1000 flights of {600 * sps / 1000 / 1000:.1f} s")
    print_load("after")


if __name__ == "__main__":
    main()
