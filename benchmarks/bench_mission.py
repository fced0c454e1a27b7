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
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

if __name__ == "__main__" and "BARRIERPLAN_JAX_CACHE" not in os.environ:
    os.environ["BARRIERPLAN_JAX_CACHE"] = tempfile.mkdtemp(prefix="bench_mission_cache_")

import numpy as np  # noqa: E402
from rotorpy_peer import rotorpy_seconds_per_step  # noqa: E402

from barrierplan import pipeline, scenario  # noqa: E402

FLIGHT_TARGET_S, PLAN_TARGET_S, RUN_TARGET_S = 2.0, 10.0, 60.0


def bench_flight(repeats: int):
    """Return (plan s cold, plan s compiled, compile s, flight s with barrier, flight s nominal, simulated s, best s)."""
    sc = scenario.builtin()
    t0 = time.perf_counter()
    planned = pipeline.plan(sc)
    t_plan = time.perf_counter() - t0
    t0 = time.perf_counter()
    pipeline.plan(sc)  # again: kernels compiled, leg certificates cached
    t_replan = time.perf_counter() - t0
    if not planned.result.realizable:
        raise SystemExit("the built-in mission is unrealizable: nothing to fly")
    sup, _ = pipeline.hybrid_supervisor(sc, planned)
    duration = sc.duration

    def fly(use_barrier):
        return pipeline._simulate(sc, sup, duration, use_barrier)

    t0 = time.perf_counter()
    trace = fly(True)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fly(True)
        times.append(time.perf_counter() - t0)
    fly(False)
    nominal = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fly(False)
        nominal.append(time.perf_counter() - t0)
    run = float(np.median(times))
    return (t_plan, t_replan, first - run, run, float(np.median(nominal)),
            float(trace.t[-1] - trace.t[0]), min(times))


def bench_cli(cache_dir: str) -> float:
    """Wall seconds of ``barrierplan run --out TMP`` in a fresh process with the given cache."""
    env = dict(os.environ, BARRIERPLAN_JAX_CACHE=cache_dir)
    exe = os.path.join(os.path.dirname(sys.executable), "barrierplan")
    with tempfile.TemporaryDirectory(prefix="bench_mission_out_") as out:
        t0 = time.perf_counter()
        proc = subprocess.run([exe, "run", "--out", out], env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"barrierplan run exited {proc.returncode}: {proc.stderr[-2000:]}")
    return wall


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no CLI runs (CI smoke)")
    args = ap.parse_args()
    repeats = 2 if args.quick else 5
    t_plan, t_replan, t_compile, t_flight, t_nominal, simulated, t_best = bench_flight(repeats)
    steps = simulated / 1e-3
    print(f"planning + abstraction + synthesis: {t_plan:.2f} s with an empty compilation cache, "
          f"{t_replan:.2f} s a second time in the process (kernels and leg certificates cached) "
          f"(target <= {PLAN_TARGET_S:.0f} s)")
    print(f"mission flight, {simulated:.0f} s at 1 kHz under the hybrid controller: median {t_flight:.3f} s, "
          f"best {t_best:.3f} s after compilation = {t_flight / steps * 1e6:.2f} us/step "
          f"(target <= {FLIGHT_TARGET_S:.0f} s: {t_flight / FLIGHT_TARGET_S:.2f} of budget); "
          f"compile {t_compile:.2f} s")
    print(f"  nominal tracker alone: {t_nominal:.3f} s")
    rp = rotorpy_seconds_per_step(2_000 if args.quick else 20_000)
    if rp is not None:
        print(f"RotorPy 3.0.0 Multirotor + SE3Control, the same {simulated:.0f} s: {rp * steps:.1f} s "
              f"(extrapolated) -> ratio RotorPy / barrierplan {rp * steps / t_flight:.0f}x")
    ok = t_flight <= FLIGHT_TARGET_S and t_plan <= PLAN_TARGET_S
    if not args.quick:
        cold = bench_cli(tempfile.mkdtemp(prefix="bench_mission_cold_"))
        warm_cache = tempfile.mkdtemp(prefix="bench_mission_warm_")
        bench_cli(warm_cache)
        warm = bench_cli(warm_cache)
        print(f"barrierplan run (whole command, fresh process): cold cache {cold:.1f} s, warm cache {warm:.1f} s "
              f"(target <= {RUN_TARGET_S:.0f} s: {cold / RUN_TARGET_S:.2f} of budget cold)")
        ok = ok and cold <= RUN_TARGET_S
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
