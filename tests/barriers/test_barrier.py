"""General barrier machinery: autodiff Lie derivatives against finite differences and closed forms."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from barrierplan._jax import jax, jnp
from barrierplan.barriers.barrier import lie_derivatives, relative_degree, second_order_barrier
from barrierplan.barriers.quadrotor import BarrierParams, h0, h1
from barrierplan.barriers.reference import Leg, reference_derivatives
from barrierplan.systems.disturbances import DisturbanceSet
from barrierplan.systems.double_integrator import DoubleIntegrator, DoubleIntegratorParams
from barrierplan.systems.quadrotor import Quadrotor, QuadrotorParams, dynamics

B = BarrierParams(epsilon=2.0, beta=0.05, a1=0.25, a2=2.0, a3=-2.0, gamma1=1.5, gamma2=4.5,
                  norm_weights=(1.0, 2.0, 0.5))
Q = QuadrotorParams.paper()
LEG = Leg(r_from=(0.0, 0.0, 5.0), r_to=(12.0, -4.0, 7.0), t_start=0.0, duration=10.0)
TH1 = ((B, LEG), Q)
_lie = jax.jit(lambda t, x: lie_derivatives(h1, Quadrotor, t, x, TH1, Q))
_h1 = jax.jit(lambda t, x: h1(t, x, TH1))
_flow_derivative = jax.jit(
    lambda t, x, u, d: jax.jvp(lambda tt, xx: h1(tt, xx, TH1), (t, x), (jnp.ones_like(t), dynamics(x, u, d, Q)))[1])

states = st.tuples(
    st.floats(0.5, 9.5),
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
    st.lists(st.floats(-0.6, 0.6), min_size=2, max_size=2),
    st.floats(-3.0, 3.0),
    st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
)


def _state(t, e, v, tilt, yaw, om):
    r0 = np.asarray(reference_derivatives(LEG, t)[0])
    return jnp.asarray(np.concatenate([r0 + np.asarray(e), v, tilt, [yaw], om]))


@settings(max_examples=25, deadline=None)
@given(states)
def test_lie_derivatives_match_central_differences(s):
    t, *rest = s
    x = _state(t, *rest)
    L = _lie(t, x)
    k = 1e-6
    dt_fd = (float(_h1(t + k, x)) - float(_h1(t - k, x))) / (2 * k)
    grad = np.array([(float(_h1(t, x.at[i].add(k))) - float(_h1(t, x.at[i].add(-k)))) / (2 * k)
                     for i in range(12)])
    f = np.asarray(Quadrotor.drift(x, Q))
    G = np.asarray(Quadrotor.input_matrix(x, Q))
    D = np.asarray(Quadrotor.disturbance_matrix(x, Q))
    assert float(L.dh_dt) == pytest.approx(dt_fd, rel=1e-5, abs=1e-5)
    assert float(L.lf) == pytest.approx(grad @ f, rel=1e-5, abs=1e-4)
    np.testing.assert_allclose(np.asarray(L.lgu), grad @ G, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(np.asarray(L.lgd), grad @ D, rtol=1e-5, atol=1e-6)


@settings(max_examples=15, deadline=None)
@given(states, st.lists(st.floats(-20, 80), min_size=4, max_size=4),
       st.lists(st.floats(-30, 30), min_size=3, max_size=3))
def test_lie_derivative_is_the_time_derivative_along_the_flow(s, u, d):
    t, *rest = s
    x = _state(t, *rest)
    u, d = jnp.asarray(u), jnp.asarray(d)
    L = _lie(t, x)
    total = _flow_derivative(jnp.asarray(t), x, u, d)
    assert float(L.derivative(u, d)) == pytest.approx(float(total), rel=1e-10, abs=1e-9)


def test_relative_degrees_of_eq_13_and_14():
    x = _state(2.0, [0.3, -0.2, 0.4], [0.5, 0.1, -0.2], [0.1, -0.05], 0.3, [0.2, 0.1, -0.1])
    assert relative_degree(h0, Quadrotor, 2.0, x, (B, LEG), Q) == 2
    assert relative_degree(h1, Quadrotor, 2.0, x, TH1, Q) == 1


def test_double_integrator_h1_has_the_closed_form():
    # h0 = eps^2 - |p - c(t)|^2, c(t) = c0 + w t: h1 = g1 h0 - 2 (p - c).(v - w);
    # L h1 = -2 g1 (p-c).(v-w) - 2|v-w|^2 - 2 (p-c).(u+d)/m.
    eps, g1, m = 1.5, 2.0, 3.0
    c0, w = jnp.array([1.0, 0.0, -1.0]), jnp.array([0.5, -0.25, 0.0])

    def h(t, x, theta):
        e = x[0:3] - (c0 + w * t)
        return eps**2 - jnp.sum(e * e)

    h1d = second_order_barrier(h, DoubleIntegrator, g1)
    p = DoubleIntegratorParams(mass=m)
    t, x = 0.7, jnp.array([1.2, 0.4, -0.5, 0.3, 0.2, -0.1])
    e, ev = x[0:3] - (c0 + w * t), x[3:6] - w
    assert relative_degree(h, DoubleIntegrator, t, x, None, p) == 2
    L = jax.jit(lambda t, x, p: lie_derivatives(h1d, DoubleIntegrator, t, x, (None, p), p))(t, x, p)
    assert float(L.h) == pytest.approx(float(g1 * (eps**2 - e @ e) - 2 * e @ ev))
    assert float(L.drift_term()) == pytest.approx(float(-2 * g1 * e @ ev - 2 * ev @ ev))
    np.testing.assert_allclose(np.asarray(L.lgu), np.asarray(-2 * e / m), atol=1e-14)
    np.testing.assert_allclose(np.asarray(L.lgd), np.asarray(-2 * e / m), atol=1e-14)
    D = DisturbanceSet(bound=4.0)
    assert float(D.robust_term(L.lgd)) == pytest.approx(float(-4.0 * jnp.abs(2 * e / m).sum()))
    # the robust term is the value at D's extreme point, and no point of D does worse
    assert float(L.lgd @ D.extreme_point(L.lgd)) == pytest.approx(float(D.robust_term(L.lgd)))
    rng = np.random.default_rng(0)
    for d in rng.uniform(-4.0, 4.0, (200, 3)):
        assert float(L.lgd @ d) >= float(D.robust_term(L.lgd)) - 1e-12
