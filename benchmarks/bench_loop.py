"""The hybrid controller's loop against RotorPy and crazyflow, measured in the same run (issue #14).

    .venv/bin/python benchmarks/bench_loop.py [--quick] [--rounds N] [--strict]

Prints the three rows of the issue's table, each with the peer measured in this run, the
ratio, the target and PASS/FAIL:

1. one closed-loop step of the hybrid controller on the paper's mission (the built-in
   scenario's plan, 300 s at 1 kHz as ``barrierplan run`` flies it), CPU µs per step, against
   RotorPy 3.0 Multirotor + SE3Control (target: >= 1000x RotorPy);
2. the same step against crazyflow 0.4.0's bare ``sim.step`` (no barrier, no QP), one drone,
   in a ``lax.scan`` (target: >= 2x faster);
3. batched drone-steps per CPU-second of the campaign's flights (the hybrid controller, the
   campaign's random and worst-case winds, the CBF-QP, the trace logged; 1000 runs by
   ``simulate_batch``, batch-last in chunks of 256) against crazyflow with 1000 worlds (target: >= 1.5x);
   the float64 RK4 of the 12-state model alone over 1000 runs is printed as that row's floor.

Ratios are by CPU time (wall time includes waiting for one of the 2 shared cores; both are
printed). The peers and ours are timed in rounds (default 3), one after the other within a
round, A B A B as the issue measured them; each verdict is the median of the rounds' own
ratios, and every round is printed. crazyflow runs in its own venv as a child process
(``crazyflow_peer.py``; it is skipped with the reason printed when the venv is absent:
``make peers`` creates it). The load average is printed before and after. Exits 0 (targets are printed, not enforced) unless
``--strict`` is given and a measured row fails.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from dataclasses import dataclass, replace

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


def single_timer(sc, sup):
    """Compile the mission's flight; return ``fly() -> (cpu, wall)`` µs per step of one flight."""
    pipeline._simulate(sc, sup, sc.duration, True)  # compile

    def fly():
        with Clock() as c:
            trace = pipeline._simulate(sc, sup, sc.duration, True)
        steps = float(trace.t[-1] - trace.t[0]) / sc.simulation.dt
        return c.cpu / steps * 1e6, c.wall / steps * 1e6

    return fly


def batch_timer(sc, planned, n_runs: int, duration: float):
    """Compile ``n_runs`` campaign flights in one batch; return ``fly() -> (cpu, wall)`` drone-steps per second.

    The runs are the campaign's draws (random and worst-case winds) flown by
    ``simulate_batch`` as ``campaign`` flies a chunk; building the batch's inputs (stacking
    1000 wind models in Python) is done once, outside the timed calls.
    """
    flight, _ = evidence.flight_for(sc, planned, duration=duration)
    spec = C.DrawPlan(runs=n_runs, seed=0, wind="both", chunk=n_runs)
    runs = C.draw_runs(spec, flight, range(n_runs))
    x0 = jnp.asarray(np.array([r.x0 for r in runs], float))
    winds = stack([r.wind.model(flight.bound) for r in runs])
    steps = n_runs * flight.steps_per_run

    def once():
        return jax.block_until_ready(simulate_batch(flight.loop, flight.supervisor, winds, x0,
                                                    float(flight.duration)))

    once()  # compile

    def fly():
        with Clock() as c:
            once()
        return steps / c.cpu, steps / c.wall

    return fly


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


@dataclass(frozen=True)
class Round:
    """One round's measurements, ours and the peers' taken one after the other (NaN: peer absent)."""

    us_cpu: float            # our step, µs CPU (median of the round's flights)
    us_wall: float
    rotorpy_ms_cpu: float    # RotorPy's step, ms CPU
    rotorpy_ms_wall: float
    cf_us_cpu: float         # crazyflow's bare step, one drone, µs CPU
    cf_us_wall: float
    batch_cpu: float         # our batched drone-steps per CPU-second
    batch_wall: float
    cf_batch_cpu: float      # crazyflow's, 1000 worlds
    cf_batch_wall: float

    def ratios(self) -> tuple[float, float, float]:
        """(RotorPy / ours, crazyflow / ours, ours / crazyflow batched), each by CPU."""
        return (self.rotorpy_ms_cpu * 1e3 / self.us_cpu, self.cf_us_cpu / self.us_cpu,
                self.batch_cpu / self.cf_batch_cpu)


def measure_round(single, batch, flights: int, rotorpy_steps: int, cf_steps: int) -> tuple[Round, dict]:
    """Time the peers and ours one after the other, so that a round's ratios share its minute."""
    nan = float("nan")
    cf, why = crazyflow_step_times(steps=cf_steps)
    ours = [single() for _ in range(flights)]
    b_cpu, b_wall = batch()
    rp = rotorpy_step_times(rotorpy_steps)
    c1, c1000 = (cf or {}).get(1), (cf or {}).get(1000)
    row = Round(us_cpu=float(np.median([o[0] for o in ours])), us_wall=float(np.median([o[1] for o in ours])),
                rotorpy_ms_cpu=nan if rp is None else rp[1] * 1e3, rotorpy_ms_wall=nan if rp is None else rp[0] * 1e3,
                cf_us_cpu=nan if c1 is None else c1["us_per_step_cpu"],
                cf_us_wall=nan if c1 is None else c1["us_per_step_wall"],
                batch_cpu=b_cpu, batch_wall=b_wall,
                cf_batch_cpu=nan if c1000 is None else c1000["drone_steps_per_cpu_s"],
                cf_batch_wall=nan if c1000 is None else c1000["drone_steps_per_wall_s"])
    info = dict(why=why, flights=[o[0] for o in ours],
                cf=None if c1 is None else f"{c1['config']}, {c1['dtype']}, jax {c1['jax']}")
    return row, info


