r"""The shipped plants with their nominal trackers, as :class:`~barrierplan.systems.protocol.System` values.

A System is a plant's dynamics and its nominal tracker together; the dynamics live in
:mod:`barrierplan.systems` and the trackers here in :mod:`barrierplan.controllers`, so the
two plants that implement the protocol live here too (imports flow down the pipeline):

* :class:`QuadrotorSystem`, eq. (12) with the SE(3) tracker of
  :mod:`~barrierplan.controllers.geometric` (``[vehicle] model = "quadrotor"``);
* :class:`DoubleIntegratorSystem`, the point mass :math:`m\dot v = u + d` of
  :mod:`~barrierplan.systems.double_integrator` with a PD tracker
  (``[vehicle] model = "double_integrator"``).
"""

from __future__ import annotations

import math

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import is_concrete, positive
from barrierplan.barriers.quadrotor import quadrotor_kinematics
from barrierplan.barriers.reference import reference_derivatives
from barrierplan.errors import ScenarioError
from barrierplan.systems import double_integrator, quadrotor
from barrierplan.systems.draws import scaled, uniform_draws
from barrierplan.systems.protocol import Kinematics, SystemBase
from barrierplan.systems.quadrotor import QuadrotorParams

from .geometric import TrackerGains, track
from .safety_filter import qp_weights

__all__ = ["QuadrotorSystem", "DoubleIntegratorSystem"]


#: The quadrotor's inputs' names with units, for the report (u = (f_z, τ)).
QUADROTOR_INPUT_LABELS = ("$f_z$ [N]", r"$\tau_1$ [N m]", r"$\tau_2$ [N m]", r"$\tau_3$ [N m]")


