"""The jitted closed loop: the paper's behaviour in a short flight, certificates from raw arrays."""

from dataclasses import replace

import numpy as np
import pytest

from barrierplan._jax import jnp
from barrierplan.barriers.quadrotor import BarrierParams, h0_numpy
from barrierplan.barriers.reference import Leg, reference
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings, Timing
from barrierplan.controllers.geometric import TrackerGains
from barrierplan.controllers.safety_filter import FilterStatus
from barrierplan.errors import ScenarioError
from barrierplan.simulation.simulate import ScheduleSupervisor, simulate, simulate_batch, stack
from barrierplan.simulation.trace import Trace
from barrierplan.systems.disturbances import (
    ConstantWind,
    DisturbanceSet,
    Gust,
    WindModel,
    WorstCase,
)
from barrierplan.systems.quadrotor import QuadrotorParams, make_state

Q, B, G = QuadrotorParams.paper(), BarrierParams.paper(), TrackerGains.default()
LOOP = ClosedLoop(Q, B, G, FilterSettings(), DisturbanceSet(30.0))
GUST = Gust(start=8.0, end=18.0, direction=(-1.0, 0.0, 0.0), amplitude=30.0, rise=1.0)
SUP = ScheduleSupervisor.from_waypoints([(5, 5, 5), (15, 8, 6)], max_speed=1.0, max_acceleration=0.5)


@pytest.fixture(scope="module")
def flights():
    wind = WindModel(profiles=(GUST,), bound=30.0)
    x0 = make_state((5.0, 5.0, 5.0))
    return simulate(LOOP, SUP, wind, x0, 30.0), simulate(LOOP, SUP, wind, x0, 30.0, use_barrier=False)


def test_trace_shapes_and_times(flights):
    tr, _ = flights
    assert len(tr) == 3001 and tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(30.0)
    np.testing.assert_allclose(np.diff(tr.t), 0.01, atol=1e-12)
    assert tr.position.shape == (3001, 3) and tr.u.shape == (3001, 4)
    assert set(np.unique(tr.abstract_state)) == {0, 1}  # the leg, then the hold


def test_logged_h0_is_eq_13_of_the_logged_arrays(flights):
    for tr in flights:
        recomputed = h0_numpy(tr.position, tr.euler, tr.reference, B)
        assert np.abs(recomputed - tr.h0).max() < 1e-9


def test_logged_reference_is_the_schedule(flights):
    tr, _ = flights
    for i in (0, 700, 1500, 2900):
        k = int(tr.abstract_state[i])
        leg = SUP.hold if k == 1 else Leg(*(np.asarray(v)[0] for v in (SUP.legs.r_from, SUP.legs.r_to, SUP.legs.t_start, SUP.legs.duration)))
        np.testing.assert_allclose(tr.reference[i], np.asarray(reference(leg, tr.t[i])), atol=1e-12)


def test_barrier_keeps_the_tube_and_acts_only_when_needed(flights):
    tr, _ = flights
    assert tr.h0.min() >= 0.0 and tr.deviation().max() <= B.epsilon
    assert np.abs(tr.disturbance).max() <= 30.0 + 1e-12
    du = np.abs(tr.u - tr.u_nominal).max(axis=1)
    calm = tr.t < 8.0
    assert du[calm].max() == 0.0 and np.all(tr.filter_status[calm] == FilterStatus.INACTIVE)
    gust = (tr.t >= 8.0) & (tr.t <= 18.0)
    assert du[gust].max() > 0.1 and np.any(tr.filter_status[gust] == FilterStatus.ACTIVE)
    # control is handed back once the wind has stopped
    late = tr.t >= 23.0
    assert du[late].max() == 0.0 and np.all(tr.slack == 0.0)


def test_nominal_tracker_alone_deviates_further(flights):
    tr, nominal = flights
    assert np.all(nominal.filter_status == FilterStatus.INACTIVE)
    np.testing.assert_array_equal(nominal.u, nominal.u_nominal)
    assert nominal.deviation().max() > tr.deviation().max() + 0.3
    # without wind the nominal tracker is adequate (paper, Section IV)
    calm = nominal.t < 8.0
    assert nominal.deviation()[calm].max() < 0.05
    # the 30 N gust pushes the nominal tracker out of the eps = 2 m tube
    assert nominal.deviation().max() > B.epsilon and nominal.h0.min() < 0


def test_npz_round_trip(flights, tmp_path):
    tr, _ = flights
    tr.to_npz(tmp_path / "trace.npz")
    back = Trace.from_npz(tmp_path / "trace.npz")
    for name in ("t", "position", "h0", "u", "abstract_state", "filter_status"):
        np.testing.assert_array_equal(getattr(back, name), getattr(tr, name))
    assert back.abstract_state.dtype == np.int32


def test_worst_case_wind_keeps_h0_up_to_integration_error():
    wind = WindModel(profiles=(WorstCase(amplitude=30.0),), bound=30.0)
    x0 = make_state((0.5, -0.3, 5.2), velocity=(0.4, 0.2, 0.0))
    tr = simulate(LOOP, ScheduleSupervisor.from_waypoints([(0, 0, 5)], max_speed=1.0,
                                                          max_acceleration=1.0), wind, x0, 12.0)
    assert np.abs(tr.disturbance).max() == pytest.approx(30.0)
    assert tr.h0.min() > -1e-3 and tr.h1.min() > -1e-2
    assert np.mean(tr.filter_status == FilterStatus.ACTIVE) > 0.5


