"""The hybrid controller's loop against RotorPy and crazyflow, measured in the same run (issue #14).

    .venv/bin/python benchmarks/bench_loop.py [--quick] [--strict]

Prints the three rows of the issue's table, each with the peer measured in this run, the
ratio, the target and PASS/FAIL:

1. one closed-loop step of the hybrid controller on the paper's mission (the built-in
   scenario's plan, 300 s at 1 kHz as ``barrierplan run`` flies it), CPU µs per step, against
   RotorPy 3.0 Multirotor + SE3Control (target: >= 1000x RotorPy);
2. the same step against crazyflow 0.4.0's bare ``sim.step`` (no barrier, no QP), one drone,
   in a ``lax.scan`` (target: >= 2x faster);
3. batched drone-steps per CPU-second of the campaign's flights (the hybrid controller, the
   campaign's random and worst-case winds, the CBF-QP, the trace logged; 1000 runs by
   ``simulate_batch``, 64 per vmap) against crazyflow with 1000 worlds (target: >= 1.5x);
   the float64 RK4 of the 12-state model alone over 1000 runs is printed as that row's floor.

Ratios are by CPU time (wall time includes waiting for one of the 2 shared cores; both are
printed). crazyflow runs in its own venv as a child process (``crazyflow_peer.py``; it is
skipped with the reason printed when the venv is absent: ``make peers`` creates it). The load
average is printed before and after. Exits 0 (targets are printed, not enforced) unless
``--strict`` is given and a measured row fails.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from dataclasses import replace

if __name__ == "__main__" and "BARRIERPLAN_JAX_CACHE" not in os.environ:
    os.environ["BARRIERPLAN_JAX_CACHE"] = tempfile.mkdtemp(prefix="bench_loop_cache_")

import numpy as np  # noqa: E402
from crazyflow_peer import crazyflow_step_times  # noqa: E402
from rotorpy_peer import rotorpy_step_times  # noqa: E402
from timing import Clock, print_load  # noqa: E402

from barrierplan import evidence, pipeline, scenario  # noqa: E402
from barrierplan._jax import jax, jnp  # noqa: E402
from barrierplan.simulation import campaign as C  # noqa: E402
from barrierplan.simulation.simulate import simulate_batch, stack  # noqa: E402

ROTORPY_TARGET, CRAZYFLOW_TARGET, BATCH_TARGET = 1000.0, 2.0, 1.5


def bench_single(sc, sup, repeats: int) -> dict:
    """Median CPU and wall µs per step of the mission's flight under the hybrid controller."""
    pipeline._simulate(sc, sup, sc.duration, True)  # compile
    walls, cpus = [], []
    for _ in range(repeats):
        with Clock() as c:
            trace = pipeline._simulate(sc, sup, sc.duration, True)
        walls.append(c.wall)
        cpus.append(c.cpu)
    steps = float(trace.t[-1] - trace.t[0]) / sc.simulation.dt
    return dict(us_cpu=float(np.median(cpus)) / steps * 1e6, us_wall=float(np.median(walls)) / steps * 1e6,
                steps=steps, cpus=[c / steps * 1e6 for c in cpus])


def bench_batch(sc, planned, n_runs: int, duration: float, repeats: int) -> dict:
    """Drone-steps per CPU-second and per wall second of ``n_runs`` campaign flights in one batch.

    The runs are the campaign's draws (random and worst-case winds) flown by
    ``simulate_batch`` as ``campaign`` flies a chunk; building the batch's inputs (stacking
    1000 wind models in Python) is done once, outside the timed calls.
    """
    flight, _ = evidence.flight_for(sc, planned, duration=duration)
    spec = C.DrawPlan(runs=n_runs, seed=0, wind="both", chunk=n_runs)
    runs = C.draw_runs(spec, flight, range(n_runs))
    x0 = jnp.asarray(np.array([r.x0 for r in runs], float))
    winds = stack([r.wind.model(flight.bound) for r in runs])

    def fly():
        return jax.block_until_ready(simulate_batch(flight.loop, flight.supervisor, winds, x0,
                                                    float(flight.duration)))

    fly()  # compile
    walls, cpus = [], []
    for _ in range(repeats):
        with Clock() as c:
            fly()
        walls.append(c.wall)
        cpus.append(c.cpu)
    steps = n_runs * flight.steps_per_run
    return dict(per_cpu=steps / float(np.median(cpus)), per_wall=steps / float(np.median(walls)))


def bench_rk4_floor(n_runs: int, steps: int, repeats: int) -> float:
    """Drone-steps per CPU-second of the float64 RK4 of the 12-state model alone, vmapped.

    No controller, no wind, no logging: the integrator the closed loop cannot do without,
    over the same number of runs as the batched row (the floor of that row).
    """
    from barrierplan.simulation.simulate import rk4_step
    from barrierplan.systems.quadrotor import QuadrotorParams, make_state

    quad = QuadrotorParams.paper()
    u = jnp.array([quad.mass * quad.gravity, 0.0, 0.0, 0.0])
    x0 = jnp.stack([make_state((0.01 * i, 0.0, 5.0)) for i in range(n_runs)])

    def fly(x):
        return jax.lax.scan(lambda x, _: (rk4_step(x, u, jnp.zeros(3), 0.0, 1e-3, quad), None),
                            x, None, length=steps)[0]

    fn = jax.jit(jax.vmap(fly))
    fn(x0).block_until_ready()
    cpus = []
    for _ in range(repeats):
        with Clock() as c:
            fn(x0).block_until_ready()
        cpus.append(c.cpu)
    return n_runs * steps / float(np.median(cpus))


