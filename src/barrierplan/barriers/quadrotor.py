r"""The quadrotor's reach / invariance barrier, eqs. (13)–(14) and Table I.

.. math::
    h_0(t, r, \xi) = \epsilon^2(1-\beta) - \|r - r_0(t)\|_W^2
        - \frac{\epsilon^2\beta}{\pi/2} a_1 \arctan\big(a_2 (r - r_0(t))^T R(\xi) e_3 + a_3\big),
    \qquad \|e\|_W^2 = \textstyle\sum_i w_i e_i^2 ,

:math:`h_1 = \gamma_1 h_0 + \mathcal{L}h_0` (eq. 14), and the QP constraint of Section IV,
:math:`\gamma_2 h_1 + \min_{d \in D} \mathcal{L}h_1 \ge 0`, written as
:math:`a^T u \ge b` with :math:`a = L_{g_u}h_1` and
:math:`b = -(\gamma_2 h_1 + \partial_t h_1 + L_f h_1 - d_{max}\|L_{g_d}h_1\|_1)`.

Since :math:`|a_1 \arctan(\cdot)| < \pi/2` when :math:`|a_1| \le 1`, the arctan term is greater than
:math:`-\epsilon^2\beta`, so :math:`h_0 \ge 0 \Rightarrow \|r - r_0\|_W^2 < \epsilon^2` (7a, 9b).

h0 depends on the state only through the position and the thrust axis, so h1 and its Lie
derivatives follow by the chain rule from those two and their first two time derivatives
(a plant's :class:`~barrierplan.systems.protocol.Kinematics`):
:func:`closed_form_lie_derivatives`, plain arithmetic on three-vectors that XLA compiles
into a handful of kernels (the nested autodiff of :func:`autodiff_h1_lie_derivatives`, kept
for plants without kinematics, took about four times the CPU time vmapped over 64 runs).
"""

from __future__ import annotations

import math

import numpy as np

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import finite_array, finite_scalar, is_concrete, positive
from barrierplan.barriers.barrier import (
    LieDerivatives,
    lie_derivatives,
    second_order_barrier,
)
from barrierplan.barriers.reference import Leg, reference, reference_derivatives
from barrierplan.errors import ScenarioError
from barrierplan.systems.disturbances import DisturbanceSet
from barrierplan.systems.protocol import Kinematics, per_axis
from barrierplan.systems.quadrotor import Quadrotor, QuadrotorParams, rotation, thrust_axis


