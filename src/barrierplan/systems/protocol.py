r"""The :class:`System` protocol: what a control-affine plant gives the closed loop.

Everything that flies, certifies or logs a plant (the jitted loop, the leg certifier, the
hybrid controller, the trace and its checks) reads the plant through this protocol only, so a
new robot is one class. A system is a frozen JAX pytree (its parameters are leaves, so one
compiled loop serves every value of them; use :func:`barrierplan.pytree_dataclass`) with:

* eq. (1)/(6) of the paper, :math:`\dot x = f(x) + g_u(x) u + g_d(x) d`: ``drift(x)`` (n,),
  ``input_matrix(x)`` (n, m), ``disturbance_matrix(x)`` (n, 3), d a world-frame force in N;
* its outputs: ``position(x)`` (3,) in m, ``velocity(x)`` (3,) in m/s with
  :math:`\dot r = v` (the certifier relies on it to put samples on :math:`h_1 = 0`), and the
  axis eq. (13) projects the deviation on, ``thrust_axis(x)`` (3,) — the quadrotor's
  :math:`R(\xi) e_3`; the constant :math:`e_3` for a system without attitude, which makes
  eq. (13) a function of position alone;
* its nominal tracker ``track(t, x, local)`` (m,): the input that follows the barrier centre
  :math:`r_0(t)` of a :class:`~barrierplan.barriers.reference.LocalReference`;
* the QP's metric ``qp_weights(lambda_f)`` (m,), the diagonal of W in
  :math:`(u - u^*)^T W (u - u^*)`;
* its state layout: ``compose(position, velocity, rest)`` and ``rest(x)`` (the n − 6 other
  states), ``initial_state(position)`` (at rest there) and ``hover_input()`` (the
  equilibrium input at rest);
* the part of the state box the leg certifier samples beyond position and velocity,
  ``sample_rest(keys, degenerate, settings)`` ((k, n − 6) for k samples; the quadrotor's
  attitudes up to ``tilt_bound`` and rates up to ``rate_bound``);
* ``trace_fields(x)``: the logged ``euler`` and ``omega`` (rad, rad/s; zeros without them),
  and ``input_labels``, the inputs' names with units for the report.

One member is optional, a speed-up: ``kinematics(x)`` returns the :class:`Kinematics` of x
(position and thrust axis with their first two time derivatives along eq. (6), affine in
u and d), from which the barrier's h1 and its Lie derivatives are written out in closed form
(:func:`~barrierplan.barriers.quadrotor.h1_lie_derivatives`); ``None``, or no such member,
means they are computed by autodiff through ``drift``, ``input_matrix`` and
``disturbance_matrix``, as for any plant. Both give the same numbers (to rounding).

:class:`SystemBase` gives every member but the dynamics and the tracker for the layout
:math:`x = (r, v, \text{rest})`, with no attitude (:math:`e_3`), W = I, a zero hover input and
no kinematics (autodiff); :class:`~barrierplan.controllers.plants.DoubleIntegratorSystem`
uses it as it is but for its kinematics (the
shipped plants live in :mod:`barrierplan.controllers.plants`, beside their trackers).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass

__all__ = ["Kinematics", "System", "SystemBase", "check_system", "per_axis"]


@pytree_dataclass
class Kinematics:
    r"""Position r and thrust axis a of one state with their time derivatives along eq. (6).

    Along :math:`\dot x = f(x) + g_u(x) u + g_d(x) d` (world frame throughout),
    :math:`\ddot r = \ddot r_f + A_u u + A_d d` and :math:`\ddot a = \ddot a_f + B_u u + B_d d`,
    while :math:`\dot r = v` and :math:`\dot a` are free of u and d (the barrier of eq. 13 has
    relative degree two). That is all the barrier's h1 (eq. 14) and its Lie derivatives
    need, so a plant that can give it (:meth:`SystemBase.kinematics`)
    gets them in closed form instead of by nested autodiff.

    Attributes
    ----------
    position, velocity : array, shape (3,)
        r (m) and :math:`\dot r = v` (m/s).
    acceleration : array, shape (3,)
        :math:`\ddot r_f`, the acceleration with u = 0, d = 0, m/s².
    acceleration_u : tuple of m arrays, shape (3,)
        The columns of :math:`A_u = \partial \ddot r / \partial u` (m/s² per unit of u):
        columns, not a (3, m) matrix, so that no kernel assembles one.
    acceleration_d : tuple of q arrays, shape (3,)
        The columns of :math:`A_d = \partial \ddot r / \partial d` (m/s² per N).
    axis, axis_rate : array, shape (3,)
        The unit axis a of eq. (13) and :math:`\dot a` (1/s).
    axis_acceleration : array, shape (3,)
        :math:`\ddot a_f`, with u = 0, d = 0, 1/s².
    axis_acceleration_u : tuple of m arrays, shape (3,)
        The columns of :math:`B_u = \partial \ddot a / \partial u` (1/s² per unit of u).
    axis_acceleration_d : tuple of q arrays, shape (3,)
        The columns of :math:`B_d = \partial \ddot a / \partial d` (1/s² per N).
    """

    position: object
    velocity: object
    acceleration: object
    acceleration_u: object
    acceleration_d: object
    axis: object
    axis_rate: object
    axis_acceleration: object
    axis_acceleration_u: object
    axis_acceleration_d: object


def per_axis(c, like):
    """Return the constant vector ``c`` shaped to scale ``like`` (k, ...) entry by entry: the batch-last layout's one rule.

    For a single state's vector (``like`` of shape (k,)) this is ``c`` itself; in the
    batch-last layout (k, B), B runs with each component a row, it is the column (k, 1), so a
    per-component constant (the inertia, gravity's axis, the barrier's weights, the QP's
    metric) scales each component's row of runs.

    Parameters
    ----------
    c : array_like, shape (k,)
        The constant (any units).
    like : array, shape (k, ...)
        The array it multiplies.

    Returns
    -------
    array, shape (k,) + (1,) * (like.ndim - 1)
        ``c``, reshaped.

    Examples
    --------
    >>> per_axis([1.0, 2.0, 3.0], jnp.ones((3, 5))).shape
    (3, 1)
    """
    return jnp.reshape(jnp.asarray(c), (-1,) + (1,) * (jnp.ndim(like) - 1))


@runtime_checkable
class System(Protocol):
    """A control-affine plant the closed loop can fly (see the module docstring).

    Attributes
    ----------
    state_dim : int
        n, the length of the state.
    input_dim : int
        m, the length of the input.
    input_labels : tuple of str
        The m inputs' names with units (e.g. ``"$f_z$ [N]"``), for the report's figure.
    """

    state_dim: int
    input_dim: int
    input_labels: tuple[str, ...]

    def drift(self, x) -> Any:
        r"""Return f(x), shape (n,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n,)
            f(x).
        """

    def input_matrix(self, x) -> Any:
        r"""Return g_u(x), shape (n, m).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n, m)
            g_u(x).
        """

    def disturbance_matrix(self, x) -> Any:
        r"""Return g_d(x), shape (n, 3), for a world-frame force d in N.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n, 3)
            g_d(x), per N of d.
        """

    def dynamics(self, x, u, d) -> Any:
        r"""Return dx/dt = f(x) + g_u(x) u + g_d(x) d, shape (n,).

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

    def position(self, x) -> Any:
        r"""Return the position r, m, shape (3,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (3,)
            r, m.
        """

    def velocity(self, x) -> Any:
        r"""Return the velocity v = dr/dt, m/s, shape (3,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (3,)
            v, m/s.
        """

    def thrust_axis(self, x) -> Any:
        r"""Return the unit axis of eq. (13) (R e3, or e3 without attitude), shape (3,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (3,)
            A unit vector.
        """

    def track(self, t, x, local) -> Any:
        r"""Return the nominal input u*, shape (m,), following the centre of ``local`` at t (s).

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

    def qp_weights(self, lambda_f) -> Any:
        r"""Return the diagonal of the QP's metric W, shape (m,), given ``[filter] lambda_f``.

        Parameters
        ----------
        lambda_f : float
            ``[filter] lambda_f`` (> 0), thrust against torque.

        Returns
        -------
        array, shape (m,)
            The diagonal of W (> 0).
        """

    def compose(self, position, velocity, rest) -> Any:
        r"""Return the state with this position (3,), velocity (3,) and other states (n − 6,).

        Parameters
        ----------
        position : array, shape (3,)
            m.
        velocity : array, shape (3,)
            m/s.
        rest : array, shape (n - 6,)
            The other states.

        Returns
        -------
        array, shape (n,)
            The state.
        """

    def rest(self, x) -> Any:
        r"""Return the n − 6 states that are neither position nor velocity.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n - 6,)
            The other states.
        """

    def initial_state(self, position) -> Any:
        r"""Return the state at rest at ``position`` (m), shape (n,).

        Parameters
        ----------
        position : array, shape (3,)
            m.

        Returns
        -------
        array, shape (n,)
            The state at rest.
        """

    def hover_input(self) -> Any:
        r"""Return the input that holds the state of :meth:`initial_state`, shape (m,).

        Returns
        -------
        array, shape (m,)
            The equilibrium input.
        """

    def sample_rest(self, keys, degenerate, settings) -> Any:
        r"""Return (k, n − 6) other states for the certifier's k samples (see the module docstring).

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

    def trace_fields(self, x) -> Any:
        r"""Return the logged ``(euler, omega)``, rad and rad/s, each (3,).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        tuple of two arrays, shape (3,) each
            ``(euler, omega)``, rad and rad/s.
        """


