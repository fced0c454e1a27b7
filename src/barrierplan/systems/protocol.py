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

:class:`SystemBase` gives every member but the dynamics and the tracker for the layout
:math:`x = (r, v, \text{rest})`, with no attitude (:math:`e_3`), W = I and a zero hover input;
:class:`~barrierplan.systems.double_integrator.DoubleIntegratorSystem` uses it as it is.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from barrierplan._jax import jnp

__all__ = ["System", "SystemBase", "check_system"]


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
        """Return f(x), shape (n,)."""

    def input_matrix(self, x) -> Any:
        """Return g_u(x), shape (n, m)."""

    def disturbance_matrix(self, x) -> Any:
        """Return g_d(x), shape (n, 3), for a world-frame force d in N."""

    def dynamics(self, x, u, d) -> Any:
        """Return dx/dt = f(x) + g_u(x) u + g_d(x) d, shape (n,)."""

    def position(self, x) -> Any:
        """Return the position r, m, shape (3,)."""

    def velocity(self, x) -> Any:
        """Return the velocity v = dr/dt, m/s, shape (3,)."""

    def thrust_axis(self, x) -> Any:
        """Return the unit axis of eq. (13) (R e3, or e3 without attitude), shape (3,)."""

    def track(self, t, x, local) -> Any:
        """Return the nominal input u*, shape (m,), following the centre of ``local`` at t (s)."""

    def qp_weights(self, lambda_f) -> Any:
        """Return the diagonal of the QP's metric W, shape (m,), given ``[filter] lambda_f``."""

    def compose(self, position, velocity, rest) -> Any:
        """Return the state with this position (3,), velocity (3,) and other states (n − 6,)."""

    def rest(self, x) -> Any:
        """Return the n − 6 states that are neither position nor velocity."""

    def initial_state(self, position) -> Any:
        """Return the state at rest at ``position`` (m), shape (n,)."""

    def hover_input(self) -> Any:
        """Return the input that holds the state of :meth:`initial_state`, shape (m,)."""

    def sample_rest(self, keys, degenerate, settings) -> Any:
        """Return (k, n − 6) other states for the certifier's k samples (see the module docstring)."""

    def trace_fields(self, x) -> Any:
        """Return the logged ``(euler, omega)``, rad and rad/s, each (3,)."""


class SystemBase:
    r"""Defaults of :class:`System` for the layout :math:`x = (r, v, \text{rest})` without attitude.

    A subclass (a :func:`barrierplan.pytree_dataclass`) sets ``state_dim``, ``input_dim`` and
    ``input_labels`` and defines ``drift``, ``input_matrix``, ``disturbance_matrix`` and
    ``track``; it overrides the rest where its plant differs (an attitude, a weighted QP, a
    hover input that is not zero).
    """

    input_labels: tuple[str, ...] = ()

    def dynamics(self, x, u, d):
        """Return :math:`f(x) + g_u(x) u + g_d(x) d`, shape (n,)."""
        return self.drift(x) + self.input_matrix(x) @ u + self.disturbance_matrix(x) @ d

    def position(self, x):
        """Return ``x[0:3]``, m."""
        return x[0:3]

    def velocity(self, x):
        """Return ``x[3:6]``, m/s."""
        return x[3:6]

    def thrust_axis(self, x):
        """Return the constant :math:`e_3`: no attitude, so eq. (13) depends on position alone."""
        return jnp.array([0.0, 0.0, 1.0], dtype=x.dtype)

    def qp_weights(self, lambda_f):
        """Return ones (m,): every input weighs the same (``lambda_f`` is the quadrotor's)."""
        return jnp.ones(self.input_dim)

    def compose(self, position, velocity, rest):
        """Return ``(position, velocity, rest)`` concatenated, shape (n,)."""
        return jnp.concatenate([jnp.asarray(position), jnp.asarray(velocity), jnp.asarray(rest)])

    def rest(self, x):
        """Return ``x[6:]``."""
        return x[6:]

    def initial_state(self, position):
        """Return the state at rest at ``position`` (m): velocity and every other state 0."""
        r = jnp.asarray(position, jnp.float64)
        return self.compose(r, jnp.zeros(3), jnp.zeros(self.state_dim - 6))

    def hover_input(self):
        """Return zeros (m,): no input is needed at rest."""
        return jnp.zeros(self.input_dim)

    def sample_rest(self, keys, degenerate, settings):
        """Return zeros (k, n − 6): nothing beyond position and velocity is sampled."""
        return jnp.zeros((degenerate.shape[0], self.state_dim - 6))

    def trace_fields(self, x):
        """Return zeros for ``euler`` and ``omega`` (no attitude)."""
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