@pytree_dataclass
class BarrierParams:
    r"""Parameters of eqs. (13)–(14) and the QP (Table I for :meth:`paper`).

    Parameters
    ----------
    epsilon : float
        Tube radius ε, m (> 0).
    beta : float
        β in (0, 1): the share of ε² given to the attitude (arctan) term.
    a1 : float
        :math:`|a_1| \le 1`. The paper states :math:`a_1 < 1`; that is not enough for
        negative :math:`a_1`: the arctan term then reaches :math:`+\epsilon^2\beta|a_1|`, and
        :math:`h_0 \ge 0` only gives :math:`\|r - r_0\|^2 < \epsilon^2(1 - \beta + \beta|a_1|)`,
        which exceeds ε² when :math:`a_1 < -1` (found by a property test).
    a2, a3 : float
        Slope (1/m) and offset of the arctan argument.
    gamma1, gamma2 : float
        Class-K gains of eq. (14) and of the QP (1/s, > 0).
    norm_weights : array_like, shape (3,)
        W of the weighted norm (> 0).

    Raises
    ------
    barrierplan.errors.ScenarioError
        A value violates the conditions above; the message names the ``barrier.*`` key.

    Examples
    --------
    >>> b = BarrierParams.paper()
    >>> float(b.epsilon), float(b.beta), b.norm_weights.tolist()
    (2.0, 0.05, [1.0, 1.0, 1.0])
    """

    epsilon: float
    beta: float
    a1: float
    a2: float
    a3: float
    gamma1: float
    gamma2: float
    norm_weights: object

    def __post_init__(self):
        vals = [getattr(self, k) for k in ("epsilon", "beta", "a1", "a2", "a3", "gamma1", "gamma2")]
        if not is_concrete(*vals, self.norm_weights):
            return
        for key in ("a2", "a3"):
            object.__setattr__(self, key, finite_scalar(f"barrier.{key}", getattr(self, key)))
        object.__setattr__(self, "epsilon", positive("barrier.epsilon", self.epsilon))
        object.__setattr__(self, "gamma1", positive("barrier.gamma1", self.gamma1))
        object.__setattr__(self, "gamma2", positive("barrier.gamma2", self.gamma2))
        beta = finite_scalar("barrier.beta", self.beta)
        if not 0.0 < beta < 1.0:
            raise ScenarioError(f"barrier.beta: must be in (0, 1), got {beta}; Table I uses 0.05")
        object.__setattr__(self, "beta", beta)
        a1 = finite_scalar("barrier.a1", self.a1)
        if not abs(a1) <= 1.0:
            raise ScenarioError(
                f"barrier.a1: must satisfy |a1| <= 1 (else h0 >= 0 no longer implies "
                f"||r - r0|| <= epsilon), got {a1}; Table I uses 0.25"
            )
        object.__setattr__(self, "a1", a1)
        w = finite_array("barrier.norm_weights", self.norm_weights, (3,))
        if not (w > 0).all():
            raise ScenarioError(f"barrier.norm_weights: every weight must be > 0, got {w.tolist()}")
        object.__setattr__(self, "norm_weights", w)

    @classmethod
    def paper(cls) -> BarrierParams:
        """Table I: ε = 2, β = 0.05, a1 = 0.25, a2 = 2, a3 = −2, γ1 = 1.5, γ2 = 4.5, W = I.

        Returns
        -------
        BarrierParams
            The paper's barrier parameters.
        """
        return cls(epsilon=2.0, beta=0.05, a1=0.25, a2=2.0, a3=-2.0, gamma1=1.5, gamma2=4.5,
                   norm_weights=(1.0, 1.0, 1.0))


def h0_axis(r, axis, r0, b: BarrierParams):
    r"""Return h0 of eq. (13) from position r, the thrust axis (R e3, or e3) and centre r0 (each (3,)).

    Parameters
    ----------
    r : array, shape (3,)
        Position, m.
    axis : array, shape (3,)
        The unit axis the deviation is projected on: :math:`R(\xi) e_3`, or :math:`e_3` for
        a system without attitude (:meth:`System.thrust_axis <barrierplan.systems.protocol.System.thrust_axis>`).
    r0 : array, shape (3,)
        Barrier centre, m.
    b : BarrierParams

    Returns
    -------
    scalar
        h0, m^2.
    """
    e, w = r - r0, jnp.asarray(b.norm_weights)
    # Sums of three terms written out: no reduce kernels, so XLA fuses h0 and its autodiff
    # passes into a few kernels (the closed loop's cost is dominated by the kernel count).
    n2 = w[0] * e[0] * e[0] + w[1] * e[1] * e[1] + w[2] * e[2] * e[2]
    proj = e[0] * axis[0] + e[1] * axis[1] + e[2] * axis[2]
    eps2 = b.epsilon * b.epsilon
    return eps2 * (1.0 - b.beta) - n2 - eps2 * b.beta / (math.pi / 2.0) * b.a1 * jnp.arctan(
        b.a2 * proj + b.a3
    )


def h0_value(r, euler, r0, b: BarrierParams):
    r"""Return h0 of eq. (13) from position r, Euler angles ξ and centre r0 (each (3,)).

    Parameters
    ----------
    r : array, shape (3,)
        Position, m.
    euler : array, shape (3,)
        (φ, θ, ψ), rad; the axis is :math:`R(\xi) e_3`.
    r0 : array, shape (3,)
        Barrier centre, m.
    b : BarrierParams

    Returns
    -------
    scalar
        h0, m^2.

    Examples
    --------
    >>> b = BarrierParams.paper()
    >>> z = jnp.zeros(3)
    >>> round(float(h0_value(z, z, z, b)), 12) == round(4 * 0.95 + 4 * 0.05 / (math.pi / 2) * 0.25 * math.atan(2.0), 12)
    True
    """
    return h0_axis(r, thrust_axis(euler), r0, b)


