"""The System protocol: the quadrotor through it gives the numbers it gave before, the double
integrator flies and certifies through it, and bad plants are refused in one line."""

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan.barriers.quadrotor import BarrierParams, barrier_constraint, h0_value
from barrierplan.barriers.reference import Leg, LocalReference
from barrierplan.barriers.verify import CertifierSettings, certify_leg
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings
from barrierplan.controllers.geometric import TrackerGains, track
from barrierplan.controllers.plants import DoubleIntegratorSystem, QuadrotorSystem
from barrierplan.controllers.safety_filter import InputBounds
from barrierplan.errors import ScenarioError
from barrierplan.simulation.simulate import ScheduleSupervisor, simulate
from barrierplan.systems.disturbances import ConstantWind, DisturbanceSet, WindModel
from barrierplan.systems.protocol import System, SystemBase, check_system
from barrierplan.systems.quadrotor import QuadrotorParams, make_state

Q, B, G = QuadrotorParams.paper(), BarrierParams.paper(), TrackerGains.default()
DI = DoubleIntegratorSystem(mass=2.0, kx=4.0, kv=5.6)


def test_both_plants_are_systems():
    for plant in (QuadrotorSystem(Q, G), DI):
        assert isinstance(plant, System)
        check_system(plant)
        assert len(plant.input_labels) == plant.input_dim


def test_the_quadrotor_system_gives_the_legacy_constraint_exactly():
    x = make_state([0.3, -0.2, 5.1], [0.5, 0.1, -0.2], [0.1, -0.05, 0.3], [0.2, 0.1, -0.1])
    local = LocalReference.of(Leg(r_from=(0, 0, 5), r_to=(10, 0, 5), t_start=0.0, duration=8.0), 2.0)
    D = DisturbanceSet(30.0)
    a0, c0, lie0 = barrier_constraint(2.0, x, B, local, Q, D)
    a1, c1, lie1 = barrier_constraint(2.0, x, B, local, QuadrotorSystem(Q, G), D)
    np.testing.assert_array_equal(np.asarray(a0), np.asarray(a1))
    assert float(c0) == float(c1) and float(lie0.h) == float(lie1.h)
    sys_ = QuadrotorSystem(Q, G)
    np.testing.assert_array_equal(np.asarray(sys_.track(2.0, x, local)),
                                  np.asarray(track(2.0, x, local, G, Q)))


def test_a_quadrotor_loop_is_the_same_loop_either_way():
    a = ClosedLoop(Q, B, G, FilterSettings(), DisturbanceSet(30.0))
    b = ClosedLoop(QuadrotorSystem(Q, G), B, None, FilterSettings(), DisturbanceSet(30.0))
    assert a.key() == b.key() and a.tracker is None


def test_the_double_integrators_matrices_match_its_dynamics():
    x = jnp.array([0.1, 0.2, 0.3, 1.0, -2.0, 0.5])
    u, d = jnp.array([1.0, 2.0, -3.0]), jnp.array([0.5, 0.0, -0.5])
    affine = DI.drift(x) + DI.input_matrix(x) @ u + DI.disturbance_matrix(x) @ d
    np.testing.assert_allclose(np.asarray(DI.dynamics(x, u, d)), np.asarray(affine), atol=1e-15)
    np.testing.assert_allclose(np.asarray(SystemBase.dynamics(DI, x, u, d)), np.asarray(affine))


def test_without_attitude_h0_depends_on_position_only():
    # the thrust axis is e3: h0 from (position, euler = 0) is the system's barrier exactly
    r, r0 = jnp.array([0.2, -0.1, 0.3]), jnp.zeros(3)
    axis = DI.thrust_axis(DI.initial_state(r))
    np.testing.assert_array_equal(np.asarray(axis), [0.0, 0.0, 1.0])
    assert DI.trace_fields(DI.initial_state(r))[0].tolist() == [0.0, 0.0, 0.0]
    from barrierplan.barriers.quadrotor import h0_axis

    assert float(h0_axis(r, axis, r0, B)) == float(h0_value(r, jnp.zeros(3), r0, B))


def _di_loop(**filter_kw):
    return ClosedLoop(DI, B, None, FilterSettings(**filter_kw), DisturbanceSet(10.0))


def test_the_double_integrator_certifies_a_leg():
    c = certify_leg(_di_loop(), (0, 0, 0), (6, 0, 0), 6.0, CertifierSettings(n_samples=300))
    assert c.ok and c.implications_ok and c.n_samples > 0
    assert len(c.worst_state) in (0, 6)


