"""The batch-last layout: the step's own functions broadcast over a trailing batch axis, and a
batch flown that way (:func:`simulate_batch_last`) equals the single flights."""

from dataclasses import dataclass

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan.barriers.quadrotor import BarrierParams, barrier_constraint
from barrierplan.barriers.reference import Leg, LocalReference
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings
from barrierplan.controllers.geometric import TrackerGains
from barrierplan.controllers.hybrid import build_supervisor
from barrierplan.controllers.safety_filter import filter_input
from barrierplan.errors import ScenarioError
from barrierplan.simulation.simulate import (
    BatchLast,
    ScheduleSupervisor,
    simulate,
    simulate_batch,
    simulate_batch_last,
    simulate_batch_last_reduced,
    simulate_batch_vmapped,
    stack,
)
from barrierplan.systems import quadrotor as quad
from barrierplan.systems.disturbances import (
    ConstantWind,
    DisturbanceSet,
    Gust,
    SinusoidWind,
    Turbulence,
    WindModel,
    WorstCase,
)
from barrierplan.systems.quadrotor import QuadrotorParams, make_state

Q, B, G = QuadrotorParams.paper(), BarrierParams.paper(), TrackerGains.default()
LOOP = ClosedLoop(Q, B, G, FilterSettings(margin=0.1), DisturbanceSet(30.0))
RUNS = 5
COMPARED = ("h0", "h1", "u", "u_nominal", "position", "velocity", "euler", "omega", "disturbance",
            "reference", "slack", "abstract_state", "filter_status", "t")


def _states(rng, n):
    x = rng.normal(size=(n, 12)) * np.array([2, 2, 2, 1, 1, 1, 0.3, 0.3, 2.0, 3, 3, 3])
    return x + np.array([0, 0, 5.0] + [0.0] * 9)


def _columns(tree, b):
    """Run b of a batch-last pytree (the trailing axis)."""
    return jax.tree_util.tree_map(lambda a: np.asarray(a)[..., b], tree)


def _close(batched, single, b):
    for got, want in zip(jax.tree_util.tree_leaves(_columns(batched, b)), jax.tree_util.tree_leaves(single)):
        np.testing.assert_allclose(got, np.asarray(want), rtol=1e-13, atol=1e-13)


def _winds(n):
    """The campaign's five profiles, with different amplitudes per run (one pytree structure)."""
    out = []
    for i in range(n):
        out.append(WindModel(profiles=(
            Turbulence(amplitude=4.0 + i, correlation_time=1.0 + 0.3 * i, seed=i),
            Gust(start=0.5, end=2.5, direction=(-1.0, 0.2 * i, 0.0), amplitude=5.0 * i, rise=0.4),
            SinusoidWind(direction=(0.0, 1.0, 0.1), amplitude=2.0 + i, period=1.5, phase=0.3 * i),
            ConstantWind(direction=(1.0, 1.0, 0.0), amplitude=3.0 * (i % 2)),
            WorstCase(amplitude=10.0 * (i % 3 == 0)),
        ), bound=30.0))
    return out


def _batch_last(tree):
    return jax.tree_util.tree_map(lambda a: jnp.moveaxis(jnp.asarray(a), 0, -1), tree)


def test_the_step_functions_broadcast_over_a_trailing_batch_axis():
    rng = np.random.default_rng(3)
    xs = _states(rng, RUNS)
    us = rng.normal(size=(RUNS, 4)) * np.array([5.0, 0.1, 0.1, 0.1]) + np.array([49.0, 0, 0, 0])
    ds = rng.uniform(-30, 30, (RUNS, 3))
    legs = [Leg(r_from=rng.uniform(-1, 1, 3), r_to=rng.uniform(-1, 1, 3) + (0, 0, 5), t_start=0.2 * i,
                duration=1.0 + i) for i in range(RUNS)]
    t = jnp.asarray(0.7)
    X, U, D = jnp.asarray(xs.T), jnp.asarray(us.T), jnp.asarray(ds.T)
    legs_bl = _batch_last(stack(legs))
    local = LocalReference.of(legs_bl, t)
    plant = LOOP.plant
    batched = dict(
        dynamics=quad.dynamics(X, U, D, Q),
        rk4=quad.rk4(X, U, D, 0.5 * D, -D, 1e-3, Q),
        local=(local.r0, local.v0, local.a0),
        track=plant.track(t, X, local),
        constraint=barrier_constraint(t, X, B, local, plant, LOOP.disturbance),
    )
    a, c, _ = batched["constraint"]
    batched["filter"] = filter_input(batched["track"], a, c + 0.1, weights=plant.qp_weights(2.0))
    for b in range(RUNS):
        x, u, d = jnp.asarray(xs[b]), jnp.asarray(us[b]), jnp.asarray(ds[b])
        loc = LocalReference.of(legs[b], t)
        a1, c1, lie1 = barrier_constraint(t, x, B, loc, plant, LOOP.disturbance)
        single = dict(
            dynamics=quad.dynamics(x, u, d, Q),
            rk4=quad.rk4(x, u, d, 0.5 * d, -d, 1e-3, Q),
            local=(loc.r0, loc.v0, loc.a0),
            track=plant.track(t, x, loc),
            constraint=(a1, c1, lie1),
            filter=filter_input(plant.track(t, x, loc), a1, c1 + 0.1, weights=plant.qp_weights(2.0)),
        )
        for key in single:
            _close(batched[key], single[key], b)


