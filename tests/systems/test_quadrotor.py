"""The 12-state model of eq. (12): hand cases, properties, and outside references (SciPy)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from barrierplan._jax import jax, jnp
from barrierplan.errors import ScenarioError
from barrierplan.simulation.simulate import rk4_step
from barrierplan.systems.quadrotor import (
    QuadrotorParams,
    disturbance_matrix,
    drift,
    dynamics,
    euler_rate_matrix,
    euler_rates,
    hover_input,
    input_matrix,
    make_state,
    rk4,
    rotation,
    thrust_axis,
)
from barrierplan.systems.trig import sin_cos

P = QuadrotorParams.paper()
angles = st.floats(-1.2, 1.2)
vals = st.floats(-3.0, 3.0)

_dyn = jax.jit(dynamics)
_affine = jax.jit(lambda x, u, d, p: drift(x, p) + input_matrix(x, p) @ u + disturbance_matrix(x, p) @ d)


def test_table_one():
    assert (P.mass, P.inertia.tolist(), P.gravity) == (5.0, [0.01, 0.01, 0.01], 9.81)


@settings(max_examples=40, deadline=None)
@given(angles, angles, st.floats(-3.1, 3.1))
def test_rotation_is_zyx_euler_of_scipy(phi, theta, psi):
    R = np.asarray(rotation(jnp.array([phi, theta, psi])))
    ref = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
    np.testing.assert_allclose(R, ref, atol=1e-13)
    np.testing.assert_allclose(np.asarray(thrust_axis(jnp.array([phi, theta, psi]))), ref[:, 2], atol=1e-13)


@settings(max_examples=30, deadline=None)
@given(angles, angles, st.floats(-3.1, 3.1), vals, vals, vals)
def test_euler_rates_reproduce_body_rates(phi, theta, psi, p, q, r):
    # d/dt R(xi(t)) with xi' = T(xi) w must equal R [w]x (body rates).
    xi, w = jnp.array([phi, theta, psi]), jnp.array([p, q, r])
    rate = euler_rates(xi, w)
    np.testing.assert_allclose(np.asarray(rate), np.asarray(euler_rate_matrix(xi) @ w), atol=1e-12)
    _, Rdot = jax.jvp(rotation, (xi,), (rate,))
    W = jnp.array([[0.0, -r, q], [r, 0.0, -p], [-q, p, 0.0]])
    np.testing.assert_allclose(np.asarray(Rdot), np.asarray(rotation(xi) @ W), atol=1e-11)


@settings(max_examples=40, deadline=None)
@given(st.lists(vals, min_size=12, max_size=12), st.lists(st.floats(0, 80), min_size=1, max_size=1),
       st.lists(vals, min_size=3, max_size=3), st.lists(st.floats(-30, 30), min_size=3, max_size=3))
def test_dynamics_equals_its_control_affine_form(x, fz, tau, d):
    x = jnp.array(x).at[6:8].set(jnp.clip(jnp.array(x[6:8]), -1.2, 1.2))
    u = jnp.array(fz + tau)
    np.testing.assert_allclose(np.asarray(_dyn(x, u, jnp.array(d), P)),
                               np.asarray(_affine(x, u, jnp.array(d), P)), atol=1e-10)


@pytest.mark.parametrize("position,yaw", [((0, 0, 0), 0.0), ((3.0, -2.0, 7.5), 1.3), ((40, 40, 15), -2.0)])
def test_hover_is_an_equilibrium(position, yaw):
    x = make_state(position, euler=(0.0, 0.0, yaw))
    assert float(jnp.abs(dynamics(x, hover_input(P), jnp.zeros(3), P)).max()) < 1e-12


def test_force_enters_as_acceleration():
    x = make_state((0, 0, 0))
    xdot = dynamics(x, hover_input(P), jnp.array([30.0, 0.0, 0.0]), P)
    np.testing.assert_allclose(np.asarray(xdot[3:6]), [6.0, 0.0, 0.0], atol=1e-12)


def _flow(x0, u, T, dt):
    step = jax.jit(lambda x, t: rk4_step(x, u, jnp.zeros(3), t, dt, P))
    n = int(round(T / dt))
    f = jax.jit(lambda x: jax.lax.fori_loop(0, n, lambda i, y: rk4_step(y, u, jnp.zeros(3), i * dt, dt, P), x))
    del step
    return np.asarray(f(x0))


def _rk4_of_dynamics(x, u, d0, dh, d1, dt):
    """Classical RK4 of ``dynamics``, each stage's sines and cosines computed afresh."""
    k1 = dynamics(x, u, d0, P)
    k2 = dynamics(x + 0.5 * dt * k1, u, dh, P)
    k3 = dynamics(x + 0.5 * dt * k2, u, dh, P)
    k4 = dynamics(x + dt * k3, u, d1, P)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


