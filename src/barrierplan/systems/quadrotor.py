r"""The 12-state quadrotor of eq. (12), written control- and disturbance-affine.

State :math:`x = (r, v, \xi, \omega) \in \mathbb{R}^{12}`: position r (m, world frame, z up),
velocity v (m/s, world), Euler angles :math:`\xi = (\phi, \theta, \psi)` (rad; roll, pitch,
yaw with :math:`R(\xi) = R_z(\psi) R_y(\theta) R_x(\phi)`, body to world) and body angular
rates :math:`\omega` (rad/s, body frame). Input :math:`u = (f_z, \tau)`: collective thrust
(N, along the body z axis) and body torques (N m). Disturbance d: a force (N, world frame).

.. math::
    m \ddot r = -m g e_3 + f_z R(\xi) e_3 + d, \quad
    \dot\xi = T(\xi)\omega, \quad J\dot\omega = \tau - \omega \times J\omega ,

i.e. :math:`\dot x = f(x) + g_u(x) u + g_d(x) d` with :func:`drift`, :func:`input_matrix`
and :func:`disturbance_matrix`. All functions are pure JAX functions of one state; batch
them with ``jax.vmap``. The simulator's hot path (:func:`dynamics`, :func:`rk4`,
:func:`rotation_columns`, :func:`thrust_axis`) also broadcasts over trailing batch axes: a
state of shape (12, B) is B states, each component a contiguous (B,) row (the batch-last
layout of :mod:`barrierplan.simulation.simulate`).
"""

from __future__ import annotations

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import finite_array, is_concrete, positive
from barrierplan.systems.protocol import per_axis
from barrierplan.systems.trig import sin_cos

STATE_DIM = 12
INPUT_DIM = 4
DISTURBANCE_DIM = 3

E3 = (0.0, 0.0, 1.0)


@pytree_dataclass
class QuadrotorParams:
    """Physical parameters of eq. (12) (Table I for :meth:`paper`).

    Parameters
    ----------
    mass : float
        m, kg (> 0).
    inertia : array_like, shape (3,)
        Diagonal of J, kg m^2 (> 0), body frame.
    gravity : float
        g, m/s^2 (> 0).

    Raises
    ------
    barrierplan.errors.ScenarioError
        A value is not finite or not positive (the message names the ``vehicle.*`` key).

    Examples
    --------
    >>> p = QuadrotorParams.paper()
    >>> float(p.mass), p.inertia.tolist(), float(p.gravity)
    (5.0, [0.01, 0.01, 0.01], 9.81)
    """

    mass: float
    inertia: object
    gravity: float

    def __post_init__(self):
        if not is_concrete(self.mass, self.inertia, self.gravity):
            return
        object.__setattr__(self, "mass", positive("vehicle.mass", self.mass))
        inertia = finite_array("vehicle.inertia", self.inertia, (3,))
        if not (inertia > 0).all():
            from barrierplan.errors import ScenarioError

            raise ScenarioError(
                f"vehicle.inertia: every entry must be > 0, got {inertia.tolist()}"
            )
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "gravity", positive("vehicle.gravity", self.gravity))

    @classmethod
    def paper(cls) -> QuadrotorParams:
        """Table I: m = 5 kg, J = 0.01 I kg m^2, g = 9.81 m/s^2.

        Returns
        -------
        QuadrotorParams
            The paper's vehicle.
        """
        return cls(mass=5.0, inertia=(0.01, 0.01, 0.01), gravity=9.81)


def _trig(euler):
    """Return (cos, sin) of the Euler angles, each (3,) (:mod:`~barrierplan.systems.trig`: vectorisable)."""
    s, c = sin_cos(euler)
    return c, s


def rotation(euler):
    r"""Return :math:`R(\xi) = R_z(\psi) R_y(\theta) R_x(\phi)` (body to world), shape (3, 3).

    Parameters
    ----------
    euler : array, shape (3,)
        :math:`\xi = (\phi, \theta, \psi)`, roll, pitch, yaw, rad.

    Returns
    -------
    array, shape (3, 3)
        The rotation matrix (dimensionless).

    Examples
    --------
    >>> import numpy as np
    >>> np.allclose(rotation(jnp.array([0.0, 0.0, np.pi / 2])) @ jnp.array([1.0, 0, 0]), [0, 1, 0])
    True
    """
    r1, r2, r3 = rotation_columns(euler)
    return jnp.array([[r1[i], r2[i], r3[i]] for i in range(3)])