def h0(t, x, theta):
    r"""Return :math:`h_0(t, x)` of eq. (13) for the quadrotor state x (12,), theta = (BarrierParams, Leg).

    Parameters
    ----------
    t : float
        Time, s.
    x : array, shape (12,)
        Quadrotor state :math:`(r, v, \xi, \omega)`: m, m/s, rad, rad/s.
    theta : tuple
        ``(BarrierParams, Leg or LocalReference)``: the tube's parameters and its centre.

    Returns
    -------
    scalar array
        :math:`h_0`, m² (>= 0 inside the tube).
    """
    b, leg = theta
    return h0_value(x[0:3], x[6:9], reference(leg, t), b)


#: h1 of eq. (14): ``h1(t, x, ((BarrierParams, Leg), QuadrotorParams))``.
h1 = second_order_barrier(h0, Quadrotor, lambda theta: theta[0].gamma1)


def system_h0(t, x, theta):
    r"""Return :math:`h_0(t, x)` of eq. (13) for any System's state, theta = (BarrierParams, Leg, System).

    Parameters
    ----------
    t : float
        Time, s.
    x : array, shape (n,)
        The system's state.
    theta : tuple
        ``(BarrierParams, Leg or LocalReference, System)``: the System gives the position
        and the thrust axis of x.

    Returns
    -------
    scalar
        h0, m^2.
    """
    b, leg, system = theta
    return h0_axis(system.position(x), system.thrust_axis(x), reference(leg, t), b)


class _AsSystem:
    """A System instance in the ``drift(x, p)`` form of :mod:`barrierplan.barriers.barrier` (p is the System)."""

    @staticmethod
    def drift(x, p):
        return p.drift(x)

    @staticmethod
    def input_matrix(x, p):
        return p.input_matrix(x)

    @staticmethod
    def disturbance_matrix(x, p):
        return p.disturbance_matrix(x)


#: h1 of eq. (14) along any System: ``system_h1(t, x, ((BarrierParams, Leg, System), System))``.
system_h1 = second_order_barrier(system_h0, _AsSystem, lambda theta: theta[0].gamma1)


def quadrotor_kinematics(x, p: QuadrotorParams) -> Kinematics:
    r"""Return the :class:`~barrierplan.systems.protocol.Kinematics` of a quadrotor state (eq. 12).

    With the columns :math:`R e_1, R e_2, R e_3 = a` of :math:`R(\xi)` and the body rates ω:
    :math:`\ddot r = -g e_3 + (f_z a + d)/m`, :math:`\dot a = R(\omega \times e_3)` and
    :math:`\ddot a = R(\omega \times (\omega \times e_3)) + R(\dot\omega \times e_3)` with
    :math:`J\dot\omega = \tau - \omega \times J\omega`. Body rates, not Euler rates: the
    Euler-rate matrix T(ξ) (singular at θ = ±π/2) never enters.

    Parameters
    ----------
    x : array, shape (12,)
        State :math:`(r, v, \xi, \omega)`: m, m/s, rad, rad/s.
    p : QuadrotorParams
        Mass (kg), inertia (kg m²) and gravity (m/s²).

    Returns
    -------
    Kinematics
        m = 4 inputs :math:`(f_z, \tau)`, q = 3 disturbance forces.
    """
    R = rotation(x[6:9])
    c1, c2, a = R[:, 0], R[:, 1], R[:, 2]
    w1, w2, w3 = x[9], x[10], x[11]
    J = jnp.asarray(p.inertia)
    # times 1/J_k rather than divided by J_k: in the loop J is a constant, so 1/J_k is folded
    # and no division (each the end of an XLA kernel) is left (4 kernels per update fewer)
    iJ = 1.0 / J
    # J dw/dt = -w x Jw with u = 0, written out per component (no cross-product kernel)
    wd1 = (J[1] - J[2]) * w2 * w3 * iJ[0]
    wd2 = (J[2] - J[0]) * w3 * w1 * iJ[1]
    # w x e3 = (w2, -w1, 0); w x (w x e3) = (w1 w3, w2 w3, -(w1² + w2²))
    axis_rate = w2 * c1 - w1 * c2
    axis_acc = (w1 * w3 + wd2) * c1 + (w2 * w3 - wd1) * c2 - (w1 * w1 + w2 * w2) * a
    zero = jnp.zeros(3, x.dtype)
    # a torque τ_k adds (τ_k / J_k) e_k to dw/dt, and e1 x e3 = -e2, e2 x e3 = e1, e3 x e3 = 0
    return Kinematics(
        position=x[0:3], velocity=x[3:6],
        acceleration=jnp.array([0.0, 0.0, -1.0], x.dtype) * p.gravity,
        acceleration_u=(a / p.mass, zero, zero, zero),
        acceleration_d=_unit_columns(x.dtype, 1.0 / p.mass),
        axis=a, axis_rate=axis_rate, axis_acceleration=axis_acc,
        axis_acceleration_u=(zero, -c2 * iJ[0], c1 * iJ[1], zero),
        axis_acceleration_d=(zero, zero, zero),
    )