def test_the_wind_broadcasts_over_a_trailing_batch_axis():
    winds = _winds(RUNS)
    model = _batch_last(stack(winds))
    lgd = jnp.asarray(np.random.default_rng(1).normal(size=(3, RUNS)))
    t, dt = jnp.asarray(1.3), 1e-3

    @jax.jit  # as in the loop: a batched amplitude is validated only when concrete
    def batched(model, lgd, t):
        forces, state = model.stage_forces(t, dt, lgd, model.loop_state(t, dt))
        return forces, state, model.reanchor(t + dt, state), model.force(t, lgd)

    forces, state, again, force = batched(model, lgd, t)
    robust = LOOP.disturbance.robust_term(lgd)
    for b, w in enumerate(winds):
        f1, s1 = w.stage_forces(t, dt, lgd[:, b], w.loop_state(t, dt))
        _close(forces, f1, b)
        _close(state, s1, b)
        _close(again, w.reanchor(t + dt, s1), b)
        _close(robust, LOOP.disturbance.robust_term(lgd[:, b]), b)
        _close(force, w.force(t, lgd[:, b]), b)


def _x0s(n):
    return jnp.stack([make_state((0.3 * np.sin(i), -0.2 * i, 5.0 + 0.1 * i), velocity=(0.2, -0.1 * i, 0.0))
                      for i in range(n)])


def _assert_same_flights(batch, singles, tol):
    for b, one in enumerate(singles):
        run = batch.select(b)
        for name in COMPARED:
            np.testing.assert_allclose(np.asarray(getattr(run, name), float), np.asarray(getattr(one, name), float),
                                       rtol=0, atol=tol, err_msg=name)


@pytest.mark.parametrize("chunk", [2, 8])
def test_a_batch_last_batch_equals_the_single_flights(chunk):
    """Chunks of 2 (three chunks, the last padded) and one chunk of 8 (> the batch)."""
    winds = _winds(RUNS)
    x0s = _x0s(RUNS)
    sup = ScheduleSupervisor.from_waypoints([(0, 0, 5), (3, 1, 5.5)], max_speed=2.0, max_acceleration=1.5)
    batch = simulate_batch_last(LOOP, sup, stack(winds), x0s, 3.0, BatchLast(chunk=chunk))
    assert batch.is_batched and batch.position.shape == (RUNS, 301, 3) and batch.t.shape == (RUNS, 301)
    singles = [simulate(LOOP, sup, winds[b], x0s[b], 3.0) for b in range(RUNS)]
    _assert_same_flights(batch, singles, 1e-9)
    assert np.any(batch.filter_status == 1)  # the worst-case runs make the filter act


@dataclass(frozen=True)
class Box:
    lower: tuple
    upper: tuple
    labels: tuple
    kind: str = "box"


def _hybrid():
    """Two states flying back and forth across the boundary of two labelled boxes (events in flight)."""
    system = {"states": ["s0", "s1"], "inputs": ["go"], "initial": ["s0"],
              "transitions": [["s0", "go", "s1"], ["s1", "go", "s0"]],
              "labels": {"s0": [["a"], ["b"]], "s1": [["a"], ["b"]]}}
    policy = {"memory": ["m"], "initial_memory": "m", "decide": [["m", "s0", "go", "m"], ["m", "s1", "go", "m"]],
              "observe": [["m", ["a"], "m"], ["m", ["b"], "m"]]}
    legs = {"r_from": [(-0.5, 0, 5), (0.5, 0, 5)], "r_to": [(0.5, 0, 5), (-0.5, 0, 5)], "duration": [0.9, 1.1]}
    boxes = [Box((-9, -9, 0), (0, 9, 9), ("a",)), Box((0, -9, 0), (9, 9, 9), ("b",))]
    return build_supervisor(system, legs, policy, boxes)[0]


