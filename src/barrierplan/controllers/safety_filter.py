r"""The CBF-QP safety filter of Section IV.

.. math::
    \min_{f_z, \tau}\; \lambda_f (f_z - f_z^*)^2 + \|\tau - \tau^*\|^2
    \quad \text{s.t.} \quad \gamma_2 h_1 + \min_{d \in D}\mathcal{L}h_1 \ge 0 ,

with the robust term in closed form, :math:`\min_{d\in D} L_{g_d}h_1 d = -d_{max}\|L_{g_d}h_1\|_1`,
so the constraint is one half-space :math:`a^T u \ge c` (see
:func:`barrierplan.barriers.quadrotor.barrier_constraint`). Write the objective as
:math:`(u - u^*)^T W (u - u^*)` with :math:`W = \mathrm{diag}(\lambda_f, 1, 1, 1)`.

* One constraint, no input bounds: the exact projection onto the half-space in the W metric,
  :math:`u = u^* + W^{-1}a\,\max(0, c - a^T u^*) / (a^T W^{-1} a)` (:func:`filter_input`).
* One constraint and a box :math:`lo \le u \le hi`: the solution is
  :math:`u(\lambda) = \mathrm{clip}(u^* + \lambda W^{-1} a, lo, hi)` with the smallest
  :math:`\lambda \ge 0` such that :math:`a^T u(\lambda) \ge c`; :math:`a^T u(\lambda)` is
  piecewise linear and non-decreasing with at most 8 breakpoints, so λ is found exactly by
  evaluating it there and interpolating once (:func:`filter_input` with ``bounds``).
* Several constraints and a box: an exact dual active-set method (Goldfarb & Idnani, 1983)
  with a fixed iteration bound (:func:`solve_qp`).

Every call returns a :class:`FilterResult` with a status and the slack (the constraint
violation left, 0 when the constraint holds) — never NaN. Where :math:`L_{g_u}h_1 \approx 0`
(the paper's footnote 3) and the drift alone violates the constraint, no input helps: the
status is ``DEGENERATE`` and the nominal input is kept.

Choice of :math:`\lambda_f` (the paper does not give it): thrust is in N (≈ 49 N at hover),
torques in N m (≈ 0.1 N m), and the torque columns of :math:`L_{g_u}h_1` are large
(:math:`J^{-1} = 100`). With :math:`\lambda_f = 1` the projection corrects mostly through
torque, i.e. by tilting the thrust against the push — what the attitude term of eq. (13) is
designed for (paper, ref. [31]); the default :data:`DEFAULT_LAMBDA_F` is 1.
"""

from __future__ import annotations

import enum

from barrierplan._jax import jax, jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import finite_array, is_concrete
from barrierplan.systems.protocol import per_axis

DEFAULT_LAMBDA_F = 1.0
#: |L_gu h1| below this (per unit of the W^{-1} metric) counts as degenerate (footnote 3).
DEGENERATE_TOL = 1e-9
#: Relative deficit below which a degenerate point counts as satisfied (rounding level).
FEASIBILITY_TOL = 1e-12


class FilterStatus(enum.IntEnum):
    """Outcome of one filter call (logged as ``filter_status``)."""

    INACTIVE = 0  #: the nominal input already satisfies the constraint (possibly clipped to the box)
    ACTIVE = 1  #: the constraint binds; the input was changed, the constraint holds with equality
    INFEASIBLE = 2  #: no input in the bounds satisfies the constraint; ``slack`` is the deficit
    DEGENERATE = 3  #: L_gu h1 ~ 0 (footnote 3) and the constraint is violated; ``slack`` is the deficit


@pytree_dataclass
class FilterResult:
    """Result of the safety filter.

    Attributes
    ----------
    u : array, shape (4,)
        The applied input (f_z, tau), N and N m.
    status : int32 scalar
        A :class:`FilterStatus` value.
    slack : scalar
        The violation left, :math:`\\max(0, c - a^T u)` (max over constraints), >= 0.
    multiplier : scalar or array
        The constraint's Lagrange multiplier(s) for the objective (u - u*)^T W (u - u*) / 2.
    """

    u: object
    status: object
    slack: object
    multiplier: object


