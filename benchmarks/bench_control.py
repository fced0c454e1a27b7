"""Control-layer performance, as ratios against RotorPy and daqp measured in the same run.

    .venv/bin/python benchmarks/bench_control.py [--quick]

Measures (medians of a few repeats; the machine drifts, compare only within one run):
1. compile time of the closed loop, cold (empty persistent cache) and warm (a second process);
2. one closed-loop step (supervisor + tracker + h1 Lie derivatives + CBF-QP + wind + RK4 +
   logging) in µs, from 300 s at 1 kHz; also without the barrier;
3. batched closed-loop steps per second (vmap over runs with different winds);
4. RotorPy 3.0.0 Multirotor + SE3Control at 1 kHz (skipped with a message if not installed);
5. the safety filter's solve time against daqp on the same QPs.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

if __name__ == "__main__" and "BARRIERPLAN_JAX_CACHE" not in os.environ:
    os.environ["BARRIERPLAN_JAX_CACHE"] = tempfile.mkdtemp(prefix="bench_control_cache_")

import numpy as np  # noqa: E402
from rotorpy_peer import rotorpy_seconds_per_step

from barrierplan._jax import jax, jnp  # noqa: E402
from barrierplan.barriers.quadrotor import BarrierParams  # noqa: E402
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings  # noqa: E402
from barrierplan.controllers.geometric import TrackerGains  # noqa: E402
from barrierplan.controllers.safety_filter import InputBounds, filter_input, solve_qp  # noqa: E402
from barrierplan.simulation.simulate import (  # noqa: E402
    BATCH_CHUNK,
    ScheduleSupervisor,
    simulate,
    simulate_batch,
    stack,
)
from barrierplan.systems.disturbances import (  # noqa: E402
    DisturbanceSet,
    Gust,
    Turbulence,
    WindModel,
)
from barrierplan.systems.quadrotor import QuadrotorParams, make_state  # noqa: E402

Q, B, G = QuadrotorParams.paper(), BarrierParams.paper(), TrackerGains.default()
LOOP = ClosedLoop(Q, B, G, FilterSettings(), DisturbanceSet(30.0))
WAYPOINTS = [(5, 5, 5), (25, 8, 6), (25, 25, 8)]


def _scenario():
    sup = ScheduleSupervisor.from_waypoints(WAYPOINTS, max_speed=1.0, max_acceleration=0.5)
    wind = WindModel(profiles=(Gust.paper(),), bound=30.0)
    return make_state(WAYPOINTS[0]), sup, wind


#: CPU seconds of this process per run, from the last :func:`_median_time` (the machine is
#: shared: wall time includes waiting for a core, CPU time does not).
LAST_CPU = [float("nan")]


def _median_time(fn, repeats=3):
    times, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    LAST_CPU[0] = float(np.median(cpu))
    return float(np.median(times))


def compile_only(duration):
    """Child process: time the first call minus a second one (= compile with the warm persistent cache)."""
    x0, sup, wind = _scenario()
    t0 = time.perf_counter()
    simulate(LOOP, sup, wind, x0, duration)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate(LOOP, sup, wind, x0, duration)
    print(f"{first - (time.perf_counter() - t0):.3f}")


def bench_closed_loop(duration):
    x0, sup, wind = _scenario()
    t0 = time.perf_counter()
    simulate(LOOP, sup, wind, x0, duration)
    first = time.perf_counter() - t0
    run = _median_time(lambda: simulate(LOOP, sup, wind, x0, duration))
    cpu = LAST_CPU[0]
    simulate(LOOP, sup, wind, x0, duration, use_barrier=False)
    run_nom = _median_time(lambda: simulate(LOOP, sup, wind, x0, duration,
                                            use_barrier=False))
    steps = duration / 1e-3
    return first - run, run, run / steps * 1e6, run_nom / steps * 1e6, cpu / steps * 1e6


def bench_batch(n_runs, duration):
    x0, sup, _ = _scenario()
    winds = [WindModel(profiles=(Gust.paper(), Turbulence(8.0, 2.0, i)), bound=30.0) for i in range(n_runs)]
    x0s = jnp.stack([x0 + jnp.zeros(12).at[0].set(0.01 * i) for i in range(n_runs)])
    w = stack(winds)
    simulate_batch(LOOP, sup, w, x0s, duration)
    run = _median_time(lambda: simulate_batch(LOOP, sup, w, x0s, duration), repeats=2)
    steps = n_runs * duration / 1e-3
    return steps / run, steps / LAST_CPU[0]


def _pin(cpu):
    """Pin this process to one core (Linux): XLA's thunk runtime otherwise wakes a second thread
    and migrates between the cores (measured: 13 us/step unpinned vs 8.5 pinned)."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu % (os.cpu_count() or 1)})


def batch_child(n_runs, duration, out, cpu):
    """Child process of the two-process batch measurement: write the steps/s of one batch."""
    _pin(cpu)
    rate, _ = bench_batch(n_runs, duration)
    with open(out, "w") as fh:
        fh.write(f"{rate}")


def bench_batch_processes(n_runs, duration, n_proc=2):
    """Steps per second of the machine: ``n_proc`` processes (one per core) each flying a batch at once."""
    outs = [tempfile.mktemp(prefix="bench_batch_") for _ in range(n_proc)]
    if hasattr(os, "sched_setaffinity"):  # let the children pick their own core
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, __file__, "--batch-child", str(n_runs), str(duration), o,
                               str(i)], env=os.environ.copy()) for i, o in enumerate(outs)]
    for p in procs:
        p.wait()
    rates = []
    for o in outs:
        try:
            with open(o) as fh:
                rates.append(float(fh.read()))
        except (OSError, ValueError):
            rates.append(float("nan"))
    return sum(rates), time.perf_counter() - t0