def _unit_columns(dtype, scale):
    """Return the columns of ``scale`` times the 3 x 3 identity, each (3,)."""
    eye = jnp.eye(3, dtype=dtype)
    return tuple(eye[i] * scale for i in range(3))


def plant_kinematics(x, plant) -> Kinematics | None:
    """Return the plant's :class:`~barrierplan.systems.protocol.Kinematics` at x, or None without a closed form.

    Parameters
    ----------
    x : array, shape (n,)
        State.
    plant : System or QuadrotorParams
        See :func:`h1_lie_derivatives`; a System without a ``kinematics`` member gives None.

    Returns
    -------
    Kinematics or None
    """
    if isinstance(plant, QuadrotorParams):
        return quadrotor_kinematics(x, plant)
    member = getattr(plant, "kinematics", None)
    return None if member is None else member(x)


def _dot(u, v):
    # three products written out: no reduce kernel (the loop's cost is its kernel count)
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _slope(z, b: BarrierParams):
    r""":math:`K a_2 / (1 + z^2)`, the derivative of eq. (13)'s :math:`K \arctan z` in :math:`p = e \cdot a`.

    One quotient: XLA computes a division in a kernel of its own, and a product of
    :math:`1/(1 + z^2)` with the constant was one more (3 fewer kernels in the loop, counted).
    """
    K = b.epsilon * b.epsilon * b.beta / (math.pi / 2.0) * b.a1
    return (K * b.a2) / (1.0 + z * z)


def h0_position_gradient(r, axis, r0, b: BarrierParams):
    r"""Return :math:`\nabla_r h_0` of eq. (13) at a fixed thrust axis, m, shape (3,).

    With :math:`e = r - r_0`, :math:`z = a_2\, e \cdot a + a_3` and
    :math:`K = \epsilon^2\beta a_1/(\pi/2)`:
    :math:`\nabla_r h_0 = -2 W e - K a_2 a / (1 + z^2)`. As :math:`\dot r = v`, this is also
    :math:`\partial h_1 / \partial v` when the axis and its rate do not depend on v.

    Parameters
    ----------
    r : array, shape (3,)
        Position, m.
    axis : array, shape (3,)
        The unit thrust axis a (:math:`R(\xi) e_3`).
    r0 : array, shape (3,)
        Barrier centre, m.
    b : BarrierParams

    Returns
    -------
    array, shape (3,)
        The gradient, m (h0 is in m², r in m).
    """
    e = r - r0
    w = per_axis(b.norm_weights, e)
    return -2.0 * w * e - _slope(b.a2 * _dot(e, axis) + b.a3, b) * axis