def _verdict(ratio: float, target: float) -> str:
    if not np.isfinite(ratio):
        return "SKIPPED"
    return "PASS" if ratio >= target else "FAIL"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats and steps (CI smoke)")
    ap.add_argument("--strict", action="store_true", help="exit 1 if a measured row fails its target")
    args = ap.parse_args()
    print_load("before")
    nan = float("nan")
    cf, why = crazyflow_step_times(steps=500 if args.quick else 2000)
    if cf is None:
        print(f"crazyflow: skipped ({why})")
    sc = scenario.builtin()
    # The planner's budget is wall time (60 s); on a loaded machine it can run out before the
    # plan is found. A larger budget that is not hit gives the same plan.
    sc = replace(sc, planner=replace(sc.planner, time_budget=max(sc.planner.time_budget, 900.0)))
    planned = pipeline.plan(sc)
    if not planned.result.realizable:
        raise SystemExit("the built-in mission came out unrealizable: nothing to fly")
    sup, _ = pipeline.hybrid_supervisor(sc, planned)
    one = bench_single(sc, sup, 2 if args.quick else 5)
    batch = bench_batch(sc, planned, 1000, 1.0 if args.quick else 2.0, 1 if args.quick else 3)
    floor = bench_rk4_floor(1000, 500 if args.quick else 2000, 1 if args.quick else 3)
    rp = rotorpy_step_times(2_000 if args.quick else 20_000)
    verdicts = []

    print(f"1. hybrid controller, paper's mission ({one['steps']:.0f} steps at 1 kHz): "
          f"{one['us_cpu']:.2f} us/step CPU (wall {one['us_wall']:.2f}; each flight "
          + ", ".join(f"{c:.2f}" for c in one["cpus"]) + ")")
    if rp is None:
        ratio = nan
    else:
        ratio = rp[1] * 1e6 / one["us_cpu"]
        print(f"   RotorPy 3.0 Multirotor + SE3Control, same run: {rp[1] * 1e3:.2f} ms/step CPU "
              f"(wall {rp[0] * 1e3:.2f} ms)")
    verdicts.append(_verdict(ratio, ROTORPY_TARGET))
    print(f"   ratio RotorPy / barrierplan {ratio:.0f}x by CPU (target >= {ROTORPY_TARGET:.0f}x): {verdicts[-1]}")

    c1 = None if cf is None else cf.get(1)
    ratio = nan if c1 is None else c1["us_per_step_cpu"] / one["us_cpu"]
    if c1 is not None:
        print(f"2. crazyflow 0.4.0 bare sim.step, one drone ({c1['config']}, {c1['dtype']}, jax "
              f"{c1['jax']}), same run: {c1['us_per_step_cpu']:.2f} us/step CPU "
              f"(wall {c1['us_per_step_wall']:.2f})")
        print(f"   wall ratio crazyflow / barrierplan {c1['us_per_step_wall'] / one['us_wall']:.2f}x")
    verdicts.append(_verdict(ratio, CRAZYFLOW_TARGET))
    print(f"   ratio crazyflow / barrierplan {ratio:.2f}x by CPU (target >= {CRAZYFLOW_TARGET:.1f}x): "
          f"{verdicts[-1]}")

    print(f"3. batched, 1000 campaign flights (hybrid controller, random + worst-case wind, QP, logged): "
          f"{batch['per_cpu'] / 1e3:.0f}k drone-steps per CPU-second (wall {batch['per_wall'] / 1e3:.0f}k/s)")
    c1000 = None if cf is None else cf.get(1000)
    ratio = nan if c1000 is None else batch["per_cpu"] / c1000["drone_steps_per_cpu_s"]
    if c1000 is not None:
        print(f"   crazyflow, 1000 worlds, same run: {c1000['drone_steps_per_cpu_s'] / 1e3:.0f}k per "
              f"CPU-second (wall {c1000['drone_steps_per_wall_s'] / 1e3:.0f}k/s)")
    verdicts.append(_verdict(ratio, BATCH_TARGET))
    print(f"   ratio barrierplan / crazyflow {ratio:.2f}x by CPU (target >= {BATCH_TARGET:.1f}x): "
          f"{verdicts[-1]}")
    floor_ratio = nan if c1000 is None else floor / c1000["drone_steps_per_cpu_s"]
    print(f"   floor: float64 RK4 of the 12-state model alone, 1000 runs vmapped: {floor / 1e3:.0f}k "
          f"drone-steps per CPU-second = {floor_ratio:.2f}x crazyflow")
    print_load("after")
    return 1 if args.strict and "FAIL" in verdicts else 0


if __name__ == "__main__":
    sys.exit(main())
