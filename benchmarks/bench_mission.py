"""The paper's mission (the built-in scenario), as issue 5 times it, against RotorPy measured in the same run.

    .venv/bin/python benchmarks/bench_mission.py [--quick]

Measures:
1. planning + abstraction + synthesis (target <= 10 s);
2. the 300 s mission flight under the hybrid controller (Theorem 1) after compilation
   (target <= 2 s), with the barrier and with the nominal tracker alone, and its compile time;
3. the whole ``barrierplan run`` in a fresh process, cold (empty persistent compilation cache)
   and warm (target <= 60 s wall including compilation; skipped with --quick);
4. RotorPy's Multirotor + SE3Control stepping the same 300 s at 1 kHz (extrapolated from
   20,000 steps), the peer the ratio is printed against.

Every timed row prints wall and CPU time (a child's CPU: its user + system time); the load
average is printed before and after. Exits 1 if a target is missed (the flight, planning, or
without --quick the cold ``barrierplan run``), else 0.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

if __name__ == "__main__" and "BARRIERPLAN_JAX_CACHE" not in os.environ:
    os.environ["BARRIERPLAN_JAX_CACHE"] = tempfile.mkdtemp(prefix="bench_mission_cache_")

import numpy as np  # noqa: E402
from rotorpy_peer import rotorpy_step_times  # noqa: E402
from timing import Clock, print_load, run_process  # noqa: E402

from barrierplan import pipeline, scenario  # noqa: E402

FLIGHT_TARGET_S, PLAN_TARGET_S, RUN_TARGET_S = 2.0, 10.0, 60.0


def bench_flight(repeats: int) -> dict:
    """Planning (cold, then again), compile, and the flight with and without the barrier:
    wall and CPU seconds of each (flights: medians of ``repeats``), simulated s, best flight s."""
    sc = scenario.builtin()
    with Clock() as plan:
        planned = pipeline.plan(sc)
    with Clock() as replan:
        pipeline.plan(sc)  # again: kernels compiled, leg certificates cached
    if not planned.result.realizable:
        raise SystemExit("the built-in mission is unrealizable: nothing to fly")
    sup, _ = pipeline.hybrid_supervisor(sc, planned)
    duration = sc.duration

    def fly(use_barrier):
        return pipeline._simulate(sc, sup, duration, use_barrier)

    with Clock() as first:
        trace = fly(True)
    times, cpus = [], []
    for _ in range(repeats):
        with Clock() as c:
            fly(True)
        times.append(c.wall)
        cpus.append(c.cpu)
    fly(False)
    nominal, nominal_cpu = [], []
    for _ in range(repeats):
        with Clock() as c:
            fly(False)
        nominal.append(c.wall)
        nominal_cpu.append(c.cpu)
    run, run_cpu = float(np.median(times)), float(np.median(cpus))
    return dict(plan=plan.wall, plan_cpu=plan.cpu, replan=replan.wall, replan_cpu=replan.cpu,
                compile=first.wall - run, compile_cpu=first.cpu - run_cpu, flight=run,
                flight_cpu=run_cpu, nominal=float(np.median(nominal)),
                nominal_cpu=float(np.median(nominal_cpu)),
                simulated=float(trace.t[-1] - trace.t[0]), best=min(times))


def bench_cli(cache_dir: str) -> tuple[float, float]:
    """Wall and CPU seconds of ``barrierplan run --out TMP`` in a fresh process with the given cache."""
    env = dict(os.environ, BARRIERPLAN_JAX_CACHE=cache_dir)
    exe = os.path.join(os.path.dirname(sys.executable), "barrierplan")
    with tempfile.TemporaryDirectory(prefix="bench_mission_out_") as out:
        proc, wall, cpu = run_process([exe, "run", "--out", out], env=env)
    if proc.returncode != 0:
        raise SystemExit(f"barrierplan run exited {proc.returncode}: {proc.stderr[-2000:]}")
    return wall, cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no CLI runs (CI smoke)")
    args = ap.parse_args()
    print_load("before")
    repeats = 2 if args.quick else 5
    r = bench_flight(repeats)
    t_flight, simulated = r["flight"], r["simulated"]
    steps = simulated / 1e-3
    print(f"planning + abstraction + synthesis: {r['plan']:.2f} s with an empty compilation cache, "
          f"{r['replan']:.2f} s a second time in the process (kernels and leg certificates cached) "
          f"(target <= {PLAN_TARGET_S:.0f} s)")
    print(f"  CPU time: {r['plan_cpu']:.2f} s cold, {r['replan_cpu']:.2f} s the second time")
    print(f"mission flight, {simulated:.0f} s at 1 kHz under the hybrid controller: median {t_flight:.3f} s, "
          f"best {r['best']:.3f} s after compilation = {t_flight / steps * 1e6:.2f} us/step "
          f"(target <= {FLIGHT_TARGET_S:.0f} s: {t_flight / FLIGHT_TARGET_S:.2f} of budget); "
          f"compile {r['compile']:.2f} s")
    print(f"  CPU time: median flight {r['flight_cpu']:.3f} s = {r['flight_cpu'] / steps * 1e6:.2f} us/step; "
          f"compile {r['compile_cpu']:.2f} s")
    print(f"  nominal tracker alone: {r['nominal']:.3f} s (CPU {r['nominal_cpu']:.3f} s)")
    rp = rotorpy_step_times(2_000 if args.quick else 20_000)
    if rp is not None:
        print(f"RotorPy 3.0.0 Multirotor + SE3Control, the same {simulated:.0f} s: {rp[0] * steps:.1f} s "
              f"(extrapolated) -> ratio RotorPy / barrierplan {rp[0] * steps / t_flight:.0f}x")
        print(f"  CPU time: {rp[1] * steps:.1f} s (extrapolated) -> ratio "
              f"{rp[1] * steps / r['flight_cpu']:.0f}x")
    ok = t_flight <= FLIGHT_TARGET_S and r["plan"] <= PLAN_TARGET_S
    if not args.quick:
        cold, cold_cpu = bench_cli(tempfile.mkdtemp(prefix="bench_mission_cold_"))
        warm_cache = tempfile.mkdtemp(prefix="bench_mission_warm_")
        bench_cli(warm_cache)
        warm, warm_cpu = bench_cli(warm_cache)
        print(f"barrierplan run (whole command, fresh process): cold cache {cold:.1f} s, warm cache {warm:.1f} s "
              f"(target <= {RUN_TARGET_S:.0f} s: {cold / RUN_TARGET_S:.2f} of budget cold)")
        print(f"  CPU time of the process: cold cache {cold_cpu:.1f} s, warm cache {warm_cpu:.1f} s")
        ok = ok and cold <= RUN_TARGET_S
    print_load("after")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
