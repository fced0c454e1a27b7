"""Sine and cosine by arithmetic: accuracy against the C library, derivatives, and the hot path free of libm calls."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from barrierplan._jax import jax, jnp
from barrierplan.systems.quadrotor import QuadrotorParams, dynamics, hover_input
from barrierplan.systems.trig import cos, sin, sin_cos

SC = jax.jit(sin_cos)


def _ulps(ours, ref):
    ours, ref = np.asarray(ours), np.asarray(ref)
    return np.abs(ours - ref) / np.spacing(np.maximum(np.abs(ref), np.finfo(float).tiny))


@pytest.mark.parametrize("half_width", [1.0, 10.0, 1e3, 1e6])
def test_within_two_ulp_of_numpy(half_width):
    x = np.random.default_rng(int(half_width)).uniform(-half_width, half_width, 100_000)
    s, c = SC(x)
    assert _ulps(s, np.sin(x)).max() <= 2.0
    assert _ulps(c, np.cos(x)).max() <= 2.0


def test_huge_arguments_error_is_the_arguments_own_rounding():
    x = np.random.default_rng(1).uniform(-1e12, 1e12, 20_000)
    s, c = SC(x)
    eps = np.finfo(float).eps
    assert (np.abs(np.asarray(s) - np.sin(x)) <= 4 * eps * np.abs(x)).all()
    assert (np.abs(np.asarray(c) - np.cos(x)) <= 4 * eps * np.abs(x)).all()


def test_quadrant_boundaries_and_exact_points():
    k = np.arange(-40, 41)
    x = np.concatenate([k * np.pi / 2, k * np.pi / 4, np.nextafter(k * np.pi / 4, np.inf)])
    s, c = SC(x)
    assert np.abs(np.asarray(s) - np.sin(x)).max() <= 4e-16 * max(1.0, np.abs(x).max())
    assert np.abs(np.asarray(c) - np.cos(x)).max() <= 4e-16 * max(1.0, np.abs(x).max())
    assert SC(0.0) == (0.0, 1.0)


def test_non_finite_give_nan_like_libm():
    s, c = SC(jnp.array([np.inf, -np.inf, np.nan]))
    assert np.isnan(np.asarray(s)).all() and np.isnan(np.asarray(c)).all()


@settings(max_examples=60, deadline=None)
@given(st.floats(-50.0, 50.0))
def test_derivatives_of_every_order_stay_exact(x):
    d1 = jax.grad(sin)(x)
    d2 = jax.grad(jax.grad(sin))(x)
    d3 = jax.grad(jax.grad(jax.grad(cos)))(x)
    assert float(d1) == pytest.approx(np.cos(x), abs=1e-15)
    assert float(d2) == pytest.approx(-np.sin(x), abs=1e-15)
    assert float(d3) == pytest.approx(np.sin(x), abs=1e-15)
    _, tangent = jax.jvp(sin_cos, (x,), (2.0,))
    assert np.allclose(tangent, (2 * np.cos(x), -2 * np.sin(x)), rtol=0, atol=1e-15)


def test_batched_and_shaped():
    x = jnp.linspace(-7.0, 7.0, 24).reshape(2, 3, 4)
    s, c = jax.vmap(sin_cos)(x)
    assert s.shape == c.shape == (2, 3, 4)
    assert np.allclose(s * s + c * c, 1.0, rtol=0, atol=4e-16)


def test_quadrotor_dynamics_compile_without_libm_sine():
    # the reason this module exists: XLA lowers stablehlo sine/cosine of f64 to C library calls
    p = QuadrotorParams.paper()
    text = jax.jit(dynamics).lower(jnp.full(12, 0.1), hover_input(p), jnp.zeros(3), p).as_text()
    assert "sine" not in text and "cosine" not in text


def test_library_calls_context_emits_xlas_own_sine():
    from barrierplan.systems.trig import library_calls

    def f(x):
        with library_calls():
            inside = sin_cos(x)
        return inside, sin_cos(x)

    text = jax.jit(f).lower(0.3).as_text()
    assert text.count("stablehlo.sine") == 1 and text.count("stablehlo.cosine") == 1  # the context's pair
    (s1, c1), (s2, c2) = jax.jit(f)(0.3)
    assert abs(float(s1) - float(s2)) <= 2 * np.spacing(float(s1))
