r"""Moving barrier centres r0(t) along legs between waypoints (Section IV).

A leg moves the centre from ``r_from`` to ``r_to``:
:math:`r_0(t) = r_{from}(1 - t_p(t)) + t_p(t) r_{to}` with the phase
:math:`t_p(t) = \sigma(\mathrm{clip}((t - t_{start}) / T, 0, 1))` and the septic smoothstep
:math:`\sigma(s) = 35s^4 - 84s^5 + 70s^6 - 20s^7`. σ has zero velocity, acceleration and jerk
at both ends, so r0 is C³ in t even across the clip: consecutive legs join smoothly and r0
stays put after the end. h1 (eq. 14) contains ṙ0 and its derivative r̈0, which needs C².

An invariance barrier is a leg with ``r_from == r_to`` (any duration, also 0).
"""

from __future__ import annotations

import math

import numpy as np

from barrierplan._jax import jax, jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import finite_array, finite_scalar, is_concrete, nonnegative
from barrierplan.errors import ScenarioError

#: max over s of sigma'(s) = 140 s^3 (1 - s)^3, at s = 1/2.
PEAK_SPEED_FACTOR = 35.0 / 16.0
#: max over s of |sigma''(s)| = 420 s^2 (1 - s)^2 |1 - 2s|, at s = (5 -+ sqrt 5) / 10.
PEAK_ACCELERATION_FACTOR = 84.0 / (5.0 * math.sqrt(5.0))


@pytree_dataclass
class Leg:
    """One reach (or invariance) leg of the barrier centre.

    Parameters
    ----------
    r_from, r_to : array_like, shape (3,)
        Start and end waypoints, m.
    t_start : float
        Time the leg starts, s.
    duration : float
        T_ij, s (>= 0; 0 only when r_from == r_to).

    Examples
    --------
    >>> leg = Leg(r_from=(0, 0, 0), r_to=(10, 0, 0), t_start=1.0, duration=4.0)
    >>> [float(reference(leg, t)[0]) for t in (0.0, 3.0, 9.0)]
    [0.0, 5.0, 10.0]
    """

    r_from: object
    r_to: object
    t_start: float
    duration: float

    def __post_init__(self):
        if not is_concrete(self.r_from, self.r_to, self.t_start, self.duration):
            return
        a = np.asarray(self.r_from)
        if a.ndim != 1:  # a batch of legs (K, 3): validate row by row
            a = finite_array("leg.r_from", self.r_from)
            b = finite_array("leg.r_to", self.r_to, a.shape)
            t0 = finite_array("leg.t_start", self.t_start, a.shape[:1])
            T = finite_array("leg.duration", self.duration, a.shape[:1])
            if (T < 0).any():
                raise ScenarioError(f"leg.duration: must be >= 0, got {T.tolist()}")
        else:
            a = finite_array("leg.r_from", self.r_from, (3,))
            b = finite_array("leg.r_to", self.r_to, (3,))
            t0 = finite_scalar("leg.t_start", self.t_start)
            T = nonnegative("leg.duration", self.duration)
            if T == 0.0 and not np.array_equal(a, b):
                raise ScenarioError(
                    f"leg.duration: a leg from {a.tolist()} to {b.tolist()} needs a positive "
                    "duration (see leg_duration)"
                )
        object.__setattr__(self, "r_from", a)
        object.__setattr__(self, "r_to", b)
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "duration", T)

    @classmethod
    def hold(cls, r, t_start: float = 0.0) -> Leg:
        """An invariance leg: the centre stays at ``r`` (m).

        Parameters
        ----------
        r : array_like, shape (3,)
            The held position, m.
        t_start : float, optional
            Time the leg starts, s (default 0).

        Returns
        -------
        Leg
            A leg of duration 0 from r to r.
        """
        return cls(r_from=r, r_to=r, t_start=t_start, duration=0.0)

    @property
    def t_end(self):
        """Time the centre reaches ``r_to``, s."""
        return self.t_start + self.duration