def rotation_columns(euler):
    r"""Return the columns of :math:`R(\xi)` (:func:`rotation`), each a tuple of three scalars.

    For code written on components: slicing the components out of the (3, 3) array ends
    XLA's kernel there, while the scalars fuse with what reads them (the tracker).

    Parameters
    ----------
    euler : array, shape (3,)
        :math:`\xi = (\phi, \theta, \psi)`, rad.

    Returns
    -------
    tuple of three tuples of scalar arrays
        :math:`R e_1, R e_2, R e_3` (dimensionless).
    """
    return _columns_of(*_trig(euler))


def _columns_of(c, s):
    """The columns of R(ξ) from the cosines and sines of the Euler angles, each (3,): the one formula of R."""
    (cf, ct, cp), (sf, st, sp) = c, s
    return ((cp * ct, sp * ct, -st), (cp * st * sf - sp * cf, sp * st * sf + cp * cf, ct * sf),
            (cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf))


def thrust_axis(euler):
    r"""Return the body z axis in the world frame, :math:`R(\xi) e_3`, shape (3,).

    Parameters
    ----------
    euler : array, shape (3,)
        :math:`\xi = (\phi, \theta, \psi)`, roll, pitch, yaw, rad.

    Returns
    -------
    array, shape (3,)
        A unit vector, world frame.
    """
    return _axis_of(*_trig(euler))


def _axis_of(c, s):
    """:math:`R(\\xi) e_3` from the cosines and sines of the Euler angles, each (3,)."""
    return jnp.array(_columns_of(c, s)[2])


def euler_rate_matrix(euler):
    r"""Return :math:`T(\xi)` with :math:`\dot\xi = T(\xi)\omega` (body rates), shape (3, 3).

    Singular at :math:`\theta = \pm\pi/2` (gimbal lock), as every Euler-angle chart is.

    Parameters
    ----------
    euler : array, shape (3,)
        :math:`\xi = (\phi, \theta, \psi)`, roll, pitch, yaw, rad.

    Returns
    -------
    array, shape (3, 3)
        T, mapping body rates (rad/s) to Euler-angle rates (rad/s).
    """
    phi, theta = euler[0], euler[1]
    sf, cf = sin_cos(phi)
    st, ct = sin_cos(theta)
    tt = st / ct
    return jnp.array(
        [
            [1.0, sf * tt, cf * tt],
            [0.0, cf, -sf],
            [0.0, sf / ct, cf / ct],
        ]
    )


def euler_rates(euler, omega):
    r"""Return :math:`\dot\xi = T(\xi)\omega`, shape (3,) (written out: no matrix product on the hot path).

    Parameters
    ----------
    euler : array, shape (3,)
        :math:`\xi = (\phi, \theta, \psi)`, roll, pitch, yaw, rad.
    omega : array, shape (3,)
        Body angular rates :math:`\omega`, rad/s.

    Returns
    -------
    array, shape (3,)
        :math:`\dot\xi`, rad/s.
    """
    return _rates_of(*_trig(euler), omega)


def _rates_of(c, s, omega):
    """:math:`T(\\xi)\\omega` from the cosines and sines of the Euler angles, each (3,)."""
    (cf, ct, _), (sf, st, _) = c, s
    p, q, r = omega[0], omega[1], omega[2]
    a = sf * q + cf * r
    return jnp.stack([p + st * a / ct, cf * q - sf * r, a / ct])


def split_state(x):
    """Return ``(r, v, xi, omega)``, each shape (3,), of a state of shape (12,).

    Parameters
    ----------
    x : array, shape (12,)
        A quadrotor state.

    Returns
    -------
    r, v, xi, omega : array, shape (3,)
        Position (m), velocity (m/s), Euler angles (rad), body rates (rad/s).
    """
    return x[0:3], x[3:6], x[6:9], x[9:12]


def drift(x, p: QuadrotorParams):
    r"""Return f(x) of eq. (12), shape (12,): :math:`(v, -g e_3, T(\xi)\omega, -J^{-1}(\omega\times J\omega))`.

    Parameters
    ----------
    x : array, shape (12,)
        State :math:`(r, v, \xi, \omega)`: m, m/s, rad, rad/s.
    p : QuadrotorParams
        Mass, inertia and gravity.

    Returns
    -------
    array, shape (12,)
        f(x): m/s, m/s², rad/s, rad/s².
    """
    _, v, xi, om = split_state(x)
    J = jnp.asarray(p.inertia)
    acc = jnp.array([0.0, 0.0, -1.0]) * p.gravity
    xidot = euler_rates(xi, om)
    omdot = -jnp.cross(om, J * om) / J
    return jnp.concatenate([v, acc, xidot, omdot])