@pytree_dataclass
class QuadrotorSystem(SystemBase):
    r"""The quadrotor of eq. (12) with its SE(3) tracker, as a :class:`~barrierplan.systems.protocol.System`.

    State (r, v, ξ, ω) (12,), input (f_z N, τ N m) (4,), thrust axis :math:`R(\xi) e_3`,
    QP metric :math:`W = \mathrm{diag}(\lambda_f, 1, 1, 1)`, hover input (m g, 0, 0, 0); the
    certifier samples attitudes :math:`|\phi|, |\theta| \le` ``tilt_bound`` (any yaw) and
    rates :math:`|\omega_i| \le` ``rate_bound``; the trace logs ξ as ``euler`` and ω as
    ``omega``.

    Parameters
    ----------
    params : QuadrotorParams
        Mass (kg), inertia (kg m^2) and gravity (m/s^2); Table I for the paper.
    gains : barrierplan.controllers.geometric.TrackerGains
        The nominal SE(3) tracker's gains (N/m, N s/m, N m/rad, N m s/rad).

    Raises
    ------
    barrierplan.errors.ScenarioError
        ``params`` or ``gains`` is of the wrong type.

    Examples
    --------
    >>> q = QuadrotorSystem(QuadrotorParams.paper(), TrackerGains.default())
    >>> q.state_dim, q.input_dim, q.hover_input().tolist()
    (12, 4, [49.050000000000004, 0.0, 0.0, 0.0])
    """

    params: QuadrotorParams
    gains: object

    state_dim = quadrotor.STATE_DIM
    input_dim = quadrotor.INPUT_DIM
    input_labels = QUADROTOR_INPUT_LABELS
    # its functions broadcast over a trailing batch axis: batches fly batch-last (simulate.broadcasts)
    batch_last = True

    def __post_init__(self):
        for name, cls in (("params", QuadrotorParams), ("gains", TrackerGains)):
            if not isinstance(getattr(self, name), cls):
                raise ScenarioError(f"QuadrotorSystem: {name} must be a {cls.__name__}, "
                                    f"got {type(getattr(self, name)).__name__}")

    def drift(self, x):
        r"""Return f(x) of eq. (12), shape (12,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n,)
            f(x).
        """
        return quadrotor.drift(x, self.params)

    def input_matrix(self, x):
        r"""Return g_u(x), shape (12, 4).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n, m)
            g_u(x).
        """
        return quadrotor.input_matrix(x, self.params)

    def disturbance_matrix(self, x):
        r"""Return g_d(x), shape (12, 3).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n, 3)
            g_d(x), per N of d.
        """
        return quadrotor.disturbance_matrix(x, self.params)

    def dynamics(self, x, u, d):
        r"""Return dx/dt of eq. (12), shape (12,) (the written-out hot path, :func:`~barrierplan.systems.quadrotor.dynamics`).

        Parameters
        ----------
        x : array, shape (n,)
            The state.
        u : array, shape (m,)
            The input.
        d : array, shape (3,)
            The disturbance, a world-frame force, N.

        Returns
        -------
        array, shape (n,)
            dx/dt.
        """
        return quadrotor.dynamics(x, u, d, self.params)

    def rk4(self, x, u, d0, d_half, d1, dt):
        r"""Return the state after one RK4 step of eq. (12) (:func:`~barrierplan.systems.quadrotor.rk4`).

        Parameters
        ----------
        x : array, shape (n,)
            The state.
        u : array, shape (m,)
            The input, held.
        d0, d_half, d1 : array, shape (3,)
            The disturbance force at t, t + dt/2 and t + dt, N.
        dt : float
            The step, s.

        Returns
        -------
        array, shape (n,)
            The state at t + dt.
        """
        return quadrotor.rk4(x, u, d0, d_half, d1, dt, self.params)

    def thrust_axis(self, x):
        r"""Return :math:`R(\xi) e_3` of the state's attitude, shape (3,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (3,)
            A unit vector.
        """
        return quadrotor.thrust_axis(x[6:9])

    def kinematics(self, x):
        r"""Return r, a = R(ξ)e3 and their derivatives along eq. (12) (:func:`~barrierplan.barriers.quadrotor.quadrotor_kinematics`).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        Kinematics
            For the barrier's Lie derivatives in closed form.
        """
        return quadrotor_kinematics(x, self.params)

    def track(self, t, x, local):
        r"""Return the SE(3) tracker's (f_z*, τ*), shape (4,), following ``local``'s centre.

        Parameters
        ----------
        t : float
            Time, s.
        x : array, shape (n,)
            The state.
        local : barrierplan.barriers.reference.LocalReference
            The barrier centre's expansion about t (r0, ṙ0, r̈0; m, m/s, m/s^2).

        Returns
        -------
        array, shape (m,)
            The nominal input u*.
        """
        return track(t, x, local, self.gains, self.params)

    def qp_weights(self, lambda_f):
        r"""Return :math:`(\lambda_f, 1, 1, 1)`: λ_f weighs thrust (N) against torque (N m).

        Parameters
        ----------
        lambda_f : float
            ``[filter] lambda_f`` (> 0), thrust against torque.

        Returns
        -------
        array, shape (m,)
            The diagonal of W (> 0).
        """
        return qp_weights(lambda_f)

    def hover_input(self):
        r"""Return (m g, 0, 0, 0), N and N m.

        Returns
        -------
        array, shape (m,)
            The equilibrium input.
        """
        return quadrotor.hover_input(self.params)

    def sample_rest(self, keys, degenerate, settings):
        r"""Return (ξ, ω) for the certifier, (k, 6): tilts and rates in the settings' box, ω = 0 where ``degenerate``.

        Parameters
        ----------
        keys : tuple of 3 PRNG keys
            Random keys for the draws.
        degenerate : bool array, shape (k,)
            Samples on the degenerate set of footnote 3 (held at rest where that applies).
        settings : dict
            ``velocity_bound`` (m/s), ``tilt_bound`` (rad), ``rate_bound`` (rad/s) of
            :class:`~barrierplan.barriers.verify.CertifierSettings`.

        Returns
        -------
        array, shape (k, n - 6)
            The other states of the k samples.
        """
        k = degenerate.shape[0]
        tilt, rate = settings["tilt_bound"], settings["rate_bound"]
        # jax.random.uniform's values for the three keys, drawn in one pass (compiles faster)
        u_tilt, u_yaw, u_rate = uniform_draws(keys, ((k, 2), (k, 1), (k, 3)))
        ang = jnp.concatenate([scaled(u_tilt, -tilt, tilt), scaled(u_yaw, -math.pi, math.pi)], 1)
        om = scaled(u_rate, -rate, rate)
        return jnp.concatenate([ang, jnp.where(degenerate[:, None], 0.0, om)], axis=1)

    def trace_fields(self, x):
        r"""Return (ξ, ω), rad and rad/s.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        tuple of two arrays, shape (3,) each
            ``(euler, omega)``, rad and rad/s.
        """
        return x[6:9], x[9:12]


#: The double integrator's inputs' names with units (u is a world-frame force).
DOUBLE_INTEGRATOR_INPUT_LABELS = ("$u_x$ [N]", "$u_y$ [N]", "$u_z$ [N]")


