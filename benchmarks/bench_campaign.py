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

Usage: ``.venv/bin/python benchmarks/bench_campaign.py [--duration 5] [--chunk 64] [--no-dask] [--no-memory]``

Unless ``--no-memory``, it ends with issue #14's memory row: the peak RSS of a whole
``barrierplan campaign --workers 1 --runs 64 --duration 300`` against the 1 GB target.

Memory (chunks reduce their runs as they fly, so a worker's memory must not grow with the
chunk or the campaign):

* ``--memory 64,256,1024 --duration 300``: peak RSS (``ru_maxrss``) of one fresh process that
  plans the built-in scenario and flies one chunk of K runs, for each K;
* ``--process-memory 64 --duration 30``: peak RSS of a whole ``barrierplan campaign --workers 1``
  (one process flies the chunks, then checks them: the integration-error re-flights, the
  falsification and its replay, the report), sampled every 0.1 s by phase, and its
  ``ru_maxrss``;
* ``--cluster-memory 10000 --duration 30``: a campaign of that many runs (chunks of
  ``--chunk``) on a Dask LocalCluster of 2 workers, then one of a single chunk, each worker's
  RSS sampled every 0.5 s (psutil) and its own ``ru_maxrss`` read at the end.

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
import resource
import subprocess
import sys
import tempfile
import threading
import time

from rotorpy_peer import rotorpy_step_times
from timing import Clock, print_load


def _paper_scenario():
    """The built-in scenario with the planner's wall-time budget lifted (a loaded machine plans the same)."""
    from dataclasses import replace

    from barrierplan import scenario

    sc = scenario.builtin()
    return replace(sc, planner=replace(sc.planner, time_budget=3600.0))