def input_matrix(x, p: QuadrotorParams):
    r"""Return :math:`g_u(x)`, shape (12, 4), for u = (f_z, tau_1, tau_2, tau_3).

    Parameters
    ----------
    x : array, shape (12,)
        State :math:`(r, v, \xi, \omega)`: m, m/s, rad, rad/s.
    p : QuadrotorParams
        Mass, inertia and gravity.

    Returns
    -------
    array, shape (12, 4)
        Column 0 maps thrust f_z (N) to :math:`\dot v` (1/kg); columns 1-3 map torques (N m)
        to :math:`\dot\omega` (1/(kg m²)).
    """
    xi = x[6:9]
    J = jnp.asarray(p.inertia)
    z = jnp.zeros((3, 3), dtype=x.dtype)
    col = jnp.concatenate([jnp.zeros(3), thrust_axis(xi) / p.mass, jnp.zeros(6)])
    tau = jnp.concatenate([z, z, z, jnp.eye(3) / J[:, None]])
    return jnp.concatenate([col[:, None], tau], axis=1)


def disturbance_matrix(x, p: QuadrotorParams):
    r"""Return :math:`g_d(x)`, shape (12, 3): a world-frame force d enters :math:`\dot v` as d / m.

    Parameters
    ----------
    x : array, shape (12,)
        State :math:`(r, v, \xi, \omega)`: m, m/s, rad, rad/s.
    p : QuadrotorParams
        Mass, inertia and gravity.

    Returns
    -------
    array, shape (12, 3)
        I/m (1/kg) in the velocity rows, zero elsewhere.
    """
    z = jnp.zeros((3, 3), dtype=x.dtype)
    return jnp.concatenate([z, jnp.eye(3) / p.mass, z, z])


def dynamics(x, u, d, p: QuadrotorParams):
    r"""Return :math:`\dot x = f(x) + g_u(x) u + g_d(x) d`, shape (12,).

    Written out directly (not through the matrices) because it is the simulator's hot path;
    a test checks it against the affine form.

    Parameters
    ----------
    x : array, shape (12,)
        State :math:`(r, v, \xi, \omega)`: m, m/s, rad, rad/s.
    u : array, shape (4,)
        Input :math:`(f_z, \tau)`: thrust, N, and body torques, N m.
    d : array, shape (3,)
        Disturbance force, N, world frame.
    p : QuadrotorParams
        Mass, inertia and gravity.

    Returns
    -------
    array, shape (12,)
        :math:`\dot x`: m/s, m/s², rad/s, rad/s².

    Examples
    --------
    >>> p = QuadrotorParams.paper()
    >>> x = jnp.zeros(12)
    >>> bool(jnp.abs(dynamics(x, hover_input(p), jnp.zeros(3), p)).max() < 1e-12)
    True
    """
    return _dynamics_of(x, u, d, p, _trig(x[6:9]))


def _dynamics_of(x, u, d, p: QuadrotorParams, trig):
    """:func:`dynamics` with ``trig`` = (cos, sin) of x's Euler angles, each (3,), given."""
    _, v, _, om = split_state(x)
    # per_axis: the same values for one state (12,) and a batch-last batch (12, B)
    J = per_axis(p.inertia, om)
    acc = (u[0] * _axis_of(*trig) + d) / p.mass - per_axis(jnp.array([0.0, 0.0, 1.0]), v) * p.gravity
    xidot = _rates_of(*trig, om)
    omdot = (u[1:4] - jnp.cross(om, J * om, axis=0)) / J
    return jnp.concatenate([v, acc, xidot, omdot])


