"""Control-layer performance, as ratios against RotorPy and daqp measured in the same run.

    .venv/bin/python benchmarks/bench_control.py [--quick]

Measures (medians of a few repeats; the machine drifts, compare only within one run):
1. compile time of the closed loop, cold (empty persistent cache) and warm (a second process);
2. one closed-loop step (supervisor + tracker + h1 Lie derivatives + CBF-QP + wind + RK4 +
   logging) in µs, from 300 s at 1 kHz; also without the barrier;
3. batched closed-loop steps per second (``simulate_batch`` over runs with different winds);
4. RotorPy 3.0.0 Multirotor + SE3Control at 1 kHz (skipped with a message if not installed);
5. the safety filter's solve time against daqp on the same QPs: the 10-constraint QPs are
   built around a known interior point (feasible by construction, and checked by daqp); the
   infeasible ones (the earlier random draws, by daqp's verdict) are counted and timed apart.

Every timed row prints wall and CPU time; the load average is printed before and after.
The two-process batch is timed as one wall interval over both processes: both children
compile first, then start together on the parent's signal, and the rate is the total steps of
both over the interval from that signal until both have reported done.
Exits 0 (a benchmark: targets are printed, not enforced).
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
from rotorpy_peer import rotorpy_step_times  # noqa: E402
from timing import Clock, print_load  # noqa: E402

from barrierplan._jax import jax, jnp  # noqa: E402
from barrierplan.barriers.quadrotor import BarrierParams  # noqa: E402
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings  # noqa: E402
from barrierplan.controllers.geometric import TrackerGains  # noqa: E402
from barrierplan.controllers.safety_filter import InputBounds, filter_input, solve_qp  # noqa: E402
from barrierplan.simulation.simulate import (  # noqa: E402
    BATCH_LAST_CHUNK,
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
    """Child process: the first call minus a second one (= compile with the warm persistent
    cache), printed as "wall cpu" seconds."""
    x0, sup, wind = _scenario()
    with Clock() as first:
        simulate(LOOP, sup, wind, x0, duration)
    with Clock() as second:
        simulate(LOOP, sup, wind, x0, duration)
    print(f"{first.wall - second.wall:.3f} {first.cpu - second.cpu:.3f}")


def bench_closed_loop(duration):
    """Compile (cold) wall/CPU s, run s, us/step with barrier, nominal us/step, CPU us/step of both."""
    x0, sup, wind = _scenario()
    with Clock() as first:
        simulate(LOOP, sup, wind, x0, duration)
    run = _median_time(lambda: simulate(LOOP, sup, wind, x0, duration))
    cpu = LAST_CPU[0]
    simulate(LOOP, sup, wind, x0, duration, use_barrier=False)
    run_nom = _median_time(lambda: simulate(LOOP, sup, wind, x0, duration,
                                            use_barrier=False))
    cpu_nom = LAST_CPU[0]
    steps = duration / 1e-3
    return dict(compile_wall=first.wall - run, compile_cpu=first.cpu - cpu, run=run, run_cpu=cpu,
                us_step=run / steps * 1e6, us_cpu=cpu / steps * 1e6,
                us_nominal=run_nom / steps * 1e6, us_nominal_cpu=cpu_nom / steps * 1e6)


def _batch_inputs(n_runs):
    x0, sup, _ = _scenario()
    winds = [WindModel(profiles=(Gust.paper(), Turbulence(8.0, 2.0, i)), bound=30.0) for i in range(n_runs)]
    x0s = jnp.stack([x0 + jnp.zeros(12).at[0].set(0.01 * i) for i in range(n_runs)])
    return sup, stack(winds), x0s


def bench_batch(n_runs, duration):
    sup, w, x0s = _batch_inputs(n_runs)
    simulate_batch(LOOP, sup, w, x0s, duration)
    run = _median_time(lambda: simulate_batch(LOOP, sup, w, x0s, duration), repeats=2)
    steps = n_runs * duration / 1e-3
    return steps / run, steps / LAST_CPU[0]


def _pin(cpu):
    """Pin this process to one core (Linux): XLA's thunk runtime otherwise wakes a second thread
    and migrates between the cores (measured: 13 us/step unpinned vs 8.5 pinned)."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu % (os.cpu_count() or 1)})


#: Batches each child of the two-process measurement flies between "go" and "done".
CHILD_BATCHES = 2