def _maxrss_mb() -> float:
    """This process's peak resident set size, MB (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def probe_chunk(chunk: int, duration: float) -> None:
    """In this (fresh) process: plan, fly one chunk of ``chunk`` runs, print its peak RSS."""
    from barrierplan import evidence, pipeline
    from barrierplan.simulation import campaign as C

    sc = _paper_scenario()
    flight, _ = evidence.flight_for(sc, pipeline.plan(sc), duration=duration)
    spec = C.DrawPlan(runs=chunk, seed=0, wind="both", chunk=chunk)
    runs = C.draw_runs(spec, flight, range(chunk))
    before = _maxrss_mb()
    with Clock() as c:
        cols = C.fly_chunk(flight, runs, pad_to=chunk)
    print(f"| {chunk} | {duration:g} | {_maxrss_mb():.0f} | {before:.0f} | {c.wall:.0f} | {c.cpu:.0f} "
          f"| {float(cols['min_h0'].min()):.6g} |", flush=True)


def bench_memory(chunks: list[int], duration: float) -> None:
    """Peak RSS of one process per chunk size (each in a fresh process: ru_maxrss is per process)."""
    print(f"\none process, one chunk of K runs x {duration:g} s (built-in scenario):")
    print("| K | duration s | peak RSS MB | RSS before flying MB | fly wall s | fly CPU s | min h0 |")
    print("|---|---|---|---|---|---|---|")
    for k in chunks:
        proc = subprocess.run([sys.executable, __file__, "--probe", str(k), "--duration", str(duration)],
                              capture_output=True, text=True, check=False)
        print(proc.stdout.strip() or f"| {k} | {duration:g} | failed: {proc.stderr.strip()[-300:]} |",
              flush=True)


class _RssSampler:
    """Samples the RSS of the given processes every ``period`` s in a thread (the peak of each)."""

    def __init__(self, pids, period: float = 0.5):
        import psutil

        self.procs = {pid: psutil.Process(pid) for pid in pids}
        self.peak = dict.fromkeys(pids, 0)
        self.period = period
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self):
        while not self._stop.is_set():
            for pid, p in self.procs.items():
                try:
                    self.peak[pid] = max(self.peak[pid], p.memory_info().rss)
                except Exception:  # noqa: BLE001 - a worker that ended
                    pass
            self._stop.wait(self.period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        return False


def bench_cluster_memory(runs: int, duration: float, chunk: int) -> None:
    """Per-worker memory of a large and a one-chunk campaign on a LocalCluster of 2 workers."""
    from dask.distributed import Client

    from barrierplan import evidence, pipeline
    from barrierplan.simulation import campaign as C

    sc = _paper_scenario()
    flight, _ = evidence.flight_for(sc, pipeline.plan(sc), duration=duration)
    print(f"\nDask LocalCluster, 2 workers, chunks of {chunk}, flights of {duration:g} s:")
    print("| runs | wall s | flights/s | worker peak RSS sampled MB | worker ru_maxrss MB | min h0 |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        # the small campaign first: its peak must not be the larger one's leftover
        for n in (chunk, runs):
            with C.dask_local_cluster(2) as cluster, Client(cluster) as client:
                pids = list(client.run(os.getpid).values())
                spec = C.DrawPlan(runs=n, seed=0, wind="both", chunk=chunk)
                with _RssSampler(pids) as rss, Clock() as c:
                    res = C.run_campaign(flight, spec, os.path.join(tmp, f"runs-{n}"),
                                         C.Execution(executor="dask", client=client))
                maxrss = client.run(_maxrss_mb)
            sampled = " / ".join(f"{v / 2**20:.0f}" for v in rss.peak.values())
            own = " / ".join(f"{v:.0f}" for v in maxrss.values())
            print(f"| {n} | {c.wall:.0f} | {n / c.wall:.3g} | {sampled} | {own} "
                  f"| {float(res.columns['min_h0'].min()):.6g} |", flush=True)


def bench_process_memory(runs: int, duration: float, chunk: int) -> float:
    """Peak RSS of one ``barrierplan campaign --workers 1`` process, MB: sampled, and its ``ru_maxrss``."""
    exe = os.path.join(os.path.dirname(sys.executable), "barrierplan")
    with tempfile.TemporaryDirectory() as tmp, open(os.path.join(tmp, "stderr"), "w+") as err:
        cmd = [exe, "campaign", "--runs", str(runs), "--duration", f"{duration:g}", "--chunk", str(chunk),
               "--workers", "1", "--no-progress", "--quiet", "--out", os.path.join(tmp, "c")]
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        with _RssSampler([proc.pid], period=0.1) as rss, Clock() as c:
            _, status, usage = os.wait4(proc.pid, 0)  # the child's own rusage
        err.seek(0)
        lines = err.read().splitlines()
    print(f"\n`barrierplan campaign --workers 1 --runs {runs} --duration {duration:g} --chunk {chunk}`: "
          f"exit {os.waitstatus_to_exitcode(status)}, {c.wall:.0f} s wall")
    print(f"peak RSS sampled {rss.peak[proc.pid] / 2**20:.0f} MB, ru_maxrss {usage.ru_maxrss / 1024:.0f} MB")
    for line in lines[-3:]:
        print("  " + line[:160])
    return max(rss.peak[proc.pid] / 2**20, usage.ru_maxrss / 1024)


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
    ap.add_argument("--no-memory", action="store_true",
                    help="skip the peak memory of a 64 x 300 s campaign process (about 2 min)")
    ap.add_argument("--memory", metavar="K,K,...", help="peak RSS of one process per chunk size, then exit")
    ap.add_argument("--process-memory", type=int, metavar="RUNS",
                    help="peak RSS of a RUNS-flight `campaign --workers 1` process, then exit")
    ap.add_argument("--cluster-memory", type=int, metavar="RUNS",
                    help="per-worker RSS of a RUNS-flight campaign on a 2-worker LocalCluster, then exit")
    ap.add_argument("--probe", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.probe:
        probe_chunk(args.probe, args.duration)
        return
    print_load("before")
    if args.memory or args.cluster_memory or args.process_memory:
        t = time.perf_counter()
        if args.memory:
            bench_memory([int(k) for k in args.memory.split(",")], args.duration)
        if args.process_memory:
            bench_process_memory(args.process_memory, args.duration, args.chunk)
        if args.cluster_memory:
            bench_cluster_memory(args.cluster_memory, args.duration, args.chunk)
        print(f"({time.perf_counter() - t:.0f} s)")
        print_load("after")
        return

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
            res = C.run_campaign(flight, spec2, os.path.join(tmp, "pool"), C.Execution(workers=2))
        rows.append(("local, 2 worker processes", res.steady_runs_per_s, res.finished_at[0][0], c,
                     spec2.runs))
        if not args.no_dask:
            from dask.distributed import Client

            with Clock() as c:  # the cluster's start and stop are in it: its workers are reaped then
                with C.dask_local_cluster(2) as cluster, Client(cluster) as client:
                    spec2 = C.DrawPlan(runs=args.chunk * (args.chunks + 1), seed=0, wind="both",
                                       chunk=args.chunk)
                    res = C.run_campaign(flight, spec2, os.path.join(tmp, "dask"),
                                         C.Execution(executor="dask", client=client))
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
    if not args.no_memory:
        # issue #14's memory row: a 64-flight campaign of 300 s flights, all in one process
        # (chunks, then the checks' re-flights, falsification and replay)
        peak = bench_process_memory(64, 300.0, 64)
        print(f"peak memory of a 64 x 300 s campaign in one process: {peak:.0f} MB "
              f"(target <= 1024 MB per worker: {'PASS' if peak <= 1024 else 'FAIL'})")
    print_load("after")


if __name__ == "__main__":
    main()
