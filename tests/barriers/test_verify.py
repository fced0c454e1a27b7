"""Numerical certificates of (7a/7b), (9a)-(9c), and the degenerate set of footnote 3."""

import math

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan.barriers.quadrotor import BarrierParams, h1_lie_derivatives
from barrierplan.barriers.reference import Leg
from barrierplan.barriers.verify import (
    CertifierSettings,
    certify_leg,
    check_implication,
    degenerate_offset,
)
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings
from barrierplan.controllers.geometric import TrackerGains
from barrierplan.controllers.safety_filter import InputBounds
from barrierplan.systems.disturbances import DisturbanceSet
from barrierplan.systems.quadrotor import QuadrotorParams, thrust_axis

B, Q = BarrierParams.paper(), QuadrotorParams.paper()
FEW = CertifierSettings(n_samples=600)


def _loop(bound=30.0, input_bounds=None, margin=0.0):
    return ClosedLoop(Q, B, TrackerGains.default(),
                      FilterSettings(input_bounds=input_bounds, margin=margin), DisturbanceSet(bound))


LOOP = _loop()


def test_paper_leg_is_certified_and_cached():
    c = certify_leg(LOOP, (5, 5, 5), (25, 8, 6), 30.0, FEW)
    assert c.ok and c.implications_ok and c.fraction == 1.0 and c.n_samples > 300
    assert c.max_deviation_ratio < 1.0
    # translation invariance: the same displacement elsewhere is the cached certificate
    assert certify_leg(LOOP, (0, 0, 0), (20, 3, 1), 30.0, FEW) is c


def test_invariance_barrier_is_certified():
    c = certify_leg(LOOP, (3, 3, 3), (3, 3, 3), 0.0, FEW)
    assert c.ok and c.displacement == (0.0, 0.0, 0.0)


def test_tiny_input_bounds_fail_with_a_worst_point():
    bounds = InputBounds.thrust_torque(40.0, 60.0, 1e-4)
    c = certify_leg(_loop(input_bounds=bounds), (0, 0, 0), (10, 0, 0), 10.0, FEW)
    assert not c.ok and c.fraction < 1.0 and c.worst_margin < 0 and len(c.worst_state) == 12


def test_degenerate_set_of_footnote_3():
    s = degenerate_offset(B)
    kappa = 4 * 0.05 * 0.25 / (math.pi / 2)
    assert 2 * s + kappa * 2 / (1 + (2 * s - 2) ** 2) == pytest.approx(0.0, abs=1e-14)
    # there, with omega = 0, L_gu h1 vanishes: no input can act on the barrier
    euler = jnp.array([0.3, -0.2, 1.0])
    r0 = jnp.array([1.0, 2.0, 3.0])
    x = jnp.concatenate([r0 + s * thrust_axis(euler), jnp.array([0.4, -0.3, 0.2]), euler, jnp.zeros(3)])
    L = jax.jit(h1_lie_derivatives)(0.0, x, B, Leg.hold(r0), Q)
    assert float(jnp.abs(L.lgu).max()) < 1e-12
    c = certify_leg(LOOP, (0, 0, 0), (0, 0, 0), 0.0, FEW)
    assert c.degenerate_samples > 0


def test_implication_on_random_samples():
    assert check_implication(B, n_samples=5000) < 1.0
    heavy = BarrierParams(epsilon=1.0, beta=0.5, a1=0.9, a2=5.0, a3=0.0, gamma1=1.0, gamma2=1.0,
                          norm_weights=(4.0, 1.0, 0.25))
    assert check_implication(heavy, n_samples=5000) < 1.0


def test_bad_arguments():
    from barrierplan.errors import ScenarioError

    with pytest.raises(ScenarioError, match="duration"):
        certify_leg(LOOP, (0, 0, 0), (1, 0, 0), 0.0)
    with pytest.raises(ScenarioError, match="disturbance.bound"):
        DisturbanceSet(-3.0)
    with pytest.raises(ScenarioError, match="r_to"):
        certify_leg(LOOP, (0, 0, 0), (1, np.nan, 0), 1.0)


def test_the_certificate_asks_what_the_filter_enforces():
    # With bounded input the best admissible u gives a finite margin: a leg that passes with
    # delta = 0 fails once the filter's sampled-data margin exceeds it, and the cache tells them
    # apart.
    bounds = InputBounds.thrust_torque(0.0, 300.0, 50.0)
    plain = certify_leg(_loop(input_bounds=bounds), (0, 0, 0), (10, 0, 0), 10.0, FEW)
    assert plain.ok and np.isfinite(plain.worst_margin)
    strict = certify_leg(_loop(input_bounds=bounds, margin=plain.worst_margin + 1.0),
                         (0, 0, 0), (10, 0, 0), 10.0, FEW)
    assert strict is not plain and not strict.ok
