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
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from rotorpy_peer import rotorpy_seconds_per_step


def bench_rotorpy(n_steps: int) -> float | None:
    """RotorPy closed-loop steps per second (the peer)."""
    s = rotorpy_seconds_per_step(n_steps)
    return None if s is None else 1.0 / s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="seconds per flight (default 5)")
    ap.add_argument("--chunk", type=int, default=64, help="runs per batch (default 64, the CLI's)")
    ap.add_argument("--chunks", type=int, default=3, help="chunks per measurement (default 3)")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()

    from barrierplan import evidence, pipeline, scenario
    from barrierplan.simulation import campaign as C

    sc = scenario.builtin()
    t0 = time.perf_counter()
    planned = pipeline.plan(sc)
    print(f"plan: {time.perf_counter() - t0:.1f} s, {planned.result.abstraction.n_states} abstract states")
    flight, _ = evidence.flight_for(sc, planned, duration=args.duration)
    spec = C.CampaignSpec(runs=args.chunk * args.chunks, seed=0, wind="both", chunk=args.chunk)
    steps = flight.steps_per_run
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        res = C.run_campaign(flight, spec, os.path.join(tmp, "local"))
        local = res.steady_runs_per_s
        first = res.finished_at[0][0]
        rows.append(("local, 1 process", local, first))
        spec2 = C.CampaignSpec(runs=args.chunk * (args.chunks + 1), seed=0, wind="both",
                               chunk=args.chunk)
        res = C.run_campaign(flight, spec2, os.path.join(tmp, "pool"), workers=2)
        rows.append(("local, 2 worker processes", res.steady_runs_per_s, res.finished_at[0][0]))
        if not args.no_dask:
            from dask.distributed import Client, LocalCluster

            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                spec2 = C.CampaignSpec(runs=args.chunk * (args.chunks + 1), seed=0, wind="both",
                                       chunk=args.chunk)
                res = C.run_campaign(flight, spec2, os.path.join(tmp, "dask"), executor="dask",
                                     client=client)
                rows.append(("dask, 2 workers", res.steady_runs_per_s, res.finished_at[0][0]))
    peer = bench_rotorpy(2000)
    print(f"\nflights of {args.duration:g} s ({steps} closed-loop steps each), chunks of {args.chunk}:")
    print("| executor | flights/s | closed-loop steps/s | us per drone-step | vs RotorPy | first chunk (compile) s |")
    print("|---|---|---|---|---|---|")
    for name, rate, first in rows:
        if rate is None:
            print(f"| {name} | n/a | n/a | n/a | n/a | {first:.1f} |")
            continue
        sps = rate * steps
        ratio = f"{sps / peer:.1f}x" if peer else "n/a"
        print(f"| {name} | {rate:.3g} | {sps:.3g} | {1e6 / sps:.1f} | {ratio} | {first:.1f} |")
    if peer:
        print(f"| peer: RotorPy 3.0.0 Multirotor + SE3Control, 1 drone | | {peer:.3g} | {1e6 / peer:.1f} | 1.0x | |")
    best = max((r for _, r, _ in rows if r), default=None)
    if best:
        sps = best * steps
        full = 1000 * 300_000 / sps
        print(f"\n`campaign --runs 1000` with 300 s flights: {full / 60:.0f} min at the best rate "
              f"({sps:.3g} steps/s); 10 min fits {600 * sps / 300_000:.0f} flights of 300 s or "
              f"1000 flights of {600 * sps / 1000 / 1000:.1f} s")


if __name__ == "__main__":
    main()
