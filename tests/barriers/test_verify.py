"""Numerical certificates of (7a/7b), (9a)-(9c), and the degenerate set of footnote 3."""

import math

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan.barriers.quadrotor import BarrierParams, h1_lie_derivatives, plant_kinematics
from barrierplan.barriers.reference import Leg, LocalReference
from barrierplan.barriers.verify import (
    CertifierSettings,
    _solve_h1_zero,
    certify_leg,
    check_implication,
    degenerate_offset,
)
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings
from barrierplan.controllers.geometric import TrackerGains
from barrierplan.controllers.plants import QuadrotorSystem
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


@pytree_dataclass
class _QuadrotorByAutodiff(QuadrotorSystem):
    """The same quadrotor without its kinematics: the certifier falls back to autodiff."""

    kinematics = None


def _random_states(rng, local, k):
    return jnp.asarray(np.concatenate([np.asarray(local.r0) + rng.uniform(-2, 2, (k, 3)), rng.uniform(-3, 3, (k, 3)),
                                       rng.uniform(-0.8, 0.8, (k, 2)), rng.uniform(-3, 3, (k, 1)),
                                       rng.uniform(-3, 3, (k, 3))], axis=1))


def test_the_h1_shift_in_closed_form_equals_the_autodiff_one():
    rng = np.random.default_rng(4)
    b = BarrierParams(epsilon=1.5, beta=0.2, a1=-0.7, a2=3.0, a3=0.5, gamma1=2.0, gamma2=3.0,
                      norm_weights=(2.0, 1.0, 0.5))
    quad = QuadrotorSystem(Q, TrackerGains.default())
    auto = _QuadrotorByAutodiff(Q, TrackerGains.default())
    leg = Leg(r_from=(1, 2, 3), r_to=(9, -4, 6), t_start=2.0, duration=7.0)
    local = LocalReference.of(leg, 5.5)
    xs = _random_states(rng, local, 64)
    assert plant_kinematics(xs[0], auto) is None and plant_kinematics(xs[0], quad) is not None
    solve = jax.jit(jax.vmap(_solve_h1_zero, in_axes=(0, None, None, None)))
    got, want = solve(xs, b, local, quad), solve(xs, b, local, auto)
    np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=0, atol=1e-12)
    # only the velocity moved, and onto h1 = 0
    np.testing.assert_array_equal(np.asarray(got[:, [0, 1, 2, 6, 7, 8, 9, 10, 11]]),
                                  np.asarray(xs[:, [0, 1, 2, 6, 7, 8, 9, 10, 11]]))
    h1 = jax.vmap(lambda x: h1_lie_derivatives(local.t0, x, b, local, quad).h)(got)
    assert float(jnp.abs(h1).max()) < 1e-10


def test_the_certificate_is_the_same_with_or_without_the_plants_kinematics():
    gains = TrackerGains.default()
    certs = []
    for plant in (QuadrotorSystem(Q, gains), _QuadrotorByAutodiff(Q, gains)):
        loop = ClosedLoop(plant, B, None, FilterSettings(), DisturbanceSet(30.0))
        certs.append(certify_leg(loop, (0, 0, 0), (12, -5, 2), 14.0, CertifierSettings(n_samples=300)))
    a, c = certs
    assert a is not c and a.ok == c.ok and a.n_samples == c.n_samples > 100
    assert (a.degenerate_samples, a.degenerate_violations) == (c.degenerate_samples, c.degenerate_violations)
    for f in ("fraction", "worst_margin", "worst_time", "max_deviation_ratio", "min_input_gain"):
        assert getattr(a, f) == pytest.approx(getattr(c, f), rel=1e-9, abs=1e-9), f
    np.testing.assert_allclose(a.worst_state, c.worst_state, atol=1e-9)


def _small_check_args():
    leg = Leg(r_from=(0.0, 0.0, 0.0), r_to=(5.0, 0.0, 0.0), t_start=0.0, duration=6.0)
    problem = (B, leg, QuadrotorSystem(Q, TrackerGains.default()), 30.0, np.zeros(4), np.zeros(4))
    box = (degenerate_offset(B), {"velocity_bound": 3.0, "tilt_bound": 0.7, "rate_bound": 3.0})
    return (0, problem, box), {"n": 30, "n_deg": 6, "bounded": False}


def test_the_check_compiles_few_loops():
    # Each jax.random draw of its own shape compiled a threefry loop (a fifth of the check's
    # compile time): the draws are batched, so the lowered check has the split's loop, one
    # for the certifier's draws, one for the quadrotor's attitudes and rates, and the bisection.
    from barrierplan.barriers import verify

    args, static = _small_check_args()
    assert verify._CHECK.jits[0].lower(*args, **static).as_text().count("stablehlo.while") <= 4


def test_the_checks_compiler_options_change_only_rounding():
    from barrierplan.barriers import verify

    args, static = _small_check_args()
    plain = jax.jit(verify._check, static_argnames=verify._STATIC)
    got, want = verify._CHECK.jits[0](*args, **static), plain(*args, **static)
    assert int(np.asarray(want[-2]).sum()) > 10  # samples inside C were compared
    for g, w in zip(got, want, strict=True):
        g, w = np.asarray(g), np.asarray(w)
        if g.dtype == bool:
            np.testing.assert_array_equal(g, w)
        else:
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12)


def test_an_xla_without_the_options_compiles_the_check_with_its_defaults(monkeypatch):
    from barrierplan._jax import OptionsIfKnown
    from barrierplan.barriers import verify

    args, static = _small_check_args()
    plain = jax.jit(verify._check, static_argnames=verify._STATIC)
    bogus = OptionsIfKnown(verify._check, {"xla_cpu_no_such_option_here": True}, static_argnames=verify._STATIC)
    monkeypatch.setattr(verify, "_CHECK", bogus)
    out = verify._CHECK(*args, **static)
    assert len(bogus.jits) == 1  # the options were dropped, once
    np.testing.assert_array_equal(np.asarray(out[2]), np.asarray(plain(*args, **static)[2]))