def test_a_batch_last_batch_of_the_hybrid_controller_equals_the_single_flights():
    sup = _hybrid()
    winds = _winds(3)
    x0s = _x0s(3) - jnp.asarray([0.5, 0, 0] + [0.0] * 9)
    batch = simulate_batch_last(LOOP, sup, stack(winds), x0s, 3.0, BatchLast(chunk=2))
    vmapped = simulate_batch_vmapped(LOOP, sup, stack(winds), x0s, 3.0)
    singles = [simulate(LOOP, sup, winds[b], x0s[b], 3.0) for b in range(3)]
    _assert_same_flights(batch, singles, 1e-9)
    _assert_same_flights(batch, [vmapped.select(b) for b in range(3)], 1e-9)
    assert len(np.unique(batch.abstract_state)) == 2  # both legs flown: transitions happened


def test_a_batch_last_batch_with_a_batched_supervisor():
    sups = [ScheduleSupervisor.from_waypoints([(0, 0, 5), (1.0 + i, 0, 5)], max_speed=1.0, max_acceleration=1.0)
            for i in range(3)]
    winds = _winds(3)
    x0s = _x0s(3)
    batch = simulate_batch_last(LOOP, stack(sups), stack(winds), x0s, 2.0, BatchLast(chunk=4, batch_supervisor=True))
    singles = [simulate(LOOP, sups[b], winds[b], x0s[b], 2.0) for b in range(3)]
    _assert_same_flights(batch, singles, 1e-9)


@pytest.mark.parametrize("chunk", [0, -3, 2.0, True, "64"])
def test_bad_chunk(chunk):
    with pytest.raises(ScenarioError, match="chunk"):
        BatchLast(chunk=chunk)


def test_bad_batch_last_arguments():
    sup = ScheduleSupervisor.from_waypoints([(0, 0, 5)], max_speed=1.0, max_acceleration=1.0)
    winds, x0s = stack(_winds(2)), _x0s(2)
    with pytest.raises(ScenarioError, match="BatchLast"):
        simulate_batch_last(LOOP, sup, winds, x0s, 0.1, dict(chunk=2))
    with pytest.raises(ScenarioError, match="shared"):
        simulate_batch_last_reduced(LOOP, sup, winds, x0s, 0.1, _Folds(), BatchLast(batch_supervisor=True))
    with pytest.raises(ScenarioError, match=r"simulate_batch: x0 must have shape \(B, 12\)"):
        simulate_batch_last(LOOP, sup, winds, x0s[0], 0.1)


def test_an_xla_without_the_batch_last_options_gets_its_default_compile(monkeypatch):
    from barrierplan.simulation import simulate as sim

    sup = ScheduleSupervisor.from_waypoints([(0, 0, 5)], max_speed=1.0, max_acceleration=1.0)
    winds, x0s = stack(_winds(2)), _x0s(2)
    want = simulate_batch_last(LOOP, sup, winds, x0s, 0.2, BatchLast(chunk=2))
    monkeypatch.setattr(sim, "_COMPILED", {})
    monkeypatch.setattr(sim, "_BATCH_LAST_XLA_OPTIONS", {"xla_cpu_no_such_option_here": True})
    got = simulate_batch_last(LOOP, sup, winds, x0s, 0.2, BatchLast(chunk=2))
    np.testing.assert_array_equal(got.u, want.u)


class _Folds:
    """A small reducer: min h0, its time, the sum of u, the last mode (one run's samples at a time)."""

    def init(self):
        return dict(min_h0=jnp.inf, t_min=0.0, sum_u=jnp.zeros(4), mode=jnp.int32(0))

    def update(self, s, rec):
        lower = rec["h0"] < s["min_h0"]
        return dict(min_h0=jnp.where(lower, rec["h0"], s["min_h0"]), t_min=jnp.where(lower, rec["t"], s["t_min"]),
                    sum_u=s["sum_u"] + rec["u"], mode=rec["abstract_state"])

    def finish(self, s):
        return s

    def key(self):
        return ("test-folds",)