@pytree_dataclass
class InputBounds:
    """Box bounds on the input: ``lower <= u <= upper``, shape (m,) each (the quadrotor's (4,), N and N m).

    Parameters
    ----------
    lower, upper : array_like, shape (m,)
        The box, in the plant's input units (the quadrotor's N and N m; the double
        integrator's N); ``lower <= upper`` entrywise.

    Raises
    ------
    barrierplan.errors.ScenarioError
        Not finite, not vectors of the same length, or ``lower > upper`` somewhere.

    Examples
    --------
    >>> b = InputBounds.thrust_torque(0.0, 120.0, 1.0)
    >>> b.lower.tolist(), b.upper.tolist()
    ([0.0, -1.0, -1.0, -1.0], [120.0, 1.0, 1.0, 1.0])
    """

    lower: object
    upper: object

    def __post_init__(self):
        if not is_concrete(self.lower, self.upper):
            return
        lo = finite_array("input_bounds.lower", self.lower)
        hi = finite_array("input_bounds.upper", self.upper, lo.shape)
        if lo.ndim != 1 or lo.size == 0:
            from barrierplan.errors import ScenarioError

            raise ScenarioError(f"input_bounds: lower and upper must be vectors, got shape {lo.shape}")
        if not (lo <= hi).all():
            from barrierplan.errors import ScenarioError

            raise ScenarioError(
                f"input_bounds: lower {lo.tolist()} must be <= upper {hi.tolist()} in every entry"
            )
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @classmethod
    def thrust_torque(cls, thrust_min: float, thrust_max: float, torque_max) -> InputBounds:
        """Thrust in [thrust_min, thrust_max] N and |tau_i| <= torque_max N m.

        Parameters
        ----------
        thrust_min, thrust_max : float
            Bounds on the collective thrust f_z, N.
        torque_max : float or array_like, shape (3,)
            Bound on each body torque's magnitude, N m.

        Returns
        -------
        InputBounds
            Box bounds on u = (f_z, tau), shape (4,) each.
        """
        tm = jnp.broadcast_to(jnp.asarray(torque_max, float), (3,))
        import numpy as np

        tm = np.asarray(tm)
        return cls(
            lower=np.concatenate([[thrust_min], -tm]), upper=np.concatenate([[thrust_max], tm])
        )


def qp_weights(lambda_f):
    r"""Return the diagonal of W, :math:`(\lambda_f, 1, 1, 1)`.

    Parameters
    ----------
    lambda_f : float
        Weight of thrust against torque changes in the QP's objective (> 0, dimensionless).

    Returns
    -------
    array, shape (4,)
        The QP's diagonal weights on (f_z, tau).
    """
    return jnp.array([1.0, 0.0, 0.0, 0.0]) * (lambda_f - 1.0) + 1.0


def filter_input(u_nom, a, c, *, lambda_f=DEFAULT_LAMBDA_F, bounds: InputBounds | None = None,
                 degenerate_tol: float = DEGENERATE_TOL, weights=None) -> FilterResult:
    r"""Solve the one-constraint QP :math:`\min (u-u^*)^T W (u-u^*)` s.t. :math:`a^T u \ge c` (and the box), exactly.

    Parameters
    ----------
    u_nom : array, shape (4,)
        Nominal input u* (f_z*, tau*).
    a : array, shape (4,)
        :math:`L_{g_u}h_1`.
    c : scalar
        Right-hand side (see :func:`barrierplan.barriers.quadrotor.barrier_constraint`).
    lambda_f : float
        Thrust weight λ_f > 0.
    bounds : InputBounds, optional
        Box on u; ``None`` for the paper's unbounded input set.
    degenerate_tol : float
        Threshold on :math:`\sqrt{a^T W^{-1} a}` below which the point is degenerate.
    weights : array, shape (m,), optional
        The diagonal of W for a plant of m inputs (its ``qp_weights``); default
        :math:`(\lambda_f, 1, 1, 1)`, the quadrotor's.

    Returns
    -------
    FilterResult

    Examples
    --------
    >>> r = filter_input(jnp.zeros(4), jnp.array([0.0, 1.0, 0, 0]), 2.0)
    >>> r.u.tolist(), int(r.status), float(r.slack)
    ([0.0, 2.0, 0.0, 0.0], 1, 0.0)
    """
    w = qp_weights(lambda_f) if weights is None else jnp.asarray(weights)
    if bounds is None:
        return _project_halfspace(u_nom, a, c, w, degenerate_tol)
    return _project_halfspace_box(u_nom, a, c, w, jnp.asarray(bounds.lower),
                                  jnp.asarray(bounds.upper), degenerate_tol)


def _sum_inputs(v):
    """Sum over the inputs (axis 0), written out when they are few: XLA's CPU backend ends a
    kernel at each reduction, and the loop's QP has two 4-sums (4 -> 2 kernels per control
    update). Axis 0, so that a batch-last batch (m, B) sums each run's own inputs."""
    n = v.shape[0]
    if n > 8:
        return jnp.sum(v, axis=0)
    out = v[0]
    for k in range(1, n):
        out = out + v[k]
    return out


