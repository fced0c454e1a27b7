"""h1 of eq. (14) and its Lie derivatives in closed form equal the nested-autodiff form, and the
plants' Kinematics agree with their own drift and input matrices (the protocol's contract)."""

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan.barriers.quadrotor import (
    BarrierParams,
    autodiff_h1_lie_derivatives,
    barrier_constraint,
    h1_lie_derivatives,
    plant_kinematics,
)
from barrierplan.barriers.reference import Leg, LocalReference
from barrierplan.controllers.geometric import TrackerGains
from barrierplan.controllers.plants import DoubleIntegratorSystem, QuadrotorSystem
from barrierplan.systems.disturbances import DisturbanceSet
from barrierplan.systems.protocol import SystemBase
from barrierplan.systems.quadrotor import QuadrotorParams

closed = jax.jit(h1_lie_derivatives)
autodiff = jax.jit(autodiff_h1_lie_derivatives)
FIELDS = ("h", "dh_dt", "lf", "lgu", "lgd")


def _barrier(rng):
    return BarrierParams(epsilon=rng.uniform(0.5, 3.0), beta=rng.uniform(0.01, 0.9),
                         a1=rng.uniform(-1.0, 1.0), a2=rng.uniform(-4.0, 4.0), a3=rng.uniform(-3.0, 3.0),
                         gamma1=rng.uniform(0.2, 5.0), gamma2=rng.uniform(0.2, 5.0),
                         norm_weights=rng.uniform(0.2, 5.0, 3))


def _leg(rng):
    a = rng.uniform(-10, 10, 3)
    if rng.uniform() < 0.2:
        return Leg.hold(a, t_start=rng.uniform(0, 5))
    return Leg(r_from=a, r_to=a + rng.uniform(-15, 15, 3), t_start=rng.uniform(0, 5),
               duration=rng.uniform(2, 20))


def _quadrotor_state(rng, centre):
    return jnp.asarray(np.concatenate([centre + rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3),
                                       rng.uniform(-1.2, 1.2, 2), rng.uniform(-np.pi, np.pi, 1),
                                       rng.uniform(-4, 4, 3)]))


def _plants(rng):
    q = QuadrotorParams(mass=rng.uniform(0.5, 8.0), inertia=rng.uniform(0.005, 0.05, 3),
                        gravity=rng.uniform(5.0, 12.0))
    return [("quadrotor params", q, 12), ("quadrotor system", QuadrotorSystem(q, TrackerGains.default()), 12),
            ("double integrator", DoubleIntegratorSystem(mass=rng.uniform(0.5, 8.0), kx=4.0, kv=5.0), 6)]


def _assert_same(got, want, what):
    # relative to the field's size: one field (a vector) is compared as a whole
    for f in (*FIELDS, "drift"):
        g = np.atleast_1d(got.drift_term() if f == "drift" else getattr(got, f))
        w = np.atleast_1d(want.drift_term() if f == "drift" else getattr(want, f))
        scale = max(float(np.abs(w).max()), 1e-300)
        assert np.abs(g - w).max() <= 1e-9 * scale, (what, f, g, w)


@pytest.mark.parametrize("seed", range(6))
def test_closed_form_equals_autodiff_on_random_states_legs_and_local_references(seed):
    rng = np.random.default_rng(seed)
    b, leg = _barrier(rng), _leg(rng)
    for name, plant, n in _plants(rng):
        for _ in range(5):
            t = rng.uniform(-1.0, leg.t_end + 2.0)  # before, during and after the leg
            local = LocalReference.of(leg, t)
            x = _quadrotor_state(rng, np.asarray(local.r0))[:n]
            # a LocalReference is also read away from its expansion time
            for centre, s in ((leg, t), (local, t), (local, t + rng.uniform(-0.5, 0.5))):
                _assert_same(closed(s, x, b, centre, plant), autodiff(s, x, b, centre, plant),
                             (name, seed, type(centre).__name__, s))


def test_the_closed_form_is_what_the_shipped_plants_use():
    q = QuadrotorParams.paper()
    for plant, n in ((q, 12), (QuadrotorSystem(q, TrackerGains.default()), 12),
                     (DoubleIntegratorSystem(2.0, 4.0, 5.0), 6)):
        assert plant_kinematics(jnp.zeros(n), plant) is not None