def closed_form_lie_derivatives(t, k: Kinematics, b: BarrierParams, leg) -> LieDerivatives:
    r"""Return h1 of eq. (14) and its Lie derivatives from the plant's kinematics, in closed form.

    With :math:`e = r - r_0(t)`, :math:`\dot e = v - \dot r_0`, :math:`p = e \cdot a`,
    :math:`z = a_2 p + a_3`, :math:`s = 1/(1 + z^2)` and :math:`K = \epsilon^2\beta a_1/(\pi/2)`:
    :math:`h_0 = \epsilon^2(1-\beta) - \|e\|_W^2 - K \arctan z` and
    :math:`h_1 = \gamma_1 h_0 + \dot h_0`, :math:`\dot h_0 = -2 e^T W \dot e - K a_2 s \dot p`,
    :math:`\dot p = \dot e \cdot a + e \cdot \dot a`. h1 is a function of
    :math:`(e, \dot e, a, \dot a)`; with its gradients :math:`G_e, G_{\dot e}, G_a, G_{\dot a}`,
    each Lie derivative is the chain rule along how that direction moves them:
    :math:`\partial_t` moves :math:`(e, \dot e)` by :math:`(-\dot r_0, -\ddot r_0)`; f moves
    :math:`(e, \dot e, a, \dot a)` by :math:`(v, \ddot r_f, \dot a, \ddot a_f)`; u and d move
    only :math:`\dot e` and :math:`\dot a`, by :math:`A_u, A_d` and :math:`B_u, B_d`.

    Parameters
    ----------
    t : float
        Time, s.
    k : Kinematics
        The plant's kinematics at the state.
    b : BarrierParams
    leg : Leg or LocalReference
        The barrier centre (its value and first two time derivatives at t are used).

    Returns
    -------
    LieDerivatives
        The same values as :func:`~barrierplan.barriers.barrier.lie_derivatives` of
        :data:`system_h1` (to rounding).
    """
    r0, v0, a0 = reference_derivatives(leg, jnp.asarray(t, jnp.float64))
    e, ed = k.position - r0, k.velocity - v0
    # per_axis: (3,) for one state, a column for a batch-last batch (3, B) of them
    w = per_axis(b.norm_weights, e)
    a, ad = k.axis, k.axis_rate
    we = w * e
    p, pd = _dot(e, a), _dot(ed, a) + _dot(e, ad)
    z = b.a2 * p + b.a3
    den = 1.0 + z * z
    eps2 = b.epsilon * b.epsilon
    K = eps2 * b.beta / (math.pi / 2.0) * b.a1
    ks = _slope(z, b)
    h0_ = eps2 * (1.0 - b.beta) - _dot(we, e) - K * jnp.arctan(z)
    h1_ = b.gamma1 * h0_ - 2.0 * _dot(we, ed) - ks * pd
    m2 = 2.0 * b.a2 * z * pd * ks / den  # -dks/dp * pd
    g_ed = -2.0 * we - ks * a  # = dh0/de as well
    g_e = b.gamma1 * g_ed - 2.0 * w * ed - ks * ad + m2 * a
    g_a = (m2 - b.gamma1 * ks) * e - ks * ed
    g_ad = -ks * e
    lgu = [_dot(g_ed, c) + _dot(g_ad, d) for c, d in zip(k.acceleration_u, k.axis_acceleration_u, strict=True)]
    lgd = [_dot(g_ed, c) + _dot(g_ad, d) for c, d in zip(k.acceleration_d, k.axis_acceleration_d, strict=True)]
    return LieDerivatives(
        h=h1_,
        dh_dt=-(_dot(g_e, v0) + _dot(g_ed, a0)),
        lf=_dot(g_e, k.velocity) + _dot(g_ed, k.acceleration) + _dot(g_a, ad) + _dot(g_ad, k.axis_acceleration),
        lgu=jnp.stack(lgu),
        lgd=jnp.stack(lgd),
    )


def h1_lie_derivatives(t, x, b: BarrierParams, leg: Leg, plant) -> LieDerivatives:
    """Return h1 and its Lie derivatives at (t, x) along the plant (for the QP).

    In closed form (:func:`closed_form_lie_derivatives`) when the plant gives its
    :class:`~barrierplan.systems.protocol.Kinematics` (the quadrotor, the double integrator),
    otherwise by forward-mode autodiff (:func:`autodiff_h1_lie_derivatives`).

    Parameters
    ----------
    t : float
        Time, s.
    x : array, shape (n,)
        State.
    b : BarrierParams
    leg : Leg or LocalReference
    plant : System or QuadrotorParams
        A :class:`~barrierplan.systems.protocol.System`, or the quadrotor's parameters alone
        (the 12-D model of eq. 12).

    Returns
    -------
    LieDerivatives
    """
    k = plant_kinematics(x, plant)
    if k is None:
        return autodiff_h1_lie_derivatives(t, x, b, leg, plant)
    return closed_form_lie_derivatives(t, k, b, leg)