def test_a_force_bound_too_small_for_the_wind_fails_the_certificate():
    # |u_i| <= 1 N cannot beat a 10 N push: some state at the boundary has no good input
    weak = _di_loop(input_bounds=InputBounds(lower=(-1.0,) * 3, upper=(1.0,) * 3))
    c = certify_leg(weak, (0, 0, 0), (6, 0, 0), 6.0, CertifierSettings(n_samples=300))
    assert not c.ok and c.worst_margin < 0


def test_the_double_integrator_flies_and_stays_in_the_tube_under_a_push():
    loop = _di_loop(margin=0.1)
    sup = ScheduleSupervisor.from_waypoints([(0, 0, 2), (4, 0, 2)], max_speed=1.0,
                                            max_acceleration=1.0)
    wind = WindModel(profiles=(ConstantWind(direction=(0.0, 1.0, 0.0), amplitude=10.0),), bound=10.0)
    x0 = DI.initial_state((0.0, 0.0, 2.0))
    tr = simulate(loop, sup, wind, x0, 12.0)
    nominal = simulate(loop, sup, wind, x0, 12.0, use_barrier=False)
    assert tr.u.shape == (len(tr), 3) and tr.u_nominal.shape == (len(tr), 3)
    assert np.all(tr.euler == 0) and np.all(tr.omega == 0)
    # h0 logged is eq. (13) with axis e3, recomputed here from the logged position
    np.testing.assert_allclose(
        tr.h0, np.asarray(jax.vmap(lambda r, c: h0_value(r, jnp.zeros(3), c, B))(tr.position, tr.reference)),
        atol=1e-12)
    assert tr.h0.min() >= 0 and tr.deviation().max() < float(B.epsilon)
    # 10 N against kx = 4 N/m: the tracker alone settles 2.5 m off, out of the eps = 2 m tube
    assert nominal.h0.min() < 0 and nominal.deviation().max() > float(B.epsilon)


def test_bad_plants_and_mismatched_bounds_are_refused():
    with pytest.raises(ScenarioError, match="is not a System: it lacks"):
        ClosedLoop(object(), B, None, FilterSettings(), DisturbanceSet(1.0))
    with pytest.raises(ScenarioError, match="tracker must be None"):
        ClosedLoop(DI, B, G, FilterSettings(), DisturbanceSet(1.0))
    with pytest.raises(ScenarioError, match="input_bounds has 4 entries, the plant has 3"):
        ClosedLoop(DI, B, None, FilterSettings(input_bounds=InputBounds.thrust_torque(0, 100, 1)),
                   DisturbanceSet(1.0))
    with pytest.raises(ScenarioError, match="x0 must have the plant's shape"):
        simulate(_di_loop(), ScheduleSupervisor.from_waypoints([(0, 0, 0)], max_speed=1,
                                                               max_acceleration=1),
                 WindModel(profiles=(), bound=0.0), np.zeros(12), 1.0)
    with pytest.raises(ScenarioError, match="vehicle.mass"):
        DoubleIntegratorSystem(mass=-1.0, kx=1.0, kv=1.0)
    with pytest.raises(ScenarioError, match="gains must be a TrackerGains"):
        QuadrotorSystem(Q, None)


def test_a_user_system_with_drag_runs_through_the_loop():
    @__import__("barrierplan").pytree_dataclass
    class Drag(SystemBase):
        mass: float
        drag: float
        state_dim, input_dim = 6, 3
        input_labels = ("Fx", "Fy", "Fz")

        def drift(self, x):
            return jnp.concatenate([x[3:6], -self.drag / self.mass * x[3:6]])

        def input_matrix(self, x):
            return jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3) / self.mass])

        def disturbance_matrix(self, x):
            return self.input_matrix(x)

        def track(self, t, x, local):
            r0 = local.position(t)
            return -2.0 * (x[:3] - r0) - 2.0 * x[3:6]

    plant = Drag(mass=1.0, drag=0.5)
    loop = ClosedLoop(plant, B, None, FilterSettings(), DisturbanceSet(1.0))
    sup = ScheduleSupervisor.from_waypoints([(0, 0, 0)], max_speed=1, max_acceleration=1)
    x0 = plant.initial_state((1.0, 0.0, 0.0))
    tr = simulate(loop, sup, WindModel(profiles=(), bound=1.0), x0, 10.0)
    # drag and the tracker bring it home; velocity decays, nothing is NaN
    assert np.isfinite(tr.position).all() and abs(tr.position[-1, 0]) < 0.05
    assert tr.h0.min() >= 0 and tr.u.shape[1] == 3