@pytree_dataclass
class _PointWithDrag(SystemBase):
    """A user's plant with no kinematics: m dv/dt = -c v + u + d (h1 by autodiff)."""

    mass: float
    drag: float
    state_dim = 6
    input_dim = 3
    input_labels = ("u1", "u2", "u3")

    def drift(self, x):
        return jnp.concatenate([x[3:6], -self.drag * x[3:6] / self.mass])

    def input_matrix(self, x):
        return jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3) / self.mass])

    def disturbance_matrix(self, x):
        return self.input_matrix(x)

    def track(self, t, x, local):
        return jnp.zeros(3)


def test_a_plant_without_kinematics_keeps_the_autodiff_form_exactly():
    plant = _PointWithDrag(mass=2.0, drag=0.7)
    x = jnp.array([0.3, -0.2, 5.1, 0.5, 0.1, -0.2])
    leg = Leg(r_from=(0, 0, 5), r_to=(10, 0, 5), t_start=0.0, duration=8.0)
    assert plant_kinematics(x, plant) is None
    got, want = closed(2.0, x, BarrierParams.paper(), leg, plant), autodiff(2.0, x, BarrierParams.paper(), leg, plant)
    for f in FIELDS:
        np.testing.assert_array_equal(np.asarray(getattr(got, f)), np.asarray(getattr(want, f)))
    # and the drag is in it: the same state of a drag-free point gives another drift term
    free = closed(2.0, x, BarrierParams.paper(), leg, DoubleIntegratorSystem(2.0, 4.0, 5.0))
    assert abs(float(free.drift_term()) - float(got.drift_term())) > 1e-3


@pytest.mark.parametrize("seed", range(3))
def test_the_plants_kinematics_agree_with_their_dynamics(seed):
    # independent of the barrier: the axis's derivatives along f, g_u, g_d by autodiff of
    # thrust_axis, and the acceleration from the velocity rows of f, g_u, g_d
    rng = np.random.default_rng(100 + seed)
    for name, plant, n in _plants(rng)[1:]:
        x = _quadrotor_state(rng, np.zeros(3))[:n]
        k = plant.kinematics(x)
        f, gu, gd = plant.drift(x), plant.input_matrix(x), plant.disturbance_matrix(x)

        def rate(y, plant=plant):
            return jax.jvp(plant.thrust_axis, (y,), (plant.drift(y),))[1]

        jac_rate = jax.jacfwd(rate)(x)
        np.testing.assert_allclose(k.position, plant.position(x), atol=0)
        np.testing.assert_allclose(k.velocity, plant.velocity(x), atol=0)
        np.testing.assert_allclose(k.axis, plant.thrust_axis(x), atol=1e-15)
        np.testing.assert_allclose(k.axis_rate, rate(x), atol=1e-12, err_msg=name)
        np.testing.assert_allclose(k.axis_acceleration, jac_rate @ f, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(np.stack(k.axis_acceleration_u, 1), jac_rate @ gu, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(np.stack(k.axis_acceleration_d, 1), jac_rate @ gd, atol=1e-12, err_msg=name)
        # v is x[3:6] in both layouts; its rows of f, g_u, g_d are the acceleration's
        np.testing.assert_allclose(k.acceleration, f[3:6], atol=1e-15, err_msg=name)
        np.testing.assert_allclose(np.stack(k.acceleration_u, 1), gu[3:6], atol=1e-15, err_msg=name)
        np.testing.assert_allclose(np.stack(k.acceleration_d, 1), gd[3:6], atol=1e-15, err_msg=name)


def test_the_qp_row_is_the_autodiff_one_on_the_papers_barrier():
    q, b, D = QuadrotorParams.paper(), BarrierParams.paper(), DisturbanceSet(30.0)
    x = jnp.array([0.3, -0.2, 5.1, 0.5, 0.1, -0.2, 0.1, -0.05, 0.3, 0.2, 0.1, -0.1])
    local = LocalReference.of(Leg(r_from=(0, 0, 5), r_to=(10, 0, 5), t_start=0.0, duration=8.0), 2.0)
    a, c, lie = barrier_constraint(2.0, x, b, local, q, D)
    ref = autodiff_h1_lie_derivatives(2.0, x, b, local, q)
    c_ref = -(b.gamma2 * ref.h + ref.drift_term() + D.robust_term(ref.lgd))
    np.testing.assert_allclose(np.asarray(a), np.asarray(ref.lgu), rtol=1e-12, atol=1e-12)
    assert float(c) == pytest.approx(float(c_ref), rel=1e-12)