def batch_child(n_runs, duration, cpu):
    """Child of the two-process batch measurement (a line protocol on stdin/stdout): compile,
    say "ready", wait for "go", fly CHILD_BATCHES batches, say "done STEPS WALL CPU"."""
    _pin(cpu)
    sup, w, x0s = _batch_inputs(n_runs)
    simulate_batch(LOOP, sup, w, x0s, duration)  # compile (not in the interval)
    print("ready", flush=True)
    if sys.stdin.readline().strip() != "go":
        return 1
    with Clock() as c:
        for _ in range(CHILD_BATCHES):
            simulate_batch(LOOP, sup, w, x0s, duration)
    steps = CHILD_BATCHES * n_runs * duration / 1e-3
    print(f"done {steps:.0f} {c.wall:.6f} {c.cpu:.6f}", flush=True)
    return 0


def bench_batch_processes(n_runs, duration, n_proc=2):
    """The machine's batched steps/s: ``n_proc`` processes (one per core) flying batches at once.

    One wall interval covers all of them: it starts when the parent tells every child (each
    compiled and waiting) to go, and ends when the last child has reported done; the rate is
    the total steps of all children over that interval. Returns a dict with the rate, the
    rate per CPU-second (the children's CPU in the interval, summed), each child's own rate
    over its own interval, and the wall and child CPU seconds of the whole thing with
    compilation.
    """
    if hasattr(os, "sched_setaffinity"):  # let the children pick their own core
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    with Clock() as whole:
        procs = [subprocess.Popen([sys.executable, __file__, "--batch-child", str(n_runs), str(duration),
                                   str(i)], env=os.environ.copy(), stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True) for i in range(n_proc)]
        ready = [p.stdout.readline().strip() == "ready" for p in procs]
        t0 = time.perf_counter()
        if all(ready):
            for p in procs:
                p.stdin.write("go\n")
                p.stdin.flush()
        done = [p.stdout.readline().split() for p in procs]
        interval = time.perf_counter() - t0
        for p in procs:
            p.stdin.close()
            p.wait()
    ok = all(ready) and all(len(d) == 4 and d[0] == "done" for d in done)
    if not ok:
        nan = float("nan")
        return dict(rate=nan, rate_cpu=nan, each=[nan] * n_proc, interval=nan, wall=whole.wall,
                    child_cpu=whole.child_cpu)
    steps = sum(float(d[1]) for d in done)
    cpu = sum(float(d[3]) for d in done)
    return dict(rate=steps / interval, rate_cpu=steps / cpu, interval=interval,
                each=[float(d[1]) / float(d[2]) for d in done], wall=whole.wall,
                child_cpu=whole.child_cpu)


DAQP_FEASIBLE = (1, 2)  # daqp's exit flags: 1 optimal, 2 soft optimal; negative = not solved


def _qp10(rng, n, lo, hi, feasible):
    """n QPs with 10 rows A u >= c plus the box lo <= u <= hi, and their nominal inputs.

    feasible: every row holds with slack >= 0 at a point p drawn inside the box (its middle
    80 %), so p is feasible and the feasible set has an interior; otherwise c ~ N(0, 1), the
    earlier draws, which are mostly infeasible.
    """
    U = rng.normal(size=(n, 4)) * 2 + np.array([49.0, 0, 0, 0])
    A = rng.normal(size=(n, 10, 4))
    if feasible:
        p = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), size=(n, 4))
        C = np.einsum("nij,nj->ni", A, p) - rng.exponential(1.0, size=(n, 10))
    else:
        C = rng.normal(size=(n, 10))
    return U, A, C