def bench_rotorpy(n_steps):
    """RotorPy µs per closed-loop step (the peer)."""
    s = rotorpy_seconds_per_step(n_steps)
    return None if s is None else s * 1e6


def bench_filter(n):
    from ctypes import c_int

    import daqp

    rng = np.random.default_rng(0)
    U = rng.normal(size=(n, 4)) * 2 + np.array([49.0, 0, 0, 0])
    A = rng.normal(size=(n, 4))
    C = A @ U[0] + rng.normal(size=n)
    lo, hi = jnp.array([0.0, -1, -1, -1]), jnp.array([120.0, 1, 1, 1])
    A10 = rng.normal(size=(n, 10, 4))
    C10 = rng.normal(size=(n, 10))

    def scan_time(fn, *arrays):
        def body(acc, args):
            return acc + jnp.sum(fn(*args)), None

        f = jax.jit(lambda *xs: jax.lax.scan(body, 0.0, xs)[0])
        f(*arrays).block_until_ready()
        return _median_time(lambda: f(*arrays).block_until_ready()) / n * 1e6

    ours1 = scan_time(lambda u, a, c: filter_input(u, a, c).u, U, A, C)
    ours1b = scan_time(lambda u, a, c: filter_input(u, a, c, bounds=InputBounds(lo, hi)).u, U, A, C)
    ours10 = scan_time(lambda u, a, c: solve_qp(u, jnp.ones(4), a, c, lo, hi).u, U, A10, C10)
    H = np.eye(4) * 2.0
    sense1 = np.zeros(1, dtype=c_int)
    sense10 = np.zeros(14, dtype=c_int)
    m = min(n, 5000)

    def daqp1():
        for i in range(m):
            daqp.solve(H, -2 * U[i], A[i][None, :], np.array([1e30]), np.array([C[i]]), sense1)

    def daqp10():
        bu = np.concatenate([np.asarray(hi), np.full(10, 1e30)])
        for i in range(m):
            bl = np.concatenate([np.asarray(lo), C10[i]])
            daqp.solve(H, -2 * U[i], A10[i], bu, bl, sense10)

    d1 = _median_time(daqp1) / m * 1e6
    d10 = _median_time(daqp10) / m * 1e6
    return ours1, ours1b, ours10, d1, d10


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="shorter runs (CI smoke)")
    ap.add_argument("--compile-only", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--batch-child", nargs=4, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.batch_child is not None:
        batch_child(int(args.batch_child[0]), float(args.batch_child[1]), args.batch_child[2],
                    int(args.batch_child[3]))
        return 0
    if args.compile_only is not None:
        _pin(0)
        compile_only(args.compile_only)
        return 0
    _pin(0)  # "one closed-loop step on one core"
    duration = 30.0 if args.quick else 300.0
    print(f"jax {jax.__version__}, devices {jax.devices()}, persistent cache {os.environ['BARRIERPLAN_JAX_CACHE']}")
    compile_cold, run, us_step, us_nominal, us_cpu = bench_closed_loop(duration)
    warm = subprocess.run([sys.executable, __file__, "--compile-only", str(duration)],
                          capture_output=True, text=True, env=os.environ.copy())
    compile_warm = float(warm.stdout.strip().splitlines()[-1]) if warm.returncode == 0 else float("nan")
    print(f"compile (cold cache): {compile_cold:.2f} s; with the warm persistent cache "
          f"(new process): {compile_warm:.2f} s")
    print(f"closed loop with barrier: {duration:.0f} s at 1 kHz in {run:.3f} s wall = {us_step:.2f} us/step "
          f"(target <= 5 us, 300 s in <= 1.5 s); CPU time {us_cpu:.2f} us/step")
    print(f"closed loop, nominal tracker only: {us_nominal:.2f} us/step")
    n_runs = 64 if args.quick else 128
    rate, rate_cpu = bench_batch(n_runs, 2.0 if args.quick else 5.0)
    print(f"batched ({n_runs} runs, vmap in chunks of {BATCH_CHUNK}, one process): {rate / 1e6:.3f} M closed-loop "
          f"steps/s wall, {rate_cpu / 1e6:.3f} M per CPU-second (target >= 1 M/s on 2 cores)")
    rate2, wall2 = bench_batch_processes(n_runs, 2.0 if args.quick else 5.0)
    _pin(0)
    print(f"batched, 2 processes (one per core) at once: {rate2 / 1e6:.3f} M closed-loop steps/s "
          f"(sum of their rates; {wall2:.0f} s with compilation)")
    rp = bench_rotorpy(300 if args.quick else 2000)
    if rp is not None:
        print(f"RotorPy 3.0.0 Multirotor + SE3Control at 1 kHz: {rp:.1f} us/step")
        print(f"  ratio RotorPy / barrierplan (one step, with barrier + QP): {rp / us_step:.0f}x")
        print(f"  ratio RotorPy / barrierplan batched per drone-step: {rp * rate / 1e6:.0f}x")
    o1, o1b, o10, d1, d10 = bench_filter(20000 if args.quick else 100000)
    print(f"safety filter, 1 constraint: ours {o1 * 1e3:.0f} ns (closed form, in scan) vs daqp {d1:.2f} us "
          f"(Python call) -> {d1 / o1:.0f}x")
    print(f"safety filter, 1 constraint + box: ours {o1b * 1e3:.0f} ns (breakpoints) -> {d1 / o1b:.0f}x vs daqp 1-constraint")
    print(f"QP, 10 constraints + box: ours {o10:.2f} us (Goldfarb-Idnani, in scan) vs daqp {d10:.2f} us -> "
          f"{d10 / o10:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
