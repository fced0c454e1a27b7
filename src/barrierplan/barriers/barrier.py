r"""Time-varying barrier functions of control-affine systems, differentiated by autodiff.

A *system* is any object with pure JAX functions ``drift(x, p)`` (n,), ``input_matrix(x, p)``
(n, m) and ``disturbance_matrix(x, p)`` (n, q) for eq. (6),
:math:`\dot x = f(x) + g_u(x) u + g_d(x) d`. A *barrier* is any pure JAX function
``h(t, x, theta)`` returning a scalar, ``theta`` a pytree of parameters. Nothing here knows
about quadrotors.

Along the flow,

.. math::
    \mathcal{L}h(t, x, u, d) = \partial_t h + L_f h + L_{g_u} h\, u + L_{g_d} h\, d ,

and for relative degree two (:math:`L_{g_u}h_0 = L_{g_d}h_0 = 0`) eq. (14) defines the
relative-degree-one barrier :math:`h_1 = \gamma_1 h_0 + \mathcal{L}h_0`. The robust condition
of (7b)/(9c) over the box :math:`D = \{|d_i| \le d_{max}\}` has the closed form
:math:`\min_{d \in D} L_{g_d}h\, d = -d_{max}\|L_{g_d}h\|_1`.
"""

from __future__ import annotations

from collections.abc import Callable

from barrierplan._jax import jax, jnp
from barrierplan._pytree import pytree_dataclass


@pytree_dataclass
class LieDerivatives:
    r"""Value and Lie derivatives of a barrier at one (t, x).

    Attributes
    ----------
    h : scalar
        h(t, x).
    dh_dt : scalar
        :math:`\partial_t h`.
    lf : scalar
        :math:`L_f h = \nabla_x h \cdot f(x)`.
    lgu : array, shape (m,)
        :math:`L_{g_u} h`.
    lgd : array, shape (q,)
        :math:`L_{g_d} h`.
    """

    h: object
    dh_dt: object
    lf: object
    lgu: object
    lgd: object

    def drift_term(self):
        r"""Return :math:`\partial_t h + L_f h`, the input- and disturbance-free part of :math:`\mathcal{L}h`.

        Returns
        -------
        scalar array
            Units of h per second.
        """
        return self.dh_dt + self.lf


    def derivative(self, u, d):
        r"""Return :math:`\mathcal{L}h(t, x, u, d)` for an input u (m,) and disturbance d (q,).

        Parameters
        ----------
        u : array, shape (m,)
            Input, in the system's units (the quadrotor: N and N m).
        d : array, shape (q,)
            Disturbance, in the system's units (the quadrotor: N).

        Returns
        -------
        scalar array
            :math:`\dot h` along the flow, units of h per second.
        """
        return self.drift_term() + self.lgu @ u + self.lgd @ d


def lie_derivatives(h: Callable, system, t, x, theta, p) -> LieDerivatives:
    r"""Return h and :math:`\partial_t h, L_f h, L_{g_u} h, L_{g_d} h` at (t, x) by forward-mode autodiff.

    Forward mode on the 2 + m + q tangents (1, 0), (0, f), (0, g_u e_k), (0, g_d e_k),
    batched with ``jax.vmap``.

    Parameters
    ----------
    h : callable
        ``h(t, x, theta) -> scalar``, pure JAX.
    system : object
        With ``drift``, ``input_matrix``, ``disturbance_matrix`` (see the module docstring).
    t : float
        Time, s.
    x : array, shape (n,)
        State.
    theta : pytree
        Parameters of h.
    p : pytree
        Parameters of the system.

    Returns
    -------
    LieDerivatives

    Examples
    --------
    >>> from barrierplan.systems.double_integrator import DoubleIntegrator, DoubleIntegratorParams
    >>> h = lambda t, x, c: 1.0 - (x[0] - c * t) ** 2
    >>> x = jnp.array([0.5, 0, 0, 2.0, 0, 0])
    >>> L = lie_derivatives(h, DoubleIntegrator, 0.0, x, 1.0, DoubleIntegratorParams(mass=1.0))
    >>> [float(L.h), float(L.dh_dt), float(L.lf)]
    [0.75, 1.0, -2.0]
    """
    t = jnp.asarray(t, dtype=jnp.float64)
    f = system.drift(x, p)
    gu = system.input_matrix(x, p)
    gd = system.disturbance_matrix(x, p)
    m, q = gu.shape[1], gd.shape[1]
    dts = jnp.zeros(2 + m + q).at[0].set(1.0)
    # built column by column: XLA then slices each state block out of its own columns and
    # never materialises the (2 + m + q, n) matrix (which would be the loop's only buffer over
    # 512 bytes, and turn off the thunk executor's sequential mode)
    zero = jnp.zeros((1,), x.dtype)
    dxs = jnp.stack([jnp.concatenate([zero, f[i:i + 1], gu[i], gd[i]]) for i in range(x.shape[0])], axis=1)
    # vmap of jvp (not jax.linearize): XLA fuses it into fewer, cheaper kernels
    vals, out = jax.vmap(lambda a, v: jax.jvp(lambda s, y: h(s, y, theta), (t, x), (a, v)))(dts, dxs)
    # one array computed once: XLA would otherwise recompute the passes for each field's consumer
    out = materialize(t, jnp.concatenate([vals[:1], out]))
    return LieDerivatives(h=out[0], dh_dt=out[1], lf=out[2], lgu=out[3 : 3 + m], lgd=out[3 + m :])