def _shifted(trig, delta):
    r"""(cos, sin) of :math:`\xi + \delta` from ``trig`` = (cos, sin) of :math:`\xi`, by the addition theorems.

    :math:`\sin\delta` and :math:`\cos\delta - 1` by their Taylor series to
    :math:`\delta^{11}` and :math:`\delta^{10}`; the first terms left out,
    :math:`\delta^{13}/13!` and :math:`\delta^{12}/12!`, are below the rounding of the
    result for :math:`|\delta| \le 0.3` rad: an RK4 stage's increment at Euler-angle rates
    up to 300 rad/s with a 1 ms step (the quadrotor's are a few rad/s; a test checks the
    step against RK4 of :func:`dynamics` at body rates up to 40 rad/s). For larger increments
    (a coarse ``dt``, a tumbling vehicle) the series' error, about
    :math:`|\delta|^{13}/13!`, stays far below RK4's own error at such a step (of order
    :math:`|\delta|^5/5!`), so it never decides the result. A few multiplications instead of
    a full :func:`~barrierplan.systems.trig.sin_cos` (reduction, two polynomials).
    """
    c, s = trig
    z = delta * delta
    sd = delta + (delta * z) * (-1.0 / 6 + z * (1.0 / 120 + z * (-1.0 / 5040 + z * (1.0 / 362880 - z / 39916800))))
    cm = z * (-0.5 + z * (1.0 / 24 + z * (-1.0 / 720 + z * (1.0 / 40320 - z / 3628800))))
    # divided by a 1 XLA cannot prove (as sin_cos is): computed once per stage instead of
    # copied into each of the stage's 12 outputs; a batch of 256 campaign flights 1.52 ->
    # 1.75 M drone-steps per CPU-second (one process, alternating), a single flight within
    # 1% (3 kernels more per update)
    one = 0.0 * delta + 1.0
    return (c + (c * cm - s * sd)) / one, (s + (s * cm + c * sd)) / one


def rk4(x, u, d0, d_half, d1, dt, p: QuadrotorParams):
    r"""One classical RK4 step of eq. (12) with u held and the force d0 at t, d_half at t + dt/2, d1 at t + dt.

    The same stages as RK4 of :func:`dynamics`, except that the Euler angles' sines and
    cosines at stages 2-4 come from those at the step's start by the addition theorems
    (:func:`_shifted`, exact to rounding for the stage increments of a 1 ms step): a full
    sine and cosine was the costliest part of a closed-loop step (a 3-vector's reduction and
    two polynomials in a kernel of its own, per stage). The start's pair is the one the
    control update computes for the same state.

    Parameters
    ----------
    x : array, shape (12,)
        State at t: m, m/s, rad, rad/s.
    u : array, shape (4,)
        Input, held: N and N m.
    d0, d_half, d1 : array, shape (3,)
        The disturbance force at t, t + dt/2 and t + dt, N.
    dt : float
        Step, s.
    p : QuadrotorParams
        Mass, inertia and gravity.

    Returns
    -------
    array, shape (12,)
        State at t + dt.
    """
    trig = _trig(x[6:9])
    k1 = _dynamics_of(x, u, d0, p, trig)
    x2 = x + 0.5 * dt * k1
    k2 = _dynamics_of(x2, u, d_half, p, _shifted(trig, x2[6:9] - x[6:9]))
    x3 = x + 0.5 * dt * k2
    k3 = _dynamics_of(x3, u, d_half, p, _shifted(trig, x3[6:9] - x[6:9]))
    x4 = x + dt * k3
    k4 = _dynamics_of(x4, u, d1, p, _shifted(trig, x4[6:9] - x[6:9]))
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def hover_input(p: QuadrotorParams):
    """Return the input that holds a level hover, (m g, 0, 0, 0), shape (4,).

    Parameters
    ----------
    p : QuadrotorParams
        Mass and gravity.

    Returns
    -------
    array, shape (4,)
        Thrust m g (N) and zero torques (N m).
    """
    return jnp.array([p.mass * p.gravity, 0.0, 0.0, 0.0])


def make_state(position, velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)):
    r"""Assemble a state of shape (12,) from its four parts.

    Parameters
    ----------
    position : array_like, shape (3,)
        r, m, world frame.
    velocity : array_like, shape (3,), optional
        v, m/s, world frame (default at rest).
    euler : array_like, shape (3,), optional
        :math:`\xi = (\phi, \theta, \psi)`, rad (default level).
    omega : array_like, shape (3,), optional
        Body rates, rad/s (default zero).

    Returns
    -------
    array, shape (12,)
        The state :math:`(r, v, \xi, \omega)`.
    """
    return jnp.concatenate(
        [jnp.asarray(position, float), jnp.asarray(velocity, float),
         jnp.asarray(euler, float), jnp.asarray(omega, float)]
    )


class Quadrotor:
    """The quadrotor as a control-affine system (drift, g_u, g_d) for :mod:`barrierplan.barriers`."""

    state_dim = STATE_DIM
    input_dim = INPUT_DIM
    disturbance_dim = DISTURBANCE_DIM
    drift = staticmethod(drift)
    input_matrix = staticmethod(input_matrix)
    disturbance_matrix = staticmethod(disturbance_matrix)
