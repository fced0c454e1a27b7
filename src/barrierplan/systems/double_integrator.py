r"""A 3-D double integrator, the simplest control-affine system with relative degree two.

State :math:`x = (p, v) \in \mathbb{R}^6`, input u (N, a force), disturbance d (N):
:math:`m\dot v = u + d`. It shows that :mod:`barrierplan.barriers` is not quadrotor-specific:
a position barrier has relative degree two here too, and h1 of eq. (14) works unchanged.
"""

from __future__ import annotations

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import is_concrete, positive

STATE_DIM = 6
INPUT_DIM = 3
DISTURBANCE_DIM = 3


@pytree_dataclass
class DoubleIntegratorParams:
    """Mass of the point, kg (> 0).

    Attributes
    ----------
    mass : float
        m, kg (> 0).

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
    """Return f(x) = (v, 0), shape (6,).

    Parameters
    ----------
    x : array, shape (6,)
        State (p, v): position, m, and velocity, m/s.
    p : DoubleIntegratorParams
        The point's mass.

    Returns
    -------
    array, shape (6,)
        The drift (m/s, m/s²).
    """
    return jnp.concatenate([x[3:6], jnp.zeros(3, dtype=x.dtype)])


def input_matrix(x, p: DoubleIntegratorParams):
    """Return g_u(x) = [0; I/m], shape (6, 3).

    Parameters
    ----------
    x : array, shape (6,)
        State (p, v): position, m, and velocity, m/s.
    p : DoubleIntegratorParams
        The point's mass.

    Returns
    -------
    array, shape (6, 3)
        Maps a force u (N) to dx/dt; 1/kg in the velocity rows.
    """
    return jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3) / p.mass]).astype(x.dtype)


def disturbance_matrix(x, p: DoubleIntegratorParams):
    """Return g_d(x) = [0; I/m], shape (6, 3).

    Parameters
    ----------
    x : array, shape (6,)
        State (p, v): position, m, and velocity, m/s.
    p : DoubleIntegratorParams
        The point's mass.

    Returns
    -------
    array, shape (6, 3)
        Maps a disturbance force d (N) to dx/dt; equal to g_u.
    """
    return input_matrix(x, p)


def dynamics(x, u, d, p: DoubleIntegratorParams):
    """Return dx/dt = f(x) + g_u u + g_d d, shape (6,).

    Parameters
    ----------
    x : array, shape (6,)
        State (p, v): position, m, and velocity, m/s.
    u : array, shape (3,)
        Control force, N.
    d : array, shape (3,)
        Disturbance force, N.
    p : DoubleIntegratorParams
        The point's mass.

    Returns
    -------
    array, shape (6,)
        (v, (u + d)/m): m/s and m/s².
    """
    return jnp.concatenate([x[3:6], (u + d) / p.mass])


class DoubleIntegrator:
    """The double integrator as a control-affine system for :mod:`barrierplan.barriers`."""

    state_dim = STATE_DIM
    input_dim = INPUT_DIM
    disturbance_dim = DISTURBANCE_DIM
    drift = staticmethod(drift)
    input_matrix = staticmethod(input_matrix)
    disturbance_matrix = staticmethod(disturbance_matrix)