class SystemBase:
    r"""Defaults of :class:`System` for the layout :math:`x = (r, v, \text{rest})` without attitude.

    A subclass (a :func:`barrierplan.pytree_dataclass`) sets ``state_dim``, ``input_dim`` and
    ``input_labels`` and defines ``drift``, ``input_matrix``, ``disturbance_matrix`` and
    ``track``; it overrides the rest where its plant differs (an attitude, a weighted QP, a
    hover input that is not zero). A subclass whose functions also broadcast over a trailing
    batch axis (state (n, B), each component a row of runs) may set ``batch_last = True``:
    batches then fly batch-last, which is faster; by default they are vmapped
    (:func:`barrierplan.simulation.simulate.broadcasts`); :func:`per_axis` shapes its constants.
    """

    input_labels: tuple[str, ...] = ()
    batch_last = False

    def dynamics(self, x, u, d):
        r"""Return :math:`f(x) + g_u(x) u + g_d(x) d`, shape (n,).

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
        return self.drift(x) + self.input_matrix(x) @ u + self.disturbance_matrix(x) @ d

    def position(self, x):
        r"""Return ``x[0:3]``, m.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (3,)
            r, m.
        """
        return x[0:3]

    def velocity(self, x):
        r"""Return ``x[3:6]``, m/s.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (3,)
            v, m/s.
        """
        return x[3:6]

    def thrust_axis(self, x):
        r"""Return the constant :math:`e_3`: no attitude, so eq. (13) depends on position alone.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (3,)
            A unit vector.
        """
        return jnp.array([0.0, 0.0, 1.0], dtype=x.dtype)

    def kinematics(self, x):
        r"""Return None: no closed form is known, so the barrier is differentiated by autodiff.

        A plant that knows its :class:`Kinematics` overrides this (the shipped two do); the
        result must then agree with ``drift``, ``input_matrix`` and ``disturbance_matrix``.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        Kinematics or None
            None here.
        """
        return None

    def qp_weights(self, lambda_f):
        r"""Return ones (m,): every input weighs the same (``lambda_f`` is the quadrotor's).

        Parameters
        ----------
        lambda_f : float
            ``[filter] lambda_f`` (> 0), thrust against torque.

        Returns
        -------
        array, shape (m,)
            The diagonal of W (> 0).
        """
        return jnp.ones(self.input_dim)

    def compose(self, position, velocity, rest):
        r"""Return ``(position, velocity, rest)`` concatenated, shape (n,).

        Parameters
        ----------
        position : array, shape (3,)
            m.
        velocity : array, shape (3,)
            m/s.
        rest : array, shape (n - 6,)
            The other states.

        Returns
        -------
        array, shape (n,)
            The state.
        """
        return jnp.concatenate([jnp.asarray(position), jnp.asarray(velocity), jnp.asarray(rest)])

    def rest(self, x):
        r"""Return ``x[6:]``.

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        array, shape (n - 6,)
            The other states.
        """
        return x[6:]

    def initial_state(self, position):
        r"""Return the state at rest at ``position`` (m): velocity and every other state 0.

        Parameters
        ----------
        position : array, shape (3,)
            m.

        Returns
        -------
        array, shape (n,)
            The state at rest.
        """
        r = jnp.asarray(position, jnp.float64)
        return self.compose(r, jnp.zeros(3), jnp.zeros(self.state_dim - 6))

    def hover_input(self):
        r"""Return zeros (m,): no input is needed at rest.

        Returns
        -------
        array, shape (m,)
            The equilibrium input.
        """
        return jnp.zeros(self.input_dim)

    def sample_rest(self, keys, degenerate, settings):
        r"""Return zeros (k, n − 6): nothing beyond position and velocity is sampled.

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
        return jnp.zeros((degenerate.shape[0], self.state_dim - 6))

    def trace_fields(self, x):
        r"""Return zeros for ``euler`` and ``omega`` (no attitude).

        Parameters
        ----------
        x : array, shape (n,)
            The state.

        Returns
        -------
        tuple of two arrays, shape (3,) each
            ``(euler, omega)``, rad and rad/s.
        """
        z = jnp.zeros(3, dtype=x.dtype)
        return z, z


def check_system(system, where: str = "plant") -> None:
    """Raise ScenarioError unless ``system`` implements :class:`System` with consistent sizes.

    Parameters
    ----------
    system : object
        The candidate plant.
    where : str
        Names it in the message.

    Raises
    ------
    barrierplan.errors.ScenarioError
        A member is missing, or ``state_dim`` < 6, or ``input_labels`` is not ``input_dim`` long.
    """
    from barrierplan.errors import ScenarioError

    missing = [name for name in _MEMBERS if not hasattr(system, name)]
    if missing:
        raise ScenarioError(f"{where}: {type(system).__name__} is not a System: it lacks "
                            f"{', '.join(missing)} (see barrierplan.systems.protocol)")
    n, m = system.state_dim, system.input_dim
    if not (isinstance(n, int) and n >= 6 and isinstance(m, int) and m >= 1):
        raise ScenarioError(f"{where}: state_dim must be an integer >= 6 and input_dim >= 1, "
                            f"got {n!r} and {m!r}")
    if len(tuple(system.input_labels)) != m:
        raise ScenarioError(f"{where}: input_labels must name the {m} inputs, got "
                            f"{tuple(system.input_labels)!r}")


_MEMBERS = ("state_dim", "input_dim", "input_labels", "drift", "input_matrix",
            "disturbance_matrix", "dynamics", "position", "velocity", "thrust_axis", "track",
            "qp_weights", "compose", "rest", "initial_state", "hover_input", "sample_rest",
            "trace_fields")