_rk4_pair = jax.jit(lambda x, u, d0, dh, d1, dt: (rk4(x, u, d0, dh, d1, dt, P), _rk4_of_dynamics(x, u, d0, dh, d1, dt)))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-3.1, 3.1), min_size=3, max_size=3), st.lists(st.floats(-40.0, 40.0), min_size=3, max_size=3),
       st.lists(st.floats(0, 80), min_size=1, max_size=1), st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3))
def test_rk4_with_shifted_trigonometry_equals_rk4_of_dynamics(euler, omega, fz, tau):
    # The stages' sines and cosines by the addition theorems against every stage computed
    # afresh, at body rates up to 40 rad/s (ten times the paper's flights') and a 1 ms step:
    # the same step to rounding.
    x = make_state((1.0, -2.0, 3.0), velocity=(0.5, -1.0, 2.0), euler=euler, omega=omega)
    x = x.at[7].set(jnp.clip(x[7], -1.2, 1.2))
    u, d = jnp.array(fz + tau), jnp.array([3.0, -2.0, 1.0])
    got, ref = _rk4_pair(x, u, d, 2.0 * d, -d, 1e-3)
    got, ref = np.asarray(got), np.asarray(ref)
    assert np.all(np.abs(got - ref) <= 1e-14 * (1 + np.abs(ref))), np.abs(got - ref).max()


def test_shifted_trigonometry_is_exact_to_rounding_for_small_increments():
    from barrierplan.systems.quadrotor import _shifted

    rng = np.random.default_rng(3)
    xi, delta = rng.uniform(-40, 40, 2000), rng.uniform(-0.3, 0.3, 2000)
    s, c = sin_cos(jnp.asarray(xi))
    cs, ss = _shifted((c, s), jnp.asarray(delta))
    # against the addition theorems on NumPy's sines and cosines (sin(xi + delta) would add
    # the rounding of the sum, ~1e-16 |xi|): a few ulp of results of magnitude <= 1
    ref_s = np.sin(xi) * np.cos(delta) + np.cos(xi) * np.sin(delta)
    ref_c = np.cos(xi) * np.cos(delta) - np.sin(xi) * np.sin(delta)
    assert np.abs(np.asarray(ss) - ref_s).max() < 2e-15
    assert np.abs(np.asarray(cs) - ref_c).max() < 2e-15
    # and the step is not the unshifted angle's (the test would pass on a no-op otherwise)
    assert np.abs(np.asarray(ss) - np.asarray(s)).max() > 0.1


def test_rk4_has_order_four_against_scipy():
    x0 = make_state((0, 0, 0), velocity=(1.0, -0.5, 0.2), euler=(0.3, -0.2, 0.5), omega=(0.8, -0.6, 0.4))
    u = jnp.array([52.0, 0.002, -0.001, 0.0005])
    T = 1.0
    ref = solve_ivp(lambda t, x: np.asarray(_dyn(jnp.asarray(x), u, jnp.zeros(3), P)), (0, T),
                    np.asarray(x0), method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    errs = [np.abs(_flow(x0, u, T, dt) - ref).max() for dt in (0.1, 0.05, 0.025)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.6 < o < 4.4 for o in orders), (errs, orders)


@pytest.mark.parametrize("kwargs,key", [
    (dict(mass=-1.0, inertia=(0.01, 0.01, 0.01), gravity=9.81), "vehicle.mass"),
    (dict(mass=5.0, inertia=(0.01, 0.0, 0.01), gravity=9.81), "vehicle.inertia"),
    (dict(mass=5.0, inertia=(0.01, 0.01), gravity=9.81), "vehicle.inertia"),
    (dict(mass=5.0, inertia=(0.01, 0.01, 0.01), gravity=float("nan")), "vehicle.gravity"),
])
def test_bad_parameters_name_the_key(kwargs, key):
    with pytest.raises(ScenarioError, match=key):
        QuadrotorParams(**kwargs)


def test_params_are_pytrees_that_vmap():
    one = QuadrotorParams(mass=1.0, inertia=(0.01, 0.01, 0.01), gravity=9.81)
    ps = jax.tree_util.tree_map(lambda *a: jnp.stack(a), one, P)
    out = jax.vmap(lambda p: hover_input(p)[0])(ps)
    np.testing.assert_allclose(np.asarray(out), [9.81, 49.05])