def autodiff_h1_lie_derivatives(t, x, b: BarrierParams, leg: Leg, plant) -> LieDerivatives:
    """Return h1 and its Lie derivatives at (t, x) by nested forward autodiff (any plant).

    Parameters
    ----------
    t : float
        Time, s.
    x : array, shape (n,)
        State.
    b : BarrierParams
    leg : Leg or LocalReference
    plant : System or QuadrotorParams
        See :func:`h1_lie_derivatives`.

    Returns
    -------
    LieDerivatives
    """
    if isinstance(plant, QuadrotorParams):
        return lie_derivatives(h1, Quadrotor, t, x, ((b, leg), plant), plant)
    return lie_derivatives(system_h1, _AsSystem, t, x, ((b, leg, plant), plant), plant)


def barrier_constraint(t, x, b: BarrierParams, leg: Leg, plant, D: DisturbanceSet):
    r"""Return ``(a, c, lie)``: the QP constraint :math:`a^T u \ge c` of Section IV and h1's derivatives.

    :math:`a = L_{g_u}h_1` (m,), :math:`c = -(\gamma_2 h_1 + \partial_t h_1 + L_f h_1 + \min_{d \in D} L_{g_d}h_1 d)`
    with the minimum in closed form (:meth:`DisturbanceSet.robust_term`).

    Parameters
    ----------
    t : float
        Time, s.
    x : array, shape (n,)
        State.
    b : BarrierParams
    leg : Leg or LocalReference
    plant : System or QuadrotorParams
        See :func:`h1_lie_derivatives`.
    D : DisturbanceSet

    Returns
    -------
    tuple
        ``(a, c, lie)``: a (m,), c scalar, lie :class:`LieDerivatives`.
    """
    lie = h1_lie_derivatives(t, x, b, leg, plant)
    c = -(b.gamma2 * lie.h + lie.drift_term() + D.robust_term(lie.lgd))
    return lie.lgu, c, lie


def deviation(r, r0, b: BarrierParams):
    r"""Return :math:`\|r - r_0\|_W`, m.

    Parameters
    ----------
    r : array, shape (3,)
        Position, m.
    r0 : array, shape (3,)
        Barrier centre, m.
    b : BarrierParams
        Gives the weights W.

    Returns
    -------
    scalar array
        The weighted distance, m.
    """
    e, w = r - r0, jnp.asarray(b.norm_weights)
    return jnp.sqrt(w[0] * e[0] * e[0] + w[1] * e[1] * e[1] + w[2] * e[2] * e[2])


def h0_numpy(position, euler, reference_, b: BarrierParams) -> np.ndarray:
    r"""Return eq. (13) for time-first arrays (N, 3) in NumPy (an independent recomputation).

    Parameters
    ----------
    position : array_like, shape (N, 3)
        Positions r, m.
    euler : array_like, shape (N, 3)
        Euler angles :math:`(\phi, \theta, \psi)`, rad.
    reference_ : array_like, shape (N, 3)
        Barrier centres :math:`r_0(t)`, m.
    b : BarrierParams
        The barrier's parameters.

    Returns
    -------
    numpy.ndarray, shape (N,)
        :math:`h_0` at each sample, m².
    """
    position, euler, reference_ = (np.asarray(a, float) for a in (position, euler, reference_))
    phi, theta, psi = euler[:, 0], euler[:, 1], euler[:, 2]
    axis = np.stack([
        np.cos(psi) * np.sin(theta) * np.cos(phi) + np.sin(psi) * np.sin(phi),
        np.sin(psi) * np.sin(theta) * np.cos(phi) - np.cos(psi) * np.sin(phi),
        np.cos(theta) * np.cos(phi),
    ], axis=1)
    e = position - reference_
    n2 = (np.asarray(b.norm_weights) * e * e).sum(axis=1)
    proj = (e * axis).sum(axis=1)
    eps2 = float(b.epsilon) ** 2
    return eps2 * (1 - b.beta) - n2 - eps2 * b.beta / (math.pi / 2) * b.a1 * np.arctan(b.a2 * proj + b.a3)
