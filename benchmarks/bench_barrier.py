"""The barrier's h1 and Lie derivatives: closed form against nested autodiff, A/B in one run.

    .venv/bin/python benchmarks/bench_barrier.py [--quick]

Prints, each by CPU time with the load average before and after:

1. ``barrier_constraint`` (h1 of eq. 14, its Lie derivatives and the QP row) vmapped over 64
   runs, ns per drone-step, closed form and autodiff alternating in one process;
2. the kernels of the flight's compiled loop with each, counted in XLA's optimised HLO
   (top-level instructions of the entry computation and of every while body and branch it
   reaches, each once: what the CPU runtime dispatches);
3. one 300 s flight at 1 kHz (three waypoints, the paper's gust), µs per step: one child
   process per form, alternating (a jitted loop is traced once per process, so the form
   is chosen before the first trace: ``--child autodiff`` points
   ``barriers.quadrotor.h1_lie_derivatives`` at the autodiff form).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile

if __name__ == "__main__" and "BARRIERPLAN_JAX_CACHE" not in os.environ:
    os.environ["BARRIERPLAN_JAX_CACHE"] = tempfile.mkdtemp(prefix="bench_barrier_cache_")

import numpy as np  # noqa: E402
from timing import Clock, print_load  # noqa: E402

from barrierplan._jax import jax, jnp  # noqa: E402
from barrierplan.barriers import quadrotor as bq  # noqa: E402
from barrierplan.barriers.reference import Leg, LocalReference  # noqa: E402
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings  # noqa: E402
from barrierplan.controllers.geometric import TrackerGains  # noqa: E402
from barrierplan.controllers.plants import QuadrotorSystem  # noqa: E402
from barrierplan.systems.disturbances import DisturbanceSet, Gust, WindModel  # noqa: E402
from barrierplan.systems.quadrotor import QuadrotorParams, make_state  # noqa: E402

Q, B, G = QuadrotorParams.paper(), bq.BarrierParams.paper(), TrackerGains.default()
PLANT = QuadrotorSystem(Q, G)
D = DisturbanceSet(30.0)
LEG = Leg(r_from=(5.0, 5.0, 5.0), r_to=(25.0, 8.0, 6.0), t_start=0.0, duration=40.0)
WAYPOINTS = [(5, 5, 5), (25, 8, 6), (25, 25, 8)]
#: h1's Lie derivatives (t, x, barrier, leg, plant) -> LieDerivatives: the shipped dispatcher
#: (closed form for this plant) and the autodiff form it replaced.
FORMS = {"closed": bq.h1_lie_derivatives, "autodiff": bq.autodiff_h1_lie_derivatives}


def _constraint(form: str):
    """``barrier_constraint`` with the given form of h1's Lie derivatives (same QP row)."""
    def one(t, x, local):
        lie = FORMS[form](t, x, B, local, PLANT)
        return lie.lgu, -(B.gamma2 * lie.h + lie.drift_term() + D.robust_term(lie.lgd))

    return one


def bench_vmapped(n_runs: int, steps: int, rounds: int) -> dict:
    """ns per drone-step of the barrier constraint vmapped over ``n_runs``, in a scan of ``steps``."""
    rng = np.random.default_rng(0)
    xs = jnp.asarray(np.concatenate([rng.uniform(4, 6, (n_runs, 3)), rng.normal(0, 1, (n_runs, 3)),
                                     rng.uniform(-0.4, 0.4, (n_runs, 3)), rng.normal(0, 1, (n_runs, 3))], 1))
    ts = jnp.asarray(rng.uniform(0, 40, n_runs))

    def compiled(form):
        step = jax.vmap(_constraint(form))

        def fly(ts, xs):
            def body(acc, k):
                local = jax.vmap(LocalReference.of, (None, 0))(LEG, ts + 1e-3 * k)
                a, c = step(ts + 1e-3 * k, xs + 1e-6 * acc[:, None], local)
                return acc + c + a[:, 0], None
            return jax.lax.scan(body, jnp.zeros(n_runs), jnp.arange(steps, dtype=jnp.float64))[0]

        fn = jax.jit(fly)
        fn(ts, xs).block_until_ready()
        return fn

    fns = {f: compiled(f) for f in FORMS}
    cpu = {f: [] for f in FORMS}
    for _ in range(rounds):
        for f, fn in fns.items():
            with Clock() as c:
                fn(ts, xs).block_until_ready()
            cpu[f].append(c.cpu)
    return {f: float(np.median(v)) / (n_runs * steps) * 1e9 for f, v in cpu.items()}


_SKIP = ("parameter", "constant", "tuple", "get-tuple-element", "bitcast")


