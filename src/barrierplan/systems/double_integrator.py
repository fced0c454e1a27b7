r"""A 3-D double integrator, the simplest control-affine system with relative degree two.

State :math:`x = (p, v) \in \mathbb{R}^6`, input u (N, a force), disturbance d (N):
:math:`m\dot v = u + d`. It shows that :mod:`barrierplan.barriers` is not quadrotor-specific:
a position barrier has relative degree two here too, and h1 of eq. (14) works unchanged.
"""

from __future__ import annotations

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import is_concrete, positive
from barrierplan.systems.protocol import SystemBase

STATE_DIM = 6
INPUT_DIM = 3
DISTURBANCE_DIM = 3


@pytree_dataclass
class DoubleIntegratorParams:
    """Mass of the point, kg (> 0).

    Examples
    --------
    >>> float(DoubleIntegratorParams(mass=2.0).mass)
    2.0
    """

    mass: float

    def __post_init__(self):
        if is_concrete(self.mass):
            object.__setattr__(self, "mass", positive("mass", self.mass))


def drift(x, p: DoubleIntegratorParams):
    """Return f(x) = (v, 0), shape (6,)."""
    return jnp.concatenate([x[3:6], jnp.zeros(3, dtype=x.dtype)])


def input_matrix(x, p: DoubleIntegratorParams):
    """Return g_u(x) = [0; I/m], shape (6, 3)."""
    return jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3) / p.mass]).astype(x.dtype)


def disturbance_matrix(x, p: DoubleIntegratorParams):
    """Return g_d(x) = [0; I/m], shape (6, 3)."""
    return input_matrix(x, p)


def dynamics(x, u, d, p: DoubleIntegratorParams):
    """Return dx/dt = f(x) + g_u u + g_d d, shape (6,)."""
    return jnp.concatenate([x[3:6], (u + d) / p.mass])


class DoubleIntegrator:
    """The double integrator as a control-affine system for :mod:`barrierplan.barriers`."""

    state_dim = STATE_DIM
    input_dim = INPUT_DIM
    disturbance_dim = DISTURBANCE_DIM
    drift = staticmethod(drift)
    input_matrix = staticmethod(input_matrix)
    disturbance_matrix = staticmethod(disturbance_matrix)


#: The inputs' names with units, for the report (u is a world-frame force).
INPUT_LABELS = ("$u_x$ [N]", "$u_y$ [N]", "$u_z$ [N]")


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

    state_dim = STATE_DIM
    input_dim = INPUT_DIM
    input_labels = INPUT_LABELS

    def __post_init__(self):
        if not is_concrete(self.mass, self.kx, self.kv):
            return
        object.__setattr__(self, "mass", positive("vehicle.mass", self.mass))
        object.__setattr__(self, "kx", positive("tracker.kx", self.kx))
        object.__setattr__(self, "kv", positive("tracker.kv", self.kv))

    def drift(self, x):
        """Return f(x) = (v, 0), shape (6,)."""
        return drift(x, self)

    def input_matrix(self, x):
        """Return g_u(x) = [0; I/m], shape (6, 3)."""
        return input_matrix(x, self)

    def disturbance_matrix(self, x):
        """Return g_d(x) = [0; I/m], shape (6, 3)."""
        return disturbance_matrix(x, self)

    def dynamics(self, x, u, d):
        """Return dx/dt = (v, (u + d)/m), shape (6,)."""
        return dynamics(x, u, d, self)

    def track(self, t, x, local):
        """Return the PD force u* (N), shape (3,), following ``local``'s centre at t (s)."""
        from barrierplan.barriers.reference import reference_derivatives

        r0, v0, a0 = reference_derivatives(local, t)
        return -self.kx * (x[0:3] - r0) - self.kv * (x[3:6] - v0) + self.mass * a0