def bench_filter(n):
    from ctypes import c_int

    import daqp

    from barrierplan.controllers.safety_filter import FilterStatus

    rng = np.random.default_rng(0)
    U = rng.normal(size=(n, 4)) * 2 + np.array([49.0, 0, 0, 0])
    A = rng.normal(size=(n, 4))
    C = A @ U[0] + rng.normal(size=n)
    lo_np, hi_np = np.array([0.0, -1, -1, -1]), np.array([120.0, 1, 1, 1])
    lo, hi = jnp.array(lo_np), jnp.array(hi_np)

    def scan_time(fn, *arrays):
        """(wall, CPU) us per solve of fn over the rows of arrays, in one jitted scan."""
        def body(acc, args):
            return acc + jnp.sum(fn(*args)), None

        f = jax.jit(lambda *xs: jax.lax.scan(body, 0.0, xs)[0])
        f(*arrays).block_until_ready()
        m = arrays[0].shape[0]
        wall = _median_time(lambda: f(*arrays).block_until_ready()) / m * 1e6
        return wall, LAST_CPU[0] / m * 1e6

    out = {}
    out["ours1"] = scan_time(lambda u, a, c: filter_input(u, a, c).u, U, A, C)
    out["ours1b"] = scan_time(lambda u, a, c: filter_input(u, a, c, bounds=InputBounds(lo, hi)).u, U, A, C)
    H = np.eye(4) * 2.0
    sense1 = np.zeros(1, dtype=c_int)
    sense10 = np.zeros(14, dtype=c_int)
    bu10 = np.concatenate([hi_np, np.full(10, 1e30)])
    m = min(n, 5000)

    def daqp1():
        for i in range(m):
            daqp.solve(H, -2 * U[i], A[i][None, :], np.array([1e30]), np.array([C[i]]), sense1)

    out["daqp1"] = (_median_time(daqp1) / m * 1e6, LAST_CPU[0] / m * 1e6)

    def daqp10_flag(u, a, c):
        return daqp.solve(H, -2 * u, a, bu10, np.concatenate([lo_np, c]), sense10)[2]

    def daqp10_time(U10, A10, C10):
        k = min(len(U10), 5000)
        if k == 0:
            return float("nan"), float("nan")

        def run():
            for i in range(k):
                daqp.solve(H, -2 * U10[i], A10[i], bu10, np.concatenate([lo_np, C10[i]]), sense10)

        return _median_time(run) / k * 1e6, LAST_CPU[0] / k * 1e6

    ours_status = jax.jit(jax.vmap(lambda u, a, c: solve_qp(u, jnp.ones(4), a, c, lo, hi).status))

    def qp10_set(feasible, size):
        U10, A10, C10 = _qp10(rng, size, lo_np, hi_np, feasible)
        flags = np.array([daqp10_flag(U10[i], A10[i], C10[i]) for i in range(size)])
        ok = np.isin(flags, DAQP_FEASIBLE)
        ours_ok = np.asarray(ours_status(U10, A10, C10)) != int(FilterStatus.INFEASIBLE)
        res = {"n": size, "feasible": int(ok.sum()), "agree": int((ok == ours_ok).sum())}
        for name, sel in (("feas", ok), ("infeas", ~ok)):
            arrays = (U10[sel], A10[sel], C10[sel])
            res[name + "_n"] = int(sel.sum())
            if sel.sum() == 0:
                res["ours_" + name] = res["daqp_" + name] = (float("nan"), float("nan"))
                continue
            res["ours_" + name] = scan_time(
                lambda u, a, c: solve_qp(u, jnp.ones(4), a, c, lo, hi).u, *arrays)
            res["daqp_" + name] = daqp10_time(*arrays)
        return res

    out["built"] = qp10_set(True, n)
    out["random"] = qp10_set(False, min(n, 20000))
    return out


