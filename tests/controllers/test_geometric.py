"""The SE(3) tracker: hand cases and its sign conventions."""

import numpy as np
import pytest

from barrierplan._jax import jax
from barrierplan.barriers.reference import Leg
from barrierplan.controllers.geometric import TrackerGains, track
from barrierplan.errors import ScenarioError
from barrierplan.systems.quadrotor import QuadrotorParams, hover_input, make_state

Q, G = QuadrotorParams.paper(), TrackerGains.default()
_track = jax.jit(track)


def test_hover_at_the_reference():
    u = _track(0.0, make_state((1.0, 2.0, 3.0)), Leg.hold((1.0, 2.0, 3.0)), G, Q)
    np.testing.assert_allclose(np.asarray(u), np.asarray(hover_input(Q)), atol=1e-12)


def test_position_error_pitches_toward_the_reference():
    # reference ahead in +x: the vehicle must pitch nose-down about +y (positive theta tilts
    # the thrust axis toward +x), so tau_2 > 0; thrust stays at m g (no vertical error).
    u = np.asarray(_track(0.0, make_state((0.0, 0.0, 5.0)), Leg.hold((1.0, 0.0, 5.0)), G, Q))
    assert u[2] > 0 and abs(u[1]) < 1e-12 and abs(u[3]) < 1e-12
    assert u[0] == pytest.approx(Q.mass * Q.gravity, rel=1e-2)


def test_below_the_reference_thrust_rises():
    u = np.asarray(_track(0.0, make_state((0.0, 0.0, 4.0)), Leg.hold((0.0, 0.0, 5.0)), G, Q))
    assert u[0] == pytest.approx(Q.mass * Q.gravity + G.kx * 1.0)


def test_acceleration_feed_forward():
    leg = Leg(r_from=(0.0, 0.0, 5.0), r_to=(0.0, 0.0, 15.0), t_start=0.0, duration=10.0)
    # at t = T (5 - sqrt 5) / 10 the septic phase accelerates at its peak
    t = 10.0 * (5 - np.sqrt(5)) / 10
    from barrierplan.barriers.reference import reference_derivatives

    r0, v0, a0 = reference_derivatives(leg, t)
    x = make_state(np.asarray(r0), velocity=np.asarray(v0))
    u = np.asarray(_track(t, x, leg, G, Q))
    assert u[0] == pytest.approx(Q.mass * (Q.gravity + float(a0[2])), rel=1e-12)


def test_tilted_vehicle_is_levelled():
    x = make_state((0, 0, 5.0), euler=(0.2, 0.0, 0.0))
    u = np.asarray(_track(0.0, x, Leg.hold((0, 0, 5.0)), G, Q))
    assert u[1] < 0  # roll back


def test_gains_validation():
    with pytest.raises(ScenarioError, match="tracker.kv"):
        TrackerGains(kx=1.0, kv=0.0, kR=1.0, kOmega=1.0)
