r"""The geometric SE(3) tracking controller of Lee, Leok & McClamroch (CDC 2010; the paper's [32]).

Tracks the barrier centre r0(t) of a :class:`~barrierplan.barriers.reference.Leg` with its
velocity and acceleration feed-forward (autodiff of ``reference`` in t) and a constant yaw.
World frame z up (Lee et al. use z down; signs adapted):

.. math::
    F = -k_x e_x - k_v e_v + m g e_3 + m \ddot r_0, \quad f_z = F \cdot R e_3, \quad
    b_{3d} = F/\|F\|, \; b_{2d} \propto b_{3d} \times b_{1d}, \; R_d = [b_{2d} \times b_{3d}, b_{2d}, b_{3d}],

.. math::
    e_R = \tfrac12 (R_d^T R - R^T R_d)^\vee, \quad e_\Omega = \Omega, \quad
    \tau = -k_R e_R - k_\Omega e_\Omega + \Omega \times J\Omega .

The desired angular velocity and acceleration (which need the jerk and snap of the
reference, and of the feedback terms) are set to zero: the attitude loop is much faster than
the position loop here (J = 0.01 kg m^2), and the safety filter, not the tracker, carries the
guarantees.
"""

from __future__ import annotations

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import is_concrete, positive
from barrierplan.barriers.reference import Leg, reference_derivatives
from barrierplan.systems.protocol import per_axis
from barrierplan.systems.quadrotor import QuadrotorParams, rotation_columns


@pytree_dataclass
class TrackerGains:
    r"""Gains of the SE(3) tracker.

    Parameters
    ----------
    kx : float
        Position gain, N/m (> 0).
    kv : float
        Velocity gain, N s/m (> 0).
    kR : float
        Attitude gain, N m / rad (> 0).
    kOmega : float
        Angular-rate gain, N m s / rad (> 0).
    yaw : float
        Constant desired yaw ψ_d, rad.

    Examples
    --------
    >>> g = TrackerGains.default()
    >>> float(g.kx), float(g.kv)
    (10.0, 14.0)
    """

    kx: float
    kv: float
    kR: float
    kOmega: float
    yaw: float = 0.0

    def __post_init__(self):
        if not is_concrete(self.kx, self.kv, self.kR, self.kOmega, self.yaw):
            return
        for key in ("kx", "kv", "kR", "kOmega"):
            object.__setattr__(self, key, positive(f"tracker.{key}", getattr(self, key)))
        from barrierplan._validate import finite_scalar

        object.__setattr__(self, "yaw", finite_scalar("tracker.yaw", self.yaw))

    @classmethod
    def default(cls) -> TrackerGains:
        r"""Gains for m = 5 kg, J = 0.01 I (Table I).

        Position loop: :math:`\omega_n = \sqrt{k_x/m} \approx 1.41` rad/s,
        :math:`\zeta = k_v / (2\sqrt{k_x m}) \approx 0.99`: adequate tracking of the smooth
        reference without wind, but a 30 N push would settle 30/k_x = 3 m off (outside the
        ε = 2 m tube) — the paper's observation that the nominal controller alone is not safe
        in strong wind. Attitude loop: :math:`\sqrt{k_R/J} = 20` rad/s,
        :math:`\zeta = k_\Omega / (2\sqrt{k_R J}) = 0.9`.

        Returns
        -------
        TrackerGains
            kx = 10 N/m, kv = 14 N s/m, kR = 4 N m/rad, kOmega = 0.36 N m s/rad, yaw = 0 rad.
        """
        return cls(kx=10.0, kv=14.0, kR=4.0, kOmega=0.36, yaw=0.0)


def track(t, x, leg: Leg, gains: TrackerGains, quad: QuadrotorParams):
    r"""Return the nominal input :math:`u^* = (f_z^*, \tau^*)`, shape (4,), tracking r0(t) of ``leg``.

    Parameters
    ----------
    t : float
        Time, s.
    x : array, shape (12,)
        Quadrotor state (r, v, ξ, ω).
    leg : Leg
        The leg whose centre is tracked.
    gains : TrackerGains
    quad : QuadrotorParams

    Returns
    -------
    array, shape (4,)
        Thrust (N) and body torques (N m).

    Examples
    --------
    >>> from barrierplan.systems.quadrotor import hover_input, make_state
    >>> q = QuadrotorParams.paper()
    >>> u = track(0.0, make_state([1.0, 2, 3]), Leg.hold((1.0, 2, 3)), TrackerGains.default(), q)
    >>> bool(jnp.allclose(u, hover_input(q)))
    True
    """
    # Written out on components: XLA's CPU backend ends a kernel at every reduction (the
    # norms, the 3-sums of Rd^T R), cross product and stack; on scalars the tracker is a few
    # kernels instead of nine (the same law, rounding aside).
    r, v, om = x[0:3], x[3:6], x[9:12]
    r0, v0, a0 = reference_derivatives(leg, t)
    m = quad.mass
    J = jnp.asarray(quad.inertia)
    # per_axis: x may be a batch-last batch (12, B), gravity's vector then a column
    F = -gains.kx * (r - r0) - gains.kv * (v - v0) + m * a0 + per_axis(jnp.array([0.0, 0.0, m * quad.gravity]), r)
    r1, r2, r3 = rotation_columns(x[6:9])
    f = (F[0], F[1], F[2])
    fz = _dot(f, r3)
    # unit vectors as 3-arrays (one kernel each; as scalars each component was one)
    b3v = F / jnp.sqrt(_dot(f, f))
    b3 = (b3v[0], b3v[1], b3v[2])
    # b2 = b3 x b1d / |b3 x b1d| with b1d = (cos yaw, sin yaw, 0)
    cy, sy = jnp.cos(gains.yaw), jnp.sin(gains.yaw)
    n2 = (-b3[2] * sy, b3[2] * cy, b3[0] * sy - b3[1] * cy)
    b2v = jnp.stack(n2) / jnp.sqrt(_dot(n2, n2))
    b2 = (b2v[0], b2v[1], b2v[2])
    b1 = _cross(b2, b3)
    # eR = vee(Rd^T R - R^T Rd) / 2, (Rd^T R)_ij = b_i . r_j
    eR = (0.5 * (_dot(b3, r2) - _dot(b2, r3)), 0.5 * (_dot(b1, r3) - _dot(b3, r1)),
          0.5 * (_dot(b2, r1) - _dot(b1, r2)))
    w = (om[0], om[1], om[2])
    gyro = _cross(w, (J[0] * w[0], J[1] * w[1], J[2] * w[2]))
    tau = [-gains.kR * e - gains.kOmega * wk + g for e, wk, g in zip(eR, w, gyro)]
    return jnp.stack([fz] + tau)


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