def test_a_reduced_batch_last_batch_folds_each_runs_own_samples():
    from barrierplan.simulation.simulate import simulate_batch_reduced

    sup = _hybrid()
    winds, x0s = _winds(3), _x0s(3) - jnp.asarray([0.5, 0, 0] + [0.0] * 9)
    got = simulate_batch_last_reduced(LOOP, sup, stack(winds), x0s, 2.0, _Folds(), BatchLast(chunk=2))
    vmapped = simulate_batch_reduced(LOOP, sup, stack(winds), x0s, 2.0, _Folds())
    for b in range(3):
        one = simulate(LOOP, sup, winds[b], x0s[b], 2.0)
        k = int(np.argmin(one.h0))
        want = dict(min_h0=one.h0[k], t_min=one.t[k], sum_u=one.u.sum(axis=0), mode=one.abstract_state[-1])
        for name, value in want.items():
            np.testing.assert_allclose(got[name][b], value, rtol=0, atol=1e-9, err_msg=name)
            np.testing.assert_allclose(got[name][b], vmapped[name][b], rtol=0, atol=1e-9, err_msg=name)


def test_simulate_batch_flies_batch_last():
    sup = ScheduleSupervisor.from_waypoints([(0, 0, 5), (2, 0, 5)], max_speed=1.0, max_acceleration=1.0)
    winds, x0s = stack(_winds(3)), _x0s(3)
    got = simulate_batch(LOOP, sup, winds, x0s, 1.0)
    want = simulate_batch_last(LOOP, sup, winds, x0s, 1.0)
    for name in COMPARED:
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)


class _OneStatePlant:
    """A System written for one state (n,), as users write them: components concatenated."""

    @staticmethod
    def make():
        from barrierplan._pytree import pytree_dataclass
        from barrierplan.systems.protocol import SystemBase

        @pytree_dataclass
        class Drag(SystemBase):
            mass: float = 1.0
            state_dim, input_dim = 6, 3
            input_labels = ("$F_x$ [N]", "$F_y$ [N]", "$F_z$ [N]")

            def drift(self, x):
                return jnp.concatenate([x[3:6], -0.5 / self.mass * x[3:6]])

            def input_matrix(self, x):
                return jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3) / self.mass])

            def disturbance_matrix(self, x):
                return self.input_matrix(x)

            def track(self, t, x, local):
                from barrierplan.barriers.reference import reference_derivatives

                r0, v0, a0 = reference_derivatives(local, t)
                return -2.0 * (x[:3] - r0) - 2.8 * (x[3:6] - v0) + self.mass * a0

        return Drag()


@pytest.mark.parametrize("which", ["double_integrator", "user"])
def test_a_plant_that_does_not_broadcast_is_flown_vmapped(which):
    # batch-last, a plant written for one state fails (the double integrator's trace fields)
    # or mixes the runs (a user's concatenate); simulate_batch vmaps it instead, and the
    # batch-last functions refuse it with the way out
    from dataclasses import replace
    from pathlib import Path

    from barrierplan import scenario
    from barrierplan.pipeline import hover_state

    loop = scenario.load(Path(__file__).parents[2] / "examples" / "point_mass.toml").closed_loop()
    if which == "user":
        loop = replace(loop, plant=_OneStatePlant.make())
    plant = loop.plant
    sup = ScheduleSupervisor.from_waypoints([(1, 1, 2), (3, 1, 2.5)], max_speed=1.0, max_acceleration=1.0)
    n = 3  # as many runs as components: the case where mixing them would go unnoticed by shapes
    winds = [WindModel(profiles=(ConstantWind((1.0, 0.5 * i, 0.0), 0.5 + i),), bound=2.0) for i in range(n)]
    x0 = jnp.stack([hover_state((1 + 0.05 * i, 1, 2), plant) for i in range(n)])
    got = simulate_batch(loop, sup, stack(winds), x0, 2.0)
    for b in range(n):
        one = simulate(loop, sup, winds[b], x0[b], 2.0)
        np.testing.assert_allclose(got.select(b).position, one.position, atol=1e-10)
        np.testing.assert_allclose(got.select(b).u, one.u, atol=1e-9)
    with pytest.raises(ScenarioError, match="batch_last = True"):
        simulate_batch_last(loop, sup, stack(winds), x0, 2.0)
