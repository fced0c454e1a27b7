"""Wind profiles and the disturbance box D."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from barrierplan._jax import jax, jnp
from barrierplan.errors import ScenarioError
from barrierplan.systems.disturbances import (
    ConstantWind,
    Gust,
    SinusoidWind,
    Turbulence,
    WindModel,
    WorstCase,
)


def test_paper_gust_shape():
    g = Gust.paper()
    f = jax.jit(lambda t: g.force(t))
    assert [float(f(t)[0]) for t in (0.0, 59.99, 62.0, 70.0, 78.0, 80.01, 100.0)] == [
        0.0, 0.0, -30.0, -30.0, -30.0, 0.0, 0.0]
    assert float(f(61.0)[0]) == pytest.approx(-15.0)
    assert np.all(np.asarray(f(70.0))[1:] == 0.0)


@pytest.mark.parametrize("t", [60.0, 62.0, 78.0, 80.0])
def test_gust_is_smooth_at_its_corners(t):
    # C^1 (in fact C^2): one-sided derivatives agree and vanish at the ramp ends.
    g = Gust.paper()
    df = jax.grad(lambda s: g.force(s)[0])
    assert abs(float(df(t - 1e-7))) < 1e-4 and abs(float(df(t + 1e-7))) < 1e-4


def test_sinusoid_and_constant():
    s = SinusoidWind(direction=(0, 0, 2.0), amplitude=4.0, period=8.0, phase=0.0)
    np.testing.assert_allclose(np.asarray(s.force(2.0)), [0, 0, 4.0], atol=1e-12)
    c = ConstantWind(direction=(3.0, 4.0, 0.0), amplitude=10.0)
    np.testing.assert_allclose(np.asarray(c.force(5.0)), [6.0, 8.0, 0.0])


def test_turbulence_is_seeded_bounded_and_smooth():
    a, b, c = (Turbulence(amplitude=12.0, correlation_time=1.5, seed=s) for s in (4, 4, 5))
    ts = jnp.linspace(0.0, 200.0, 20001)
    fa = np.asarray(jax.vmap(a.force)(ts))
    np.testing.assert_array_equal(fa, np.asarray(jax.vmap(b.force)(ts)))
    assert np.abs(fa - np.asarray(jax.vmap(c.force)(ts))).max() > 1.0
    assert np.abs(fa).max() <= 12.0 and np.abs(fa).max() > 3.0
    # smooth: no jumps between samples 10 ms apart
    assert np.abs(np.diff(fa, axis=0)).max() < 12.0 * 0.01 * 2 * np.pi * 5 / 1.5


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: any(abs(x) > 1e-3 for x in v)))
def test_worst_case_minimises_the_disturbance_term(lgd):
    lgd = jnp.array(lgd)
    d = WorstCase(amplitude=30.0).force(0.0, lgd)
    vertices = [jnp.array(v) * 30.0 for v in itertools.product((-1, 1), repeat=3)]
    assert float(lgd @ d) <= min(float(lgd @ v) for v in vertices) + 1e-12
    assert float(lgd @ d) == pytest.approx(-30.0 * float(jnp.abs(lgd).sum()))


@settings(max_examples=30, deadline=None)
@given(st.floats(0, 80), st.floats(0, 80), st.floats(0, 200), st.floats(1.0, 40.0))
def test_wind_model_stays_in_the_box(a1, a2, t, bound):
    w = WindModel(profiles=(ConstantWind((1.0, -1.0, 0.5), a1), Gust(0.0, 150.0, (-1, 0, 0), a2, 5.0),
                            Turbulence(a1, 2.0, 1), WorstCase(a2)), bound=bound)
    d = np.asarray(w.force(t, jnp.array([0.3, -0.2, 0.1])))
    assert np.all(np.abs(d) <= bound + 1e-12)


def test_empty_wind_is_calm():
    w = WindModel.calm(30.0)
    assert np.asarray(w.force(1.0, jnp.ones(3))).tolist() == [0.0, 0.0, 0.0]
    assert not w.has_worst_case and WindModel((WorstCase(1.0),), 2.0).has_worst_case


@pytest.mark.parametrize("make,key", [
    (lambda: Gust(80.0, 60.0, (-1, 0, 0), 30.0, 2.0), "end"),
    (lambda: Gust(60.0, 80.0, (-1, 0, 0), 30.0, 11.0), "rise"),
    (lambda: Gust(60.0, 80.0, (0, 0, 0), 30.0, 2.0), "direction"),
    (lambda: ConstantWind((1, 0, 0), float("inf")), "amplitude"),
    (lambda: SinusoidWind((1, 0, 0), 1.0, 0.0, 0.0), "period"),
    (lambda: Turbulence(1.0, 2.0, -1), "seed"),
    (lambda: WindModel((), -1.0), "disturbance.bound"),
    (lambda: WindModel(("gust",), 30.0), "wind profile"),
])
def test_bad_wind_names_the_key(make, key):
    with pytest.raises(ScenarioError, match=key):
        make()


@settings(max_examples=8)
@given(st.floats(0.0, 300.0), st.sampled_from([1e-4, 1e-3, 4e-3]), st.integers(0, 2**31 - 1))
def test_stage_forces_match_force_at_the_stage_times(t0, dt, seed):
    # The simulator rotates the turbulence phasors instead of evaluating sines; over 50 steps
    # (more than a logging interval) they must agree with force() to rounding.
    wind = WindModel(profiles=(Gust.paper(), Turbulence(8.0, 2.0, seed),
                               WorstCase(5.0), SinusoidWind((0, 1, 0), 3.0, 7.0, 0.3)), bound=12.0)
    lgd = jnp.array([0.4, -1.0, 0.0])
    state = wind.loop_state(t0, dt)
    worst = 0.0
    for k in range(50):
        t = t0 + k * dt
        stages, state = wind.stage_forces(t, dt, lgd, state)
        for d, s in zip(stages, (t, t + 0.5 * dt, t + dt)):
            worst = max(worst, float(jnp.max(jnp.abs(d - wind.force(s, lgd)))))
            assert bool(jnp.all(jnp.abs(d) <= 12.0))
    assert worst < 1e-11