@pytree_dataclass
class LocalReference:
    r"""The second-order Taylor polynomial of a leg's centre about ``t0``.

    :math:`r_0(t_0) + \dot r_0(t_0)(t - t_0) + \tfrac12 \ddot r_0(t_0)(t - t_0)^2`: its value and
    first two time derivatives at ``t0`` are exactly those of the leg, which is all that h1
    (eq. 14, with ṙ0) and its Lie derivative (with r̈0) need at the current time. The
    simulator hands this to the barrier at each control update: the piecewise (clipped)
    phase is differentiated once per step instead of inside every autodiff pass.

    Attributes
    ----------
    t0 : scalar array
        Expansion time, s.
    r0 : array, shape (3,)
        :math:`r_0(t_0)`, m.
    v0 : array, shape (3,)
        :math:`\dot r_0(t_0)`, m/s.
    a0 : array, shape (3,)
        :math:`\ddot r_0(t_0)`, m/s².
    """

    t0: object
    r0: object
    v0: object
    a0: object

    @classmethod
    def of(cls, leg: Leg, t) -> LocalReference:
        """Expand ``leg`` about time t.

        Parameters
        ----------
        leg : Leg
            The leg.
        t : float or scalar array
            Expansion time, s.

        Returns
        -------
        LocalReference
            The Taylor polynomial about t.
        """
        r0, v0, a0 = reference_derivatives(leg, t)
        return cls(t0=jnp.asarray(t, jnp.float64), r0=r0, v0=v0, a0=a0)

    def position(self, t):
        """Return the polynomial at t, m, shape (3,).

        Parameters
        ----------
        t : float or scalar array
            Time, s.

        Returns
        -------
        array, shape (3,)
            The approximate centre, m.
        """
        dt = t - self.t0
        return self.r0 + dt * (self.v0 + (0.5 * dt) * self.a0)


def phase(leg: Leg, t):
    r"""Return :math:`t_p(t) \in [0, 1]`, the septic smoothstep of the clipped normalised time.

    Parameters
    ----------
    leg : Leg
        The leg.
    t : float or scalar array
        Time, s.

    Returns
    -------
    scalar array
        :math:`t_p`, dimensionless (1 for a leg of duration 0).
    """
    T = jnp.maximum(leg.duration, 1e-12)
    s = jnp.clip((t - leg.t_start) / T, 0.0, 1.0)
    s = jnp.where(leg.duration > 0.0, s, 1.0)
    s4 = s * s * s * s
    return s4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))


def reference(leg: Leg | LocalReference, t):
    """Return the barrier centre :math:`r_0(t)`, m, shape (3,) (C³ in t); also for a :class:`LocalReference`.

    Parameters
    ----------
    leg : Leg or LocalReference
        The leg (or its local expansion).
    t : float or scalar array
        Time, s.

    Returns
    -------
    array, shape (3,)
        :math:`r_0(t)`, m.
    """
    if isinstance(leg, LocalReference):
        return leg.position(t)
    tp = phase(leg, t)
    return jnp.asarray(leg.r_from) * (1.0 - tp) + tp * jnp.asarray(leg.r_to)


def reference_derivatives(leg: Leg | LocalReference, t):
    r"""Return :math:`(r_0, \dot r_0, \ddot r_0)` at t by forward-mode autodiff, each shape (3,).

    Parameters
    ----------
    leg : Leg or LocalReference
        The leg (or its local expansion).
    t : float or scalar array
        Time, s.

    Returns
    -------
    r0, v0, a0 : array, shape (3,)
        Centre (m), its velocity (m/s) and acceleration (m/s²).
    """
    t = jnp.asarray(t, dtype=jnp.float64)

    def vel(s):
        return jax.jvp(lambda u: reference(leg, u), (s,), (jnp.ones_like(s),))

    (r0, v0), (_, a0) = jax.jvp(vel, (t,), (jnp.ones_like(t),))
    return r0, v0, a0


def leg_duration(distance: float, max_speed: float, max_acceleration: float) -> float:
    r"""Return the shortest duration T (s) whose profile stays within the speed and acceleration limits.

    For the septic phase the peak speed is :math:`\tfrac{35}{16} D / T` and the peak
    acceleration :math:`\tfrac{84}{5\sqrt5} D / T^2`, so
    :math:`T = \max(\tfrac{35}{16} D / v_{max}, \sqrt{\tfrac{84}{5\sqrt5} D / a_{max}})`.

    Parameters
    ----------
    distance : float
        Straight-line distance of the leg, m (>= 0).
    max_speed : float
        m/s (> 0).
    max_acceleration : float
        m/s^2 (> 0).

    Returns
    -------
    float
        T in s (0 for distance 0).

    Raises
    ------
    barrierplan.errors.ScenarioError
        A value is negative, zero (for the limits) or not finite.

    Examples
    --------
    >>> round(leg_duration(10.0, 2.1875, 100.0), 12)
    10.0
    """
    from barrierplan._validate import positive

    d = nonnegative("distance", distance)
    v = positive("max_speed", max_speed)
    a = positive("max_acceleration", max_acceleration)
    return max(PEAK_SPEED_FACTOR * d / v, math.sqrt(PEAK_ACCELERATION_FACTOR * d / a))