def test_batch_equals_single_runs():
    winds = [WindModel(profiles=(ConstantWind((1.0, 0.5, 0.0), a),), bound=30.0) for a in (0.0, 10.0, 25.0)]
    x0s = jnp.stack([make_state((0.2 * i, 0.0, 5.0)) for i in range(3)])
    sup = ScheduleSupervisor.from_waypoints([(0, 0, 5), (4, 0, 5)], max_speed=1.0, max_acceleration=1.0)
    batch = simulate_batch(LOOP, sup, stack(winds), x0s, 3.0)
    assert batch.is_batched and batch.position.shape == (3, 301, 3)
    for i in (0, 2):
        one = simulate(LOOP, sup, winds[i], x0s[i], 3.0)
        np.testing.assert_allclose(batch.select(i).position, one.position, atol=1e-10)
        np.testing.assert_array_equal(batch.select(i).filter_status, one.filter_status)


def test_an_xla_without_the_loops_options_flies_with_its_defaults(monkeypatch):
    # The loop's XLA options are debug options a jaxlib may not have: the flight must still
    # fly (with XLA's defaults), to rounding the same as with them.
    from barrierplan.simulation import simulate as S

    wind = WindModel(profiles=(ConstantWind((1.0, 0.5, 0.0), 10.0),), bound=30.0)
    x0, sup = make_state((0.2, 0.0, 5.0)), SUP
    want = simulate(LOOP, sup, wind, x0, 2.0)
    monkeypatch.setattr(S, "_COMPILED", {})
    monkeypatch.setattr(S, "_XLA_OPTIONS", dict(S._XLA_OPTIONS, xla_cpu_no_such_option_here=True))
    S.compile_ahead(LOOP, sup, wind, x0, 2.0)  # compiling ahead falls back as well
    got = simulate(LOOP, sup, wind, x0, 2.0)
    (fn,) = S._COMPILED.values()
    assert len(fn.jits) == 1  # the options were dropped
    np.testing.assert_allclose(got.position, want.position, atol=1e-12)
    np.testing.assert_array_equal(got.filter_status, want.filter_status)


@pytest.mark.parametrize("kwargs,key", [
    (dict(dt=0.0), "dt"),
    (dict(log_every=10, control_every=3), "log_every"),
    (dict(control_every=0), "control_every"),
])
def test_bad_timing(kwargs, key):
    with pytest.raises(ScenarioError, match=key):
        Timing(**kwargs)


@pytest.mark.parametrize("build,key", [
    (lambda: FilterSettings(lambda_f=0.0), "lambda_f"),
    (lambda: FilterSettings(margin=-1.0), "margin"),
    (lambda: ClosedLoop(Q, B, G, FilterSettings(), 30.0), "disturbance"),
])
def test_bad_closed_loop(build, key):
    with pytest.raises(ScenarioError, match=key):
        build()


def test_bad_flight_arguments():
    with pytest.raises(ScenarioError, match="duration"):
        simulate(LOOP, SUP, WindModel.calm(30.0), make_state((0, 0, 5)), float("nan"))
    with pytest.raises(ScenarioError, match="loop"):
        simulate(Q, SUP, WindModel.calm(30.0), make_state((0, 0, 5)), 1.0)


def _largest_unfused_buffer(hlo_text):
    """Bytes of the largest array produced outside a fusion in an optimized HLO module's text."""
    import re

    itemsize = {"f64": 8, "s64": 8, "u64": 8, "f32": 4, "s32": 4, "u32": 4, "pred": 1, "s8": 1, "u8": 1}
    largest, fused = 0, False
    for line in hlo_text.splitlines():
        if line and not line.startswith(" "):  # a computation's header (or the module's)
            fused = "fused" in line.split("(")[0]
            continue
        m = re.match(r"\s+(?:ROOT )?%\S+ = (\w+)\[([\d,]*)\]", line)
        if fused or not m or m.group(1) not in itemsize or " parameter(" in line or " constant(" in line:
            continue
        n = int(np.prod([int(d) for d in m.group(2).split(",") if d])) if m.group(2) else 1
        largest = max(largest, n * itemsize[m.group(1)])
    return largest


def test_control_update_keeps_every_buffer_small():
    # XLA's CPU runtime runs a computation's kernels in sequence (no dependency graph) only
    # when every buffer is <= 512 bytes; that is a third of a closed-loop step (perf)
    from barrierplan._jax import jax
    from barrierplan.simulation.simulate import _SMALL_BUFFER, _control

    leg = Leg(r_from=(5.0, 5.0, 5.0), r_to=(15.0, 8.0, 6.0), t_start=0.0, duration=12.0)

    def update(t, x):
        return _control(t, x, leg, jnp.int32(0), replace(LOOP, filter=FilterSettings(margin=0.1)),
                        True)

    text = jax.jit(update).lower(0.5, make_state((5.0, 5.0, 5.0))).compile().as_text()
    assert 0 < _largest_unfused_buffer(text) <= _SMALL_BUFFER