def _project_halfspace(u_nom, a, c, w, tol):
    # u_nom, a: (m,) for one run, or (m, B) batch-last; w is the (m,) metric
    winv_a = a / per_axis(w, a)
    q = _sum_inputs(a * winv_a)
    deficit = c - _sum_inputs(a * u_nom)
    degenerate = q <= tol * tol
    # at a degenerate point a deficit at rounding level (relative FEASIBILITY_TOL) is no violation
    violated = deficit > jnp.where(degenerate, FEASIBILITY_TOL * (1.0 + jnp.abs(c)), 0.0)
    lam = jnp.where(violated & ~degenerate, deficit / jnp.where(degenerate, 1.0, q), 0.0)
    u = u_nom + lam * winv_a
    status = jnp.where(
        violated, jnp.where(degenerate, FilterStatus.DEGENERATE, FilterStatus.ACTIVE),
        FilterStatus.INACTIVE,
    ).astype(jnp.int32)
    slack = jnp.where(violated & degenerate, deficit, 0.0)
    return FilterResult(u=u, status=status, slack=slack, multiplier=2.0 * lam)


def _project_halfspace_box(u_nom, a, c, w, lo, hi, tol):
    d = a / w
    u0 = jnp.clip(u_nom, lo, hi)
    deficit0 = c - jnp.sum(a * u0)
    best = jnp.sum(jnp.maximum(a * lo, a * hi))  # max of a^T u over the box
    degenerate = jnp.sum(a * d) <= tol * tol
    target = jnp.minimum(c, best)  # infeasible: get as close as the box allows
    safe_d = jnp.where(d == 0.0, 1.0, d)
    bp = jnp.concatenate([(lo - u_nom) / safe_d, (hi - u_nom) / safe_d])
    bp = jnp.where(jnp.concatenate([d, d]) == 0.0, 0.0, bp)
    bp = jnp.concatenate([jnp.zeros(1), jnp.maximum(bp, 0.0)])
    phi = jnp.sum(a * jnp.clip(u_nom + bp[:, None] * d, lo, hi), axis=1)
    below = phi < target
    big = jnp.finfo(jnp.float64).max
    lam_lo = jnp.max(jnp.where(below, bp, 0.0))
    phi_lo = jnp.max(jnp.where(below & (bp == lam_lo), phi, -big))
    phi_lo = jnp.where(jnp.any(below), phi_lo, phi[0])
    lam_hi = jnp.min(jnp.where(below, big, bp))
    phi_hi = jnp.min(jnp.where(~below & (bp == lam_hi), phi, big))
    span = phi_hi - phi_lo
    frac = jnp.where(span > 0.0, (target - phi_lo) / jnp.where(span > 0.0, span, 1.0), 1.0)
    lam = jnp.where(lam_hi < big, lam_lo + jnp.clip(frac, 0.0, 1.0) * (lam_hi - lam_lo), lam_lo)
    violated = deficit0 > jnp.where(degenerate, FEASIBILITY_TOL * (1.0 + jnp.abs(c)), 0.0)
    solve = violated & ~degenerate
    lam = jnp.where(solve, lam, 0.0)
    u = jnp.where(solve, jnp.clip(u_nom + lam * d, lo, hi), u0)
    feasible = c <= best
    status = jnp.where(
        ~violated, FilterStatus.INACTIVE,
        jnp.where(degenerate, FilterStatus.DEGENERATE,
                  jnp.where(feasible, FilterStatus.ACTIVE, FilterStatus.INFEASIBLE)),
    ).astype(jnp.int32)
    slack = jnp.where(violated, jnp.maximum(c - jnp.sum(a * u), 0.0), 0.0)
    slack = jnp.where(status == FilterStatus.ACTIVE, 0.0, slack)
    return FilterResult(u=u, status=status, slack=slack, multiplier=2.0 * lam)