def materialize(t, tree):
    """Return ``tree`` unchanged, computed once into buffers (a performance device for jitted loops).

    XLA CPU fuses a producer into each of its consumers and recomputes it there (and
    ``jax.lax.optimization_barrier`` does not prevent that). A ``lax.cond`` on a predicate
    XLA cannot decide at compile time (``t`` finite) ends every fusion: its operands are
    computed once. ``t`` must be finite (for non-finite ``t`` the result would be zeros).

    Parameters
    ----------
    t : scalar array
        Any finite traced scalar (the loop's time, s); only its finiteness is read.
    tree : pytree
        The arrays to compute once.

    Returns
    -------
    pytree
        ``tree``, with the same values.
    """
    return isolated(t, lambda a: a, tree)


def isolated(t, fn, *args):
    """Return ``fn(*args)`` evaluated in a branch of its own: a ``lax.cond`` on finite ``t`` (see :func:`materialize`).

    Besides ending fusions, a branch gets its own executor in XLA's CPU runtime, which runs
    its kernels in sequence when every buffer they touch is small (see
    ``simulation.simulate``). ``t`` must be finite (otherwise the result is zeros).

    Parameters
    ----------
    t : scalar array
        Any finite traced scalar (the loop's time, s); only its finiteness is read.
    fn : callable
        Pure JAX function of ``args``.
    *args : pytree
        Its arguments.

    Returns
    -------
    pytree
        ``fn(*args)``.
    """
    def dead(*a):
        return jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), jax.eval_shape(fn, *a))

    return jax.lax.cond(jnp.isfinite(t), fn, dead, *args)


def drift_derivative(h: Callable, system) -> Callable:
    r"""Return :math:`(t, x, \theta, p) \mapsto \partial_t h + L_f h` (the Lie derivative with u = 0, d = 0).

    Parameters
    ----------
    h : callable
        ``h(t, x, theta) -> scalar``, pure JAX.
    system : object
        With ``drift``, ``input_matrix``, ``disturbance_matrix`` (see the module docstring).

    Returns
    -------
    callable
        ``lh(t, x, theta, p) -> scalar``, units of h per second.
    """

    def lh(t, x, theta, p):
        t = jnp.asarray(t, dtype=jnp.float64)
        _, dh = jax.jvp(
            lambda s, y: h(s, y, theta), (t, x), (jnp.ones_like(t), system.drift(x, p))
        )
        return dh

    return lh


def second_order_barrier(h0: Callable, system, gamma1: Callable | float) -> Callable:
    r"""Return h1 of eq. (14), :math:`h_1 = \gamma_1 h_0 + \partial_t h_0 + L_f h_0`.

    Valid when h0 has relative degree two (:func:`relative_degree`), so that
    :math:`\mathcal{L}h_0` does not depend on u or d.

    Parameters
    ----------
    h0 : callable
        ``h0(t, x, theta)``.
    system : object
        The control-affine system.
    gamma1 : float or callable
        :math:`\gamma_1 > 0`, or ``theta -> gamma1``.

    Returns
    -------
    callable
        ``h1(t, x, (theta, p))``: the parameters of h1 are the pair (h0's, the system's).
    """
    lh0 = drift_derivative(h0, system)

    def h1(t, x, params):
        theta, p = params
        g1 = gamma1(theta) if callable(gamma1) else gamma1
        return g1 * h0(t, x, theta) + lh0(t, x, theta, p)

    return h1


def relative_degree(h: Callable, system, t, x, theta, p, *, max_degree: int = 4, tol: float = 1e-9) -> int:
    r"""Return the relative degree of h at (t, x) with respect to both u and d, by autodiff.

    Degree 1 if :math:`L_{g_u}h` or :math:`L_{g_d}h` is non-zero (relative to ``tol`` times
    the scale of the gradient), else the degree of :math:`\mathcal{L}h` plus one, up to
    ``max_degree``; returns ``max_degree + 1`` when every derivative vanishes (e.g. at a
    degenerate point, footnote 3). For concrete inputs only (it returns a Python int).

    Parameters
    ----------
    h : callable
        ``h(t, x, theta) -> scalar``, pure JAX.
    system : object
        With ``drift``, ``input_matrix``, ``disturbance_matrix`` (see the module docstring).
    t : float
        Time, s.
    x : array, shape (n,)
        State.
    theta : pytree
        Parameters of h.
    p : pytree
        Parameters of the system.
    max_degree : int, optional
        Highest degree tried (default 4).
    tol : float, optional
        Relative threshold below which a gradient counts as zero (default 1e-9).

    Returns
    -------
    int
        The relative degree, in 1 .. ``max_degree + 1``.

    Examples
    --------
    >>> from barrierplan.systems.double_integrator import DoubleIntegrator, DoubleIntegratorParams
    >>> h = lambda t, x, c: c - x[0] ** 2
    >>> relative_degree(h, DoubleIntegrator, 0.0, jnp.array([0.5, 0, 0, 0, 0, 0.0]), 1.0,
    ...                 DoubleIntegratorParams(mass=1.0))
    2
    """
    fn = h
    for k in range(1, max_degree + 1):

        @jax.jit
        def sizes(t, x, theta, p, fn=fn):
            L = lie_derivatives(fn, system, t, x, theta, p)
            grad = jax.grad(lambda y: fn(t, y, theta))(x)
            return jnp.abs(L.lgu).max(), jnp.abs(L.lgd).max(), jnp.abs(grad).max()

        gu, gd, grad_scale = (float(v) for v in sizes(jnp.asarray(t, jnp.float64), x, theta, p))
        scale = 1.0 + grad_scale
        if gu > tol * scale or gd > tol * scale:
            return k
        fn = _as_h(drift_derivative(fn, system), p)
    return max_degree + 1


def _as_h(lh, p):
    return lambda t, x, theta: lh(t, x, theta, p)