def _print_round(k: int, row: Round, info: dict) -> None:
    r = row.ratios()
    print(f"round {k}: ours {row.us_cpu:.2f} us/step CPU (wall {row.us_wall:.2f}; flights "
          + ", ".join(f"{c:.2f}" for c in info["flights"]) + f"), RotorPy {row.rotorpy_ms_cpu:.2f} ms "
          f"(wall {row.rotorpy_ms_wall:.2f}), crazyflow {row.cf_us_cpu:.2f} us (wall {row.cf_us_wall:.2f}); "
          f"batched ours {row.batch_cpu / 1e3:.0f}k/s (wall {row.batch_wall / 1e3:.0f}k), crazyflow "
          f"{row.cf_batch_cpu / 1e3:.0f}k/s (wall {row.cf_batch_wall / 1e3:.0f}k) -> "
          f"{r[0]:.0f}x, {r[1]:.2f}x, {r[2]:.2f}x", flush=True)


def _verdict(ratio: float, target: float) -> str:
    if not np.isfinite(ratio):
        return "SKIPPED"
    return "PASS" if ratio >= target else "FAIL"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="one round, fewer repeats and steps (CI smoke)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of ours and the peers, one after the other")
    ap.add_argument("--strict", action="store_true", help="exit 1 if a measured row fails its target")
    args = ap.parse_args()
    if args.rounds < 1:
        raise SystemExit("bench_loop: --rounds must be at least 1")
    print_load("before")
    sc = scenario.builtin()
    # A larger planner budget that is not hit gives the same plan; the bench should not fail
    # because a compile or a slow minute spent the default one.
    sc = replace(sc, planner=replace(sc.planner, time_budget=max(sc.planner.time_budget, 900.0)))
    planned = pipeline.plan(sc)
    if not planned.result.realizable:
        raise SystemExit("the built-in mission came out unrealizable: nothing to fly")
    sup, _ = pipeline.hybrid_supervisor(sc, planned)
    single = single_timer(sc, sup)
    batch = batch_timer(sc, planned, 1000, 1.0 if args.quick else 2.0)
    rounds, infos = [], []
    # Each round times crazyflow, ours and RotorPy one after the other, and the verdicts are
    # the medians of the rounds' own ratios: on a shared host whose speed drifts over minutes
    # (a flight here 1.5-2.7 us/step within the same hour), a peer timed minutes apart from
    # us would move a ratio by more than the margins these targets are missed or met by.
    for k in range(1 if args.quick else args.rounds):
        row, info = measure_round(single, batch, 2 if args.quick else 3, 2_000 if args.quick else 5_000,
                                  500 if args.quick else 2000)
        rounds.append(row)
        infos.append(info)
        _print_round(k + 1, row, info)
    if infos[0]["cf"] is None:
        print(f"crazyflow: skipped ({infos[0]['why']})")
    floor = bench_rk4_floor(1000, 500 if args.quick else 2000, 1 if args.quick else 3)
    ratios = np.array([r.ratios() for r in rounds])
    med = {name: float(np.median([getattr(r, name) for r in rounds])) for name in Round.__dataclass_fields__}
    paired = [float(np.median(ratios[:, i])) for i in range(3)]
    verdicts = [_verdict(paired[0], ROTORPY_TARGET), _verdict(paired[1], CRAZYFLOW_TARGET),
                _verdict(paired[2], BATCH_TARGET)]
    n = len(rounds)
    print(f"1. hybrid controller, paper's mission (300 s at 1 kHz): {med['us_cpu']:.2f} us/step CPU "
          f"(wall {med['us_wall']:.2f}), median of {n} rounds")
    print(f"   RotorPy 3.0 Multirotor + SE3Control, same rounds: {med['rotorpy_ms_cpu']:.2f} ms/step CPU "
          f"(wall {med['rotorpy_ms_wall']:.2f} ms)")
    print(f"   ratio RotorPy / barrierplan {paired[0]:.0f}x by CPU, median of the rounds' ratios "
          f"(target >= {ROTORPY_TARGET:.0f}x): {verdicts[0]}")
    print(f"2. crazyflow 0.4.0 bare sim.step, one drone ({infos[0]['cf']}), same rounds: "
          f"{med['cf_us_cpu']:.2f} us/step CPU (wall {med['cf_us_wall']:.2f})")
    print(f"   ratio crazyflow / barrierplan {paired[1]:.2f}x by CPU (target >= {CRAZYFLOW_TARGET:.1f}x): "
          f"{verdicts[1]}")
    print(f"3. batched, 1000 campaign flights (hybrid controller, random + worst-case wind, QP, logged): "
          f"{med['batch_cpu'] / 1e3:.0f}k drone-steps per CPU-second (wall {med['batch_wall'] / 1e3:.0f}k/s)")
    print(f"   crazyflow, 1000 worlds, same rounds: {med['cf_batch_cpu'] / 1e3:.0f}k per CPU-second "
          f"(wall {med['cf_batch_wall'] / 1e3:.0f}k/s)")
    print(f"   ratio barrierplan / crazyflow {paired[2]:.2f}x by CPU (target >= {BATCH_TARGET:.1f}x): "
          f"{verdicts[2]}")
    floor_ratio = floor / med["cf_batch_cpu"]
    print(f"   floor: float64 RK4 of the 12-state model alone, 1000 runs vmapped: {floor / 1e3:.0f}k "
          f"drone-steps per CPU-second = {floor_ratio:.2f}x crazyflow")
    print_load("after")
    return 1 if args.strict and "FAIL" in verdicts else 0


if __name__ == "__main__":
    sys.exit(main())