def solve_qp(u_nom, weights, A, c, lower=None, upper=None, *, max_iter: int | None = None,
             tol: float = 1e-12) -> FilterResult:
    r"""Solve :math:`\min (u-u^*)^T \mathrm{diag}(w) (u-u^*)` s.t. :math:`A u \ge c`, ``lower <= u <= upper``, exactly.

    The dual active-set method of Goldfarb & Idnani (1983): start at the unconstrained
    minimum u*, add the most violated constraint, take a primal-dual step that either makes it
    active or drops an active constraint whose multiplier reaches zero; active normals stay
    linearly independent, and the objective increases strictly, so the method ends in finitely
    many steps with the exact optimum (or proves infeasibility). Box rows are constraints
    like the others. The iteration count is bounded (``max_iter``, default 3 × the number of
    rows + 4) so the function is jittable and vmappable.

    Parameters
    ----------
    u_nom : array, shape (n,)
    weights : array, shape (n,)
        Diagonal of W (> 0).
    A : array, shape (k, n)
    c : array, shape (k,)
    lower, upper : array, shape (n,), optional
    max_iter : int, optional
    tol : float
        Relative feasibility tolerance.

    Returns
    -------
    FilterResult
        ``multiplier`` has shape (k + 2n,) with bounds (k rows, then lower, then upper), or (k,).
        Status INFEASIBLE when no point satisfies all rows (``u`` is then the last iterate,
        ``slack`` its worst violation), or when ``max_iter`` was hit.

    Examples
    --------
    >>> A = jnp.array([[1.0, 0.0], [0.0, 1.0]])
    >>> r = solve_qp(jnp.zeros(2), jnp.ones(2), A, jnp.array([1.0, -1.0]))
    >>> r.u.tolist(), int(r.status)
    ([1.0, 0.0], 1)
    """
    u_nom = jnp.asarray(u_nom, jnp.float64)
    n = u_nom.shape[0]
    rows, rhs = [jnp.asarray(A, jnp.float64)], [jnp.asarray(c, jnp.float64)]
    if lower is not None:
        rows.append(jnp.eye(n))
        rhs.append(jnp.asarray(lower, jnp.float64))
    if upper is not None:
        rows.append(-jnp.eye(n))
        rhs.append(-jnp.asarray(upper, jnp.float64))
    N = jnp.concatenate(rows, axis=0)
    b = jnp.concatenate(rhs)
    m = N.shape[0]
    if max_iter is None:
        max_iter = 3 * m + 4
    winv = 1.0 / jnp.asarray(weights, jnp.float64)
    K = (N * winv) @ N.T  # N W^{-1} N^T
    scale = jnp.maximum(1.0, jnp.abs(b) + jnp.linalg.norm(N, axis=1) * jnp.linalg.norm(u_nom))
    eye = jnp.eye(m)

    def directions(active, p):
        # r = (N_A W^-1 N_A^T)^-1 N_A W^-1 n_p ; z = W^-1 (n_p - N_A^T r)
        mk = active.astype(jnp.float64)
        S = K * mk[:, None] * mk[None, :] + (1.0 - mk) * eye
        r = jnp.linalg.solve(S, mk * K[:, p])
        z = winv * (N[p] - N.T @ r)
        return z, r

    def body(state):
        u, lam, active, p, it, status = state
        s = N @ u - b
        # choose a new violated constraint when none is being added
        viol = jnp.where(active, jnp.inf, s / scale)
        p_new = jnp.argmin(viol).astype(jnp.int32)
        need = p < 0
        done = need & (viol[p_new] >= -tol)
        p = jnp.where(need, p_new, p)
        z, r = directions(active, p)
        zn = z @ N[p]
        t2 = jnp.where(zn > tol * K[p, p], -s[p] / jnp.where(zn > 0, zn, 1.0), jnp.inf)
        ratio = jnp.where(active & (r > tol), lam / jnp.where(r > 0, r, 1.0), jnp.inf)
        k = jnp.argmin(ratio)
        t1 = ratio[k]
        t = jnp.minimum(t1, t2)
        infeasible = ~done & jnp.isinf(t)
        step = ~done & ~infeasible
        t = jnp.where(step, t, 0.0)
        u = jnp.where(step & jnp.isfinite(t2), u + t * z, u)
        lam = jnp.where(step, jnp.where(active, lam - t * r, lam), lam)
        lam = lam.at[p].add(jnp.where(step, t, 0.0))
        full = step & (t2 <= t1)
        partial = step & ~full
        active = jnp.where(full, active.at[p].set(True), active)
        active = jnp.where(partial, active.at[k].set(False), active)
        lam = jnp.where(partial, lam.at[k].set(0.0), lam)
        p = jnp.where(full | done | infeasible, jnp.int32(-1), p)
        status = jnp.where(done, jnp.int32(0), jnp.where(infeasible, jnp.int32(2), status))
        return u, lam, active, p, it + 1, status

    def cond(state):
        return (state[5] < 0) & (state[4] < max_iter)

    init = (u_nom, jnp.zeros(m), jnp.zeros(m, bool), jnp.int32(-1), jnp.int32(0), jnp.int32(-1))
    u, lam, active, _, _, st = jax.lax.while_loop(cond, body, init)
    viol = jnp.maximum(b - N @ u, 0.0)
    slack = jnp.max(viol)
    any_active = jnp.any(active)
    # Certify the answer independently of the iteration: an infeasible problem can end with
    # rounding-level steps that look like convergence; a point that violates a row is never
    # reported as optimal.
    feasible = jnp.all(viol <= 1e-9 * scale)
    status = jnp.where((st == 0) & feasible,
                       jnp.where(any_active, FilterStatus.ACTIVE, FilterStatus.INACTIVE),
                       FilterStatus.INFEASIBLE).astype(jnp.int32)
    slack = jnp.where(status == FilterStatus.INFEASIBLE, slack, 0.0)
    return FilterResult(u=u, status=status, slack=slack, multiplier=2.0 * lam)