def _us(pair):
    return f"{pair[0]:.2f} us (CPU {pair[1]:.2f})"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="shorter runs (CI smoke)")
    ap.add_argument("--compile-only", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--batch-child", nargs=3, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.batch_child is not None:
        return batch_child(int(args.batch_child[0]), float(args.batch_child[1]),
                           int(args.batch_child[2]))
    if args.compile_only is not None:
        _pin(0)
        compile_only(args.compile_only)
        return 0
    print_load("before")
    _pin(0)  # "one closed-loop step on one core"
    duration = 30.0 if args.quick else 300.0
    print(f"jax {jax.__version__}, devices {jax.devices()}, persistent cache {os.environ['BARRIERPLAN_JAX_CACHE']}")
    cl = bench_closed_loop(duration)
    warm = subprocess.run([sys.executable, __file__, "--compile-only", str(duration)],
                          capture_output=True, text=True, env=os.environ.copy())
    try:
        warm_wall, warm_cpu = (float(x) for x in warm.stdout.strip().splitlines()[-1].split())
    except (IndexError, ValueError):
        warm_wall = warm_cpu = float("nan")
    print(f"compile (cold cache): {cl['compile_wall']:.2f} s; with the warm persistent cache "
          f"(new process): {warm_wall:.2f} s")
    print(f"  compile CPU time: cold {cl['compile_cpu']:.2f} s, warm {warm_cpu:.2f} s")
    print(f"closed loop with barrier: {duration:.0f} s at 1 kHz in {cl['run']:.3f} s wall = "
          f"{cl['us_step']:.2f} us/step (target <= 5 us, 300 s in <= 1.5 s); CPU time "
          f"{cl['us_cpu']:.2f} us/step")
    print(f"closed loop, nominal tracker only: {cl['us_nominal']:.2f} us/step "
          f"(CPU {cl['us_nominal_cpu']:.2f} us/step)")
    n_runs = 64 if args.quick else 128
    rate, rate_cpu = bench_batch(n_runs, 2.0 if args.quick else 5.0)
    print(f"batched ({n_runs} runs, simulate_batch: batch-last in chunks of {BATCH_LAST_CHUNK}, one process): {rate / 1e6:.3f} M closed-loop "
          f"steps/s wall, {rate_cpu / 1e6:.3f} M per CPU-second (target >= 1 M/s on 2 cores)")
    b2 = bench_batch_processes(n_runs, 2.0 if args.quick else 5.0)
    _pin(0)
    print(f"batched, 2 processes (one per core) at once: {b2['rate'] / 1e6:.3f} M closed-loop steps/s "
          f"(total steps / one {b2['interval']:.2f} s wall interval covering both, from a common "
          f"start after both compiled; {b2['wall']:.0f} s with compilation)")
    print(f"  per CPU-second (both children's CPU in the interval): {b2['rate_cpu'] / 1e6:.3f} M; "
          f"each child over its own interval: "
          + ", ".join(f"{r / 1e6:.3f} M" for r in b2["each"])
          + f" steps/s; children's CPU with compilation {b2['child_cpu']:.0f} s")
    rp = rotorpy_step_times(300 if args.quick else 2000)
    if rp is not None:
        rp_us, rp_cpu = rp[0] * 1e6, rp[1] * 1e6
        print(f"RotorPy 3.0.0 Multirotor + SE3Control at 1 kHz: {rp_us:.1f} us/step (CPU {rp_cpu:.1f} us/step)")
        print(f"  ratio RotorPy / barrierplan (one step, with barrier + QP): {rp_us / cl['us_step']:.0f}x "
              f"(CPU {rp_cpu / cl['us_cpu']:.0f}x)")
        print(f"  ratio RotorPy / barrierplan batched per drone-step: {rp_us * rate / 1e6:.0f}x "
              f"(CPU {rp_cpu * rate_cpu / 1e6:.0f}x)")
    f = bench_filter(20000 if args.quick else 100000)
    o1, o1b, d1 = f["ours1"], f["ours1b"], f["daqp1"]
    print(f"safety filter, 1 constraint: ours {o1[0] * 1e3:.0f} ns (closed form, in scan) vs daqp {d1[0]:.2f} us "
          f"(Python call) -> {d1[0] / o1[0]:.0f}x; CPU ours {o1[1] * 1e3:.0f} ns, daqp {d1[1]:.2f} us")
    print(f"safety filter, 1 constraint + box: ours {o1b[0] * 1e3:.0f} ns (breakpoints) -> {d1[0] / o1b[0]:.0f}x "
          f"vs daqp 1-constraint; CPU ours {o1b[1] * 1e3:.0f} ns")
    b, r = f["built"], f["random"]
    o10, d10 = b["ours_feas"], b["daqp_feas"]
    print(f"QP, 10 constraints + box: ours {o10[0]:.2f} us (Goldfarb-Idnani, in scan) vs daqp {d10[0]:.2f} us -> "
          f"{d10[0] / o10[0]:.1f}x; CPU ours {o10[1]:.2f} us, daqp {d10[1]:.2f} us")
    print(f"  on {b['feas_n']} instances that daqp solved, of {b['n']} built feasible around an "
          f"interior point ({b['infeas_n']} daqp did not solve"
          + (f": ours {_us(b['ours_infeas'])}, daqp {_us(b['daqp_infeas'])}" if b["infeas_n"] else "")
          + f"); ours and daqp agree on feasibility for {b['agree']}/{b['n']}")
    print(f"QP, 10 constraints + box, infeasible (daqp's verdict) among {r['n']} random draws "
          f"(c ~ N(0, 1)): {r['infeas_n']} infeasible, {r['feas_n']} feasible; on the infeasible: "
          f"ours {_us(r['ours_infeas'])} vs daqp {_us(r['daqp_infeas'])}; on the feasible: "
          f"ours {_us(r['ours_feas'])} vs daqp {_us(r['daqp_feas'])}; ours and daqp agree on "
          f"feasibility for {r['agree']}/{r['n']}")
    print_load("after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
