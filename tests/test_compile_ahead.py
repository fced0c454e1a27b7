"""``run`` compiles its flight ahead (a thread, while planning runs) for padded controller tables.

Padding the hybrid controller's tables must not change a flight, and the loop compiled from
shapes alone must be the one the flight then uses.
"""

import logging
from dataclasses import replace

import numpy as np
import pytest

from barrierplan import pipeline, scenario
from barrierplan._jax import jax, jnp
from barrierplan.controllers import hybrid
from barrierplan.controllers.hybrid import HybridSupervisor, build_supervisor
from barrierplan.controllers.plants import DoubleIntegratorSystem
from barrierplan.simulation.simulate import compile_ahead


def test_table_sizes_are_powers_of_two_from_the_smallest():
    assert hybrid.table_sizes(50, 16, 6, 4) == (64, 16, 8, 8)  # the paper's mission
    assert hybrid.table_sizes(0, 0, 0, 0) == hybrid.TABLE_SIZES
    assert hybrid.table_sizes(64, 17, 9, 100) == (64, 32, 16, 128)
    assert hybrid.table_sizes(65, 16, 8, 8) == (128, 16, 8, 8)


def _points(sc):
    """The centre of each region and of the workspace, and the label set at each."""
    regions = sc.body_regions
    pts = [(np.asarray(r.lower) + np.asarray(r.upper)) / 2 for r in regions]
    pts.append((np.asarray(sc.workspace.lower) + np.asarray(sc.workspace.upper)) / 2)
    sets = [sorted({p for r in regions if np.all((q >= r.lower) & (q <= r.upper)) for p in r.labels})
            for q in pts]
    return np.array(pts), sets


def _tables(rng, sc, n_states=30, n_inputs=3, n_memory=3):
    """Random abstraction and policy over the scenario's regions, with a few gaps past the initial state."""
    _, sets = _points(sc)
    states = [f"s{i}" for i in range(n_states)]
    inputs = [f"u{i}" for i in range(n_inputs)]
    memory = [f"m{i}" for i in range(n_memory)]
    system = {"states": states, "inputs": inputs, "initial": [states[0]],
              "transitions": [[s, u, states[rng.integers(n_states)]] for s in states for u in inputs
                              if s == states[0] or rng.random() > 0.05],
              "labels": {s: sets for s in states}}
    policy = {"memory": memory, "initial_memory": memory[0],
              "decide": [[m, s, inputs[rng.integers(n_inputs)], memory[rng.integers(n_memory)]]
                         for m in memory for s in states if s == states[0] or rng.random() > 0.05],
              "observe": [[m, ls, memory[rng.integers(n_memory)]] for m in memory for ls in sets]}
    legs = {"r_from": rng.uniform(0, 20, (n_states, 3)), "r_to": rng.uniform(0, 20, (n_states, 3)),
            "duration": rng.uniform(0.5, 3.0, n_states)}
    return system, legs, policy


@pytest.mark.parametrize("seed", range(4))
def test_padded_tables_step_exactly_like_the_plans_own(seed):
    sc = scenario.builtin()
    rng = np.random.default_rng(seed)
    sup, _ = build_supervisor(*_tables(rng, sc), sc.body_regions)
    padded = pipeline._pad_supervisor(sup)
    assert padded.successor.shape == (64, 16) and padded.observe_memory.shape == (8, 8)
    times = jnp.asarray(np.cumsum(rng.choice([0.01, 0.1, 0.5], 300)))
    pts, _ = _points(sc)
    points = jnp.asarray(np.repeat(pts[rng.integers(len(pts), size=60)], 5, axis=0))

    @jax.jit
    def fly(s):
        def one(carry, tx):
            carry, leg, mode = s.step(carry, *tx)
            return carry, (leg, mode, carry)
        return jax.lax.scan(one, s.init(), (times, points))[1]

    a, b = fly(sup), fly(padded)
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
        assert np.array_equal(np.asarray(x), np.asarray(y))
    assert len(set(np.asarray(a[1]).tolist())) > 1  # the tables were followed somewhere


def test_tables_the_loop_reads_inside_its_update_are_not_padded():
    sc = scenario.builtin()
    sup, _ = build_supervisor(*_tables(np.random.default_rng(0), sc, n_states=6), sc.body_regions)
    assert pipeline._pad_supervisor(sup) is sup


def _jit_run_compiles(records):
    return sum("XLA compilation of jit(run)" in r.getMessage() for r in records)


def test_a_flight_compiled_ahead_from_shapes_is_not_compiled_again(caplog):
    sc = replace(scenario.builtin().with_plant(DoubleIntegratorSystem(mass=5.0, kx=10.0, kv=14.0)), duration=3.0)
    loop = sc.closed_loop()
    x0 = pipeline.hover_state(sc.start.position, loop.plant)
    caplog.set_level(logging.DEBUG, logger="jax._src.dispatch")
    compile_ahead(loop, HybridSupervisor.shapes(len(sc.body_regions)), sc.wind_model(None), x0, sc.duration)
    assert _jit_run_compiles(caplog.records) == 1
    caplog.clear()
    sup, _ = build_supervisor(*_tables(np.random.default_rng(7), sc), sc.body_regions)
    trace = pipeline._simulate(sc, pipeline._pad_supervisor(sup), sc.duration, True)
    assert _jit_run_compiles(caplog.records) == 0
    # and the padded flight is the plan's own, sample for sample (this one compiles)
    own = pipeline._simulate(sc, sup, sc.duration, True)
    assert _jit_run_compiles(caplog.records) == 1
    for k, v in vars(trace).items():
        assert np.array_equal(np.asarray(v), np.asarray(getattr(own, k)), equal_nan=True), k


def test_building_the_controller_compiles_nothing():
    # Its tables are made in NumPy and transferred: a jnp.asarray or a reshape of a device
    # array compiles one small computation per table shape, which in a cold run waited up to
    # 1.5 s each for the flight's loop compiling beside it. 37 states and 5 inputs: shapes no
    # other test makes, so a compile here cannot hide in the process's cache.
    import io

    sc = scenario.builtin()
    tables = _tables(np.random.default_rng(7), sc, n_states=37, n_inputs=5, n_memory=7)
    log, handler = logging.getLogger("jax"), logging.StreamHandler(io.StringIO())
    log.addHandler(handler)  # jax's loggers do not reach pytest's capture
    try:
        with jax.log_compiles():
            sup, _ = build_supervisor(*tables, sc.body_regions)
    finally:
        log.removeHandler(handler)
    assert "Compiling" not in handler.stream.getvalue(), handler.stream.getvalue()[:400]
    assert sup.successor.shape == (37, 5) and sup.r_from.shape == (37, 3)
    assert isinstance(sup.successor, jax.Array)


def test_the_wait_for_the_flights_compile_does_meanwhile_work_only_while_it_compiles(monkeypatch):
    # Cold cache: the loop still compiles when the plan is done, and the main thread loads the
    # report's modules meanwhile. Warm: the thread has finished and nothing runs early.
    import threading

    release, calls = threading.Event(), []
    ahead = pipeline._FlightAhead(scenario.builtin())
    monkeypatch.setattr(ahead, "_compile", lambda: release.wait(30))
    ahead.start()

    def meanwhile():
        calls.append("compiling")
        release.set()

    ahead.wait(meanwhile=meanwhile)
    assert calls == ["compiling"] and not ahead._thread.is_alive()
    ahead.wait(meanwhile=lambda: calls.append("again"))  # finished: joined at once
    assert calls == ["compiling"]