@pytree_dataclass
class DoubleIntegratorSystem(SystemBase):
    r"""The 3-D double integrator with a PD tracker, as a :class:`~barrierplan.systems.protocol.System`.

    A point of mass m pushed by a world-frame force u (N) and the wind d (N),
    :math:`m\dot v = u + d` (gravity is taken as compensated: u is the force on top of it).
    State (r, v) (6,), input u (3,); no attitude, so eq. (13)'s axis is the constant
    :math:`e_3` and h0 depends on position alone. The tracker is the quadrotor's position
    loop, :math:`u^* = -k_x (r - r_0) - k_v (v - \dot r_0) + m \ddot r_0`; the QP weighs the
    three forces alike (W = I); the hover input is 0. In a scenario it is
    ``[vehicle] model = "double_integrator"`` with ``mass``, ``[tracker] kx, kv`` and the
    per-axis bound ``[vehicle] force_max`` (docs/formats.md).

    Parameters
    ----------
    mass : float
        m, kg (> 0); scenario default 5.0.
    kx : float
        Position gain, N/m (> 0); scenario default 10.0.
    kv : float
        Velocity gain, N s/m (> 0); scenario default 14.0.

    Raises
    ------
    barrierplan.errors.ScenarioError
        A value is not finite or not positive (the message names the key).

    Examples
    --------
    >>> from barrierplan.barriers.reference import Leg, LocalReference
    >>> di = DoubleIntegratorSystem(mass=2.0, kx=4.0, kv=4.0)
    >>> x = di.initial_state([1.0, 0.0, 0.0])
    >>> di.track(0.0, x, LocalReference.of(Leg.hold((0.0, 0.0, 0.0)), 0.0)).tolist()
    [-4.0, 0.0, 0.0]
    """

    mass: float
    kx: float
    kv: float

    state_dim = double_integrator.STATE_DIM
    input_dim = double_integrator.INPUT_DIM
    input_labels = DOUBLE_INTEGRATOR_INPUT_LABELS

    def __post_init__(self):
        if not is_concrete(self.mass, self.kx, self.kv):
            return
        object.__setattr__(self, "mass", positive("vehicle.mass", self.mass))
        object.__setattr__(self, "kx", positive("tracker.kx", self.kx))
        object.__setattr__(self, "kv", positive("tracker.kv", self.kv))

    def drift(self, x):
        r"""Return f(x) = (v, 0), shape (6,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n,)
            f(x).
        """
        return double_integrator.drift(x, self)

    def input_matrix(self, x):
        r"""Return g_u(x) = [0; I/m], shape (6, 3).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n, m)
            g_u(x).
        """
        return double_integrator.input_matrix(x, self)

    def disturbance_matrix(self, x):
        r"""Return g_d(x) = [0; I/m], shape (6, 3).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n, 3)
            g_d(x), per N of d.
        """
        return double_integrator.disturbance_matrix(x, self)

    def dynamics(self, x, u, d):
        r"""Return dx/dt = (v, (u + d)/m), shape (6,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.
        u : array, shape (m,)
            The input.
        d : array, shape (3,)
            The disturbance, a world-frame force, N.

        Returns
        -------
        array, shape (n,)
            dx/dt.
        """
        return double_integrator.dynamics(x, u, d, self)

    def kinematics(self, x):
        r"""Return r, v, :math:`\ddot r = (u + d)/m` and the constant axis :math:`e_3` (:math:`\dot a = \ddot a = 0`).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        Kinematics
            For the barrier's Lie derivatives in closed form.
        """
        zero, eye = jnp.zeros(3, x.dtype), jnp.eye(3, dtype=x.dtype)
        per_newton = tuple(eye[i] / self.mass for i in range(3))  # u and d enter alike
        return Kinematics(position=x[0:3], velocity=x[3:6], acceleration=zero,
                          acceleration_u=per_newton, acceleration_d=per_newton,
                          axis=self.thrust_axis(x), axis_rate=zero, axis_acceleration=zero,
                          axis_acceleration_u=(zero,) * 3, axis_acceleration_d=(zero,) * 3)

    def track(self, t, x, local):
        r"""Return the PD force u* (N), shape (3,), following ``local``'s centre at t (s).

        Parameters
        ----------
        t : float
            Time, s.
        x : array, shape (n,)
            The state.
        local : barrierplan.barriers.reference.LocalReference
            The barrier centre's expansion about t (r0, ṙ0, r̈0; m, m/s, m/s^2).

        Returns
        -------
        array, shape (m,)
            The nominal input u*.
        """
        r0, v0, a0 = reference_derivatives(local, t)
        return -self.kx * (x[0:3] - r0) - self.kv * (x[3:6] - v0) + self.mass * a0