def count_kernels(hlo_text: str) -> int:
    """Instructions XLA's CPU runtime dispatches: those of the entry computation and of the
    computations it reaches through conditionals and while loops (not fused computations,
    not reducers); parameters, constants, tuples and bitcasts are not kernels."""
    comps, entry, cur = {}, None, None
    for line in hlo_text.splitlines():
        if line and not line.startswith(" ") and "{" in line and not line.startswith("HloModule"):
            name = line.split(" ")[1] if line.startswith("ENTRY") else line.split(" ")[0]
            entry = name if line.startswith("ENTRY") else entry
            cur = comps.setdefault(name, [])
        elif cur is not None and line.strip() not in ("", "}"):
            cur.append(line)
    seen, total = set(), 0
    todo = [entry]
    while todo:
        c = todo.pop()
        if c in seen:
            continue
        seen.add(c)
        for line in comps[c]:
            m = re.match(r"\s+(?:ROOT )?%\S+ = .+? ([\w-]+)\(", line)
            if not m or m.group(1) in _SKIP:
                continue
            total += 1
            for called in re.findall(r"branch_computations=\{([^}]*)\}", line):
                todo += [n.strip() for n in called.split(",")]
            todo += re.findall(r"(?:true_computation|false_computation|body|condition)=(%[\w.]+)", line)
    return total


def _flight():
    from barrierplan.simulation.simulate import ScheduleSupervisor

    sup = ScheduleSupervisor.from_waypoints(WAYPOINTS, max_speed=1.0, max_acceleration=0.5)
    wind = WindModel(profiles=(Gust.paper(),), bound=30.0)
    return ClosedLoop(PLANT, B, None, FilterSettings(), D), sup, wind, make_state(WAYPOINTS[0])


def loop_kernels(form: str) -> int:
    """Kernels of the flight's compiled loop (all its while bodies and branches) with ``form``."""
    from barrierplan.simulation import simulate as S

    loop, sup, wind, x0 = _flight()
    saved = bq.h1_lie_derivatives
    bq.h1_lie_derivatives = FORMS[form]
    S._COMPILED.clear()  # the loop is traced afresh with this form
    try:
        fn = S._compiled(S._config(loop, 10.0, 0.0), False, False, loop)
        text = fn.jits[0].lower(jnp.asarray(x0), sup, wind, jnp.asarray(1e-3), jnp.asarray(0.0),
                        jnp.asarray(True)).compile().as_text()
    finally:
        bq.h1_lie_derivatives = saved
        S._COMPILED.clear()
    return count_kernels(text)


def flight_child(form: str, duration: float, repeats: int) -> None:
    """Child: fly ``repeats`` times with ``form`` and print the CPU µs per step of each flight."""
    from barrierplan.simulation.simulate import simulate

    bq.h1_lie_derivatives = FORMS[form]
    loop, sup, wind, x0 = _flight()
    simulate(loop, sup, wind, x0, duration)  # compile
    out = []
    for _ in range(repeats):
        with Clock() as c:
            simulate(loop, sup, wind, x0, duration)
        out.append(c.cpu / (duration / 1e-3) * 1e6)
    print(" ".join(f"{v:.3f}" for v in out))


def bench_flights(duration: float, rounds: int, repeats: int) -> dict:
    """Median CPU µs per step of the flight, per form, from alternating child processes."""
    got = {f: [] for f in FORMS}
    env = dict(os.environ)
    for _ in range(rounds):
        for f in FORMS:
            out = subprocess.run([sys.executable, __file__, "--child", f, "--duration", str(duration),
                                  "--repeats", str(repeats)], capture_output=True, text=True, env=env,
                                 check=True).stdout.split()
            got[f] += [float(v) for v in out]
    return {f: (float(np.median(v)), v) for f, v in got.items()}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--child", choices=sorted(FORMS))
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if args.child:
        flight_child(args.child, args.duration, args.repeats)
        return 0
    print_load("before")
    ns = bench_vmapped(64, 200 if args.quick else 1000, 3 if args.quick else 7)
    print(f"1. barrier constraint vmapped over 64 runs, ns per drone-step (CPU; the local reference "
          f"included): closed form {ns['closed']:.0f}, autodiff "
          f"{ns['autodiff']:.0f} -> {ns['autodiff'] / ns['closed']:.2f}x")
    k = {f: loop_kernels(f) for f in FORMS}
    print(f"2. kernels of the flight's compiled loop (every while body and branch once): closed form "
          f"{k['closed']}, autodiff {k['autodiff']}")
    fl = bench_flights(30.0 if args.quick else 300.0, 1 if args.quick else 3, 1 if args.quick else 2)
    print("3. one flight at 1 kHz, CPU us/step (median; each: closed "
          + ", ".join(f"{v:.2f}" for v in fl["closed"][1]) + "; autodiff "
          + ", ".join(f"{v:.2f}" for v in fl["autodiff"][1]) + f"): closed form {fl['closed'][0]:.2f}, "
          f"autodiff {fl['autodiff'][0]:.2f} -> {fl['autodiff'][0] / fl['closed'][0]:.2f}x")
    print_load("after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
