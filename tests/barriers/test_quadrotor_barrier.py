"""The quadrotor barrier of eq. (13): the formula, the tube implication (7a/9b), validation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from barrierplan._jax import jax, jnp
from barrierplan.barriers.quadrotor import BarrierParams, deviation, h0_numpy, h0_value
from barrierplan.errors import ScenarioError


def _eq13_by_hand(r, euler, r0, eps, beta, a1, a2, a3, w):
    # independent transcription of eq. (13), R = Rz Ry Rx
    phi, th, psi = euler
    n = [math.cos(psi) * math.sin(th) * math.cos(phi) + math.sin(psi) * math.sin(phi),
         math.sin(psi) * math.sin(th) * math.cos(phi) - math.cos(psi) * math.sin(phi),
         math.cos(th) * math.cos(phi)]
    e = [r[i] - r0[i] for i in range(3)]
    n2 = sum(w[i] * e[i] ** 2 for i in range(3))
    proj = sum(e[i] * n[i] for i in range(3))
    return eps**2 * (1 - beta) - n2 - eps**2 * beta / (math.pi / 2) * a1 * math.atan(a2 * proj + a3)


def test_table_one():
    b = BarrierParams.paper()
    assert (b.epsilon, b.beta, b.a1, b.a2, b.a3, b.gamma1, b.gamma2) == (2, 0.05, 0.25, 2, -2, 1.5, 4.5)


def test_hand_case_at_the_centre_level():
    b = BarrierParams.paper()
    z = jnp.zeros(3)
    expected = 4 * 0.95 - 4 * 0.05 / (math.pi / 2) * 0.25 * math.atan(-2.0)
    assert float(h0_value(z, z, z, b)) == pytest.approx(expected, abs=1e-15)


weights = st.lists(st.floats(0.2, 5.0), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=3, max_size=3), st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       weights, st.floats(0.5, 3.0), st.floats(0.01, 0.9), st.floats(-1.0, 1.0))
def test_formula_matches_a_hand_transcription(e, euler, w, eps, beta, a1):
    b = BarrierParams(epsilon=eps, beta=beta, a1=a1, a2=2.0, a3=-2.0, gamma1=1.5, gamma2=4.5,
                      norm_weights=w)
    r0 = [1.0, -2.0, 3.0]
    r = [r0[i] + e[i] for i in range(3)]
    got = float(h0_value(jnp.asarray(r), jnp.asarray(euler), jnp.asarray(r0), b))
    assert got == pytest.approx(_eq13_by_hand(r, euler, r0, eps, beta, a1, 2.0, -2.0, w), abs=1e-12)
    np_val = h0_numpy(np.array([r]), np.array([euler]), np.array([r0]), b)[0]
    assert np_val == pytest.approx(got, abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(weights, st.floats(0.01, 0.99), st.floats(-1.0, 1.0), st.floats(-5, 5), st.floats(-5, 5),
       st.integers(0, 2**31 - 1))
def test_h0_nonnegative_implies_inside_the_tube(w, beta, a1, a2, a3, seed):
    # |a1| <= 1 is what the implication needs (the paper's a1 < 1 fails for a1 < -1)
    b = BarrierParams(epsilon=2.0, beta=beta, a1=a1, a2=a2, a3=a3, gamma1=1.5, gamma2=4.5,
                      norm_weights=w)
    rng = np.random.default_rng(seed)
    e = rng.uniform(-2.5, 2.5, (2000, 3)) / np.sqrt(np.asarray(w))
    ang = rng.uniform(-np.pi, np.pi, (2000, 3))
    hv = np.asarray(jax.vmap(lambda ee, a: h0_value(ee, a, jnp.zeros(3), b))(jnp.asarray(e), jnp.asarray(ang)))
    dev = np.asarray(jax.vmap(lambda ee: deviation(ee, jnp.zeros(3), b))(jnp.asarray(e)))
    assert np.all(dev[hv >= 0] <= 2.0)


@pytest.mark.parametrize("change,key", [
    (dict(epsilon=0.0), "barrier.epsilon"),
    (dict(epsilon=-1.0), "barrier.epsilon"),
    (dict(beta=0.0), "barrier.beta"),
    (dict(beta=1.0), "barrier.beta"),
    (dict(a1=1.5), "barrier.a1"),
    (dict(a1=-1.5), "barrier.a1"),
    (dict(gamma1=0.0), "barrier.gamma1"),
    (dict(gamma2=float("nan")), "barrier.gamma2"),
    (dict(a2=float("inf")), "barrier.a2"),
    (dict(norm_weights=(1.0, 0.0, 1.0)), "barrier.norm_weights"),
    (dict(norm_weights=(1.0, 1.0)), "barrier.norm_weights"),
])
def test_bad_parameters_name_the_key(change, key):
    base = dict(epsilon=2.0, beta=0.05, a1=0.25, a2=2.0, a3=-2.0, gamma1=1.5, gamma2=4.5,
                norm_weights=(1.0, 1.0, 1.0))
    with pytest.raises(ScenarioError, match=key):
        BarrierParams(**(base | change))
