"""Barrier centres along legs: endpoints, smoothness, and the speed / acceleration limits."""

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan.barriers.reference import (
    PEAK_ACCELERATION_FACTOR,
    PEAK_SPEED_FACTOR,
    Leg,
    leg_duration,
    phase,
    reference,
    reference_derivatives,
)
from barrierplan.errors import ScenarioError

LEG = Leg(r_from=(5.0, 5.0, 5.0), r_to=(25.0, 8.0, 6.0), t_start=3.0, duration=12.0)
_der = jax.jit(jax.vmap(lambda t: reference_derivatives(LEG, t)))


def test_endpoints_and_rest_outside_the_leg():
    r, v, a = _der(jnp.array([0.0, 3.0, 15.0, 40.0]))
    np.testing.assert_allclose(np.asarray(r), [[5, 5, 5], [5, 5, 5], [25, 8, 6], [25, 8, 6]], atol=1e-12)
    assert np.abs(np.asarray(v)).max() < 1e-12 and np.abs(np.asarray(a)).max() < 1e-12


def test_phase_is_monotone_and_symmetric():
    ts = jnp.linspace(3.0, 15.0, 1001)
    tp = np.asarray(jax.vmap(lambda t: phase(LEG, t))(ts))
    assert np.all(np.diff(tp) >= 0) and tp[0] == 0.0 and tp[-1] == 1.0
    np.testing.assert_allclose(tp + tp[::-1], 1.0, atol=1e-12)


def test_third_derivative_is_continuous_at_the_ends():
    # septic smoothstep: jerk is 0 at both ends, so r0 is C^3 across the clip
    jerk = jax.jit(jax.vmap(lambda t: jax.jacfwd(lambda s: reference_derivatives(LEG, s)[2])(t)))
    j = np.asarray(jerk(jnp.array([3.0 + 1e-6, 15.0 - 1e-6, 3.0 - 1e-6, 15.0 + 1e-6])))
    assert np.abs(j).max() < 1e-6


def test_peaks_match_the_closed_form_and_the_duration_respects_the_limits():
    D = float(np.linalg.norm(np.asarray(LEG.r_to) - np.asarray(LEG.r_from)))
    ts = jnp.linspace(3.0, 15.0, 20001)
    _, v, a = _der(ts)
    vmax = np.linalg.norm(np.asarray(v), axis=1).max()
    amax = np.linalg.norm(np.asarray(a), axis=1).max()
    assert vmax == pytest.approx(PEAK_SPEED_FACTOR * D / 12.0, rel=1e-6)
    assert amax == pytest.approx(PEAK_ACCELERATION_FACTOR * D / 144.0, rel=1e-5)
    T = leg_duration(D, max_speed=vmax, max_acceleration=amax)
    assert T == pytest.approx(12.0, rel=1e-5)
    # a tighter speed limit gives a longer leg whose peak meets the limit exactly
    T2 = leg_duration(D, max_speed=1.0, max_acceleration=10.0)
    assert T2 == pytest.approx(PEAK_SPEED_FACTOR * D)


def test_invariance_leg_holds_still():
    hold = Leg.hold((1.0, 2.0, 3.0), t_start=7.0)
    for t in (0.0, 7.0, 100.0):
        assert np.asarray(reference(hold, t)).tolist() == [1.0, 2.0, 3.0]
    assert leg_duration(0.0, 1.0, 1.0) == 0.0


@pytest.mark.parametrize("kwargs,key", [
    (dict(r_from=(0, 0, 0), r_to=(1, 0, 0), t_start=0.0, duration=0.0), "duration"),
    (dict(r_from=(0, 0, 0), r_to=(1, 0, 0), t_start=0.0, duration=-1.0), "duration"),
    (dict(r_from=(0, 0), r_to=(1, 0, 0), t_start=0.0, duration=1.0), "r_from"),
    (dict(r_from=(0, 0, 0), r_to=(1, float("nan"), 0), t_start=0.0, duration=1.0), "r_to"),
])
def test_bad_legs_name_the_key(kwargs, key):
    with pytest.raises(ScenarioError, match=key):
        Leg(**kwargs)


def test_bad_limits():
    with pytest.raises(ScenarioError, match="max_speed"):
        leg_duration(1.0, 0.0, 1.0)
