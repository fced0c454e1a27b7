r"""Numerical checks of the barrier conditions (7a)/(7b) and (9a)–(9c) for the barrier of eq. (13).

The plant is the loop's :class:`~barrierplan.systems.protocol.System` (the quadrotor, the
double integrator, one of user code); every state is built and read through it.

The barrier of eq. (13) is translation invariant (the dynamics do not depend on r), so one
check covers every leg with the same displacement r_to − r_from and duration; results are
cached by (displacement, duration, parameters).

For a leg, states are sampled in the safe set :math:`C = \{h_0 \ge 0, h_1 \ge 0\}` at times in
[t_start, t_start + T]: positions in the tube, velocities relative to ṙ0 up to
``velocity_bound``, and the rest of the state as the System's ``sample_rest`` draws it (the
quadrotor's attitudes up to ``tilt_bound`` and body rates up to ``rate_bound``); a third of the
samples is moved onto :math:`h_1 = 0` (h1 is affine in v: shift v along ∇_r h0) and a third
onto :math:`h_0 = 0` (bisection along r − r0), where the condition matters. At each sample
the margin

.. math::
    \mu = \gamma_2 h_1 + \partial_t h_1 + L_f h_1 - d_{max}\|L_{g_d}h_1\|_1 + \max_{u \in U} L_{g_u}h_1\, u

is computed exactly: for an unbounded input set the max is +∞ unless
:math:`L_{g_u}h_1 = 0` (degenerate, footnote 3); for a box
:math:`U = [lo, hi]` it is :math:`\sum_i \max(a_i lo_i, a_i hi_i)`. Condition (9c)
((7b) for an invariance leg) holds at the sample iff :math:`\mu \ge 0`.

The degenerate configurations of footnote 3 are where :math:`L_{g_u}h_1 = 0`: with W = I,
this happens when r − r0 is parallel to the thrust axis R e3 at the offset s* solving
:math:`\nabla_r h_0 \cdot R e_3 = 0`. They are sampled separately and reported (count and how
many of them violate the condition), not counted against the certificate, as in the paper.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from barrierplan._jax import OptionsIfKnown, jax, jnp
from barrierplan._validate import finite_array, nonnegative
from barrierplan.barriers.quadrotor import (
    BarrierParams,
    barrier_constraint,
    closed_form_lie_derivatives,
    deviation,
    h0_axis,
    h0_position_gradient,
    h0_value,
    plant_kinematics,
    system_h0,
    system_h1,
)
from barrierplan.barriers.reference import Leg, LocalReference
from barrierplan.errors import ScenarioError
from barrierplan.systems.disturbances import DisturbanceSet
from barrierplan.systems.draws import standard_normal, uniform_draws
from barrierplan.systems.trig import library_calls

#: Below this (in the QP's unit metric) L_gu h1 counts as zero.
DEGENERATE_TOL = 1e-9


@dataclasses.dataclass(frozen=True)
class Certificate:
    """Outcome of :func:`certify_leg`.

    Attributes
    ----------
    ok : bool
        Every non-degenerate sample satisfies (9c) / (7b), and (7a)/(9a)/(9b) hold on the samples.
    fraction : float
        Share of the samples in C that satisfy the barrier condition.
    n_samples : int
        Samples in C that were checked.
    worst_margin : float
        Smallest margin μ (+inf when every sample has L_gu h1 ≠ 0 and the input is unbounded).
    worst_state : tuple
        The state (n,) of the worst sample, relative to r_from.
    worst_time : float
        Its time since the leg's start, s.
    implications_ok : bool
        h0 >= 0 ⇒ ||r - r0||_W <= ε held on every sample (7a, 9b), and h_rch(0) = h_inv(r_from),
        h_rch(T) = h_inv(r_to) (9a, 9b).
    max_deviation_ratio : float
        max ||r - r0||_W / ε over samples with h0 >= 0 (< 1 expected).
    degenerate_samples : int
        Samples on the degenerate set of footnote 3 (L_gu h1 = 0).
    degenerate_violations : int
        How many of those violate the condition (the drift alone is not enough).
    min_input_gain : float
        Smallest ||L_gu h1|| over the (non-degenerate) samples: how close they came.
    duration : float
        The leg's duration T, s.
    displacement : tuple
        r_to - r_from, m.
    """

    ok: bool
    fraction: float
    n_samples: int
    worst_margin: float
    worst_state: tuple
    worst_time: float
    implications_ok: bool
    max_deviation_ratio: float
    degenerate_samples: int
    degenerate_violations: int
    min_input_gain: float
    duration: float
    displacement: tuple


def _margins(t, x, local, problem, bounded):
    # ``local`` is the leg's second-order expansion about t: the value, r0' and r0'' of the leg
    # at t, all that h1 and its Lie derivatives use there (as in the simulator); differentiating
    # the clipped phase itself three times over made this kernel's compile several seconds longer.
    b, _, system, d_max, lower, upper = problem
    a, c, lie = barrier_constraint(t, x, b, local, system, DisturbanceSet(d_max))
    base = -c  # gamma2 h1 + drift - d_max ||L_gd h1||_1
    gain = jnp.sqrt(jnp.sum(a * a))
    best = jnp.sum(jnp.maximum(a * lower, a * upper))
    unbounded = jnp.where(gain > DEGENERATE_TOL, jnp.inf, base)
    margin = jnp.where(bounded, base + best, unbounded)
    return margin, base, gain, lie.h


def _solve_h1_zero(x, b, local, system):
    # h1 = gamma1 h0 + dh0/dt + grad_r h0 . v + (terms free of v, as dr/dt = v): affine in v,
    # so one shift along grad_r h0 = dh1/dv puts the state on h1 = 0 exactly. ``local``: the
    # leg about the sample's time. From the plant's kinematics when it has them (the closed
    # form compiles in a fraction of the time of the gradient and h1's own tangent below).
    t = local.t0
    r, v, rest = system.position(x), system.velocity(x), system.rest(x)
    k = plant_kinematics(x, system)
    if k is None:
        gr = jax.grad(lambda p: system_h0(t, system.compose(p, v, rest), (b, local, system)))(r)
        val = system_h1(t, x, ((b, local, system), system))
    else:
        val = closed_form_lie_derivatives(t, k, b, local).h
        gr = h0_position_gradient(k.position, k.axis, local.r0, b)
    n2 = jnp.sum(gr * gr)
    shift = jnp.where(n2 > 1e-14, -val / jnp.where(n2 > 1e-14, n2, 1.0), 0.0)
    return system.compose(r, v + shift * gr, rest)


def _solve_h0_zero(x, b, r0, system):
    # Move r along r - r0 (r0: the centre at the sample's time) to h0 = 0 by bisection on
    # the scale s in [0, 1.5 eps / |e|].
    v, rest = system.velocity(x), system.rest(x)
    e = system.position(x) - r0
    ne = jnp.maximum(jnp.linalg.norm(e), 1e-9)
    u = e / ne

    def h_at(s):
        return h0_axis(r0 + s * u, system.thrust_axis(system.compose(r0 + s * u, v, rest)), r0, b)

    def body(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        pos = h_at(mid) >= 0
        return jnp.where(pos, mid, lo), jnp.where(pos, hi, mid)

    lo, _ = jax.lax.fori_loop(0, 60, body, (0.0, 1.5 * b.epsilon))
    return system.compose(r0 + lo * u, v, rest)


# XLA options of the leg check alone (the flight loop keeps XLA's defaults). Its ~100 small
# kernels run once per leg, so their compile time is what counts: XLA CPU's older elementwise
# emitters compile them in about half the time of its MLIR fusion emitters and run them as
# fast (measured in fresh processes, 2.1-2.3 s -> 1.0-1.1 s; a leg 2.7-2.9 ms either way).
# Their transcendental functions round differently: margins agree to ~1e-15.
_CHECK_COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}

_STATIC = ("n", "n_deg", "bounded")


def _check(seed, problem, box, n, n_deg, bounded):
    # Compiled once per planning, run once per leg, so everything a leg needs is in here: the
    # key, the samples, the safe-set test and the end conditions (9a)/(9b). Evaluated eagerly
    # instead, each of their ~40 operations was dispatched on its own and compiled on first
    # use in every process (below the persistent cache's threshold). XLA's own sin/cos
    # compile faster (trig.library_calls).
    with library_calls():
        out = _check_samples(jax.random.PRNGKey(seed), problem, box, n, n_deg, bounded)
        ts, xs, margin, gain, h0v, h1v, devs, in_region, deg = out
        in_c = (h0v >= -1e-9) & (h1v >= -1e-9) & in_region
        return out + (in_c, _ends_hold(xs, in_c & ~deg, problem))


# with the options, or XLA's defaults for an XLA that does not know them
_CHECK = OptionsIfKnown(_check, _CHECK_COMPILER_OPTIONS, static_argnames=_STATIC)


def _ends_hold(xs, inside, problem):
    """(9a)/(9b): at t = 0 and t = T the reach barrier is the invariance barrier at r_from / r_to.

    Checked at the first sample's state when some sample is inside C (else at zeros), to 1e-12.
    """
    b, leg, system = problem[:3]
    x = jnp.where(jnp.any(inside), xs[0], jnp.zeros_like(xs[0]))
    hold_a, hold_b = Leg.hold(leg.r_from), Leg.hold(leg.r_to)

    def gap(t, centre):
        return jnp.abs(system_h0(t, x, (b, leg, system)) - system_h0(t, x, (b, centre, system)))

    return (gap(0.0, hold_a) < 1e-12) & (gap(leg.duration, hold_b) < 1e-12)


def _check_samples(key, problem, box, n, n_deg, bounded):
    """Sample the leg's safe set and evaluate the margins.

    ``problem`` is (BarrierParams, Leg, System, d_max N, input lower, input upper); ``box`` is
    (s*, the sampling bounds: ``velocity_bound`` m/s and whatever the System's
    ``sample_rest`` reads, e.g. ``tilt_bound`` rad, ``rate_bound`` rad/s).
    """
    b, leg, system = problem[:3]
    s_star, bounds = box
    vel = bounds["velocity_bound"]
    k = jax.random.split(key, 12)
    T = leg.duration
    m = n + n_deg
    u_t, d, u_rad, vrel, u_vel = _draws((k[0], k[1], k[2], k[5], k[6]), m)
    ts = leg.t_start + u_t * T
    # the centre and its two derivatives once per sample: every later pass reads this expansion
    local = jax.vmap(lambda t: LocalReference.of(leg, t))(ts)
    r0, v0 = local.r0, local.v0
    d = d / jnp.linalg.norm(d, axis=1, keepdims=True)
    rad = b.epsilon * u_rad ** (1.0 / 3.0)
    w = jnp.asarray(b.norm_weights)
    # the last n_deg samples sit on the degenerate set of footnote 3: r - r0 = s* R e3 (at rest
    # in the System's other states where it says so, e.g. the quadrotor's omega = 0)
    deg = jnp.arange(m) >= n
    rest = system.sample_rest((k[3], k[4], k[7]), deg, bounds)
    vrel = vel * vrel / jnp.linalg.norm(vrel, axis=1, keepdims=True) * u_vel
    axes = jax.vmap(lambda r, v, z: system.thrust_axis(system.compose(r, v, z)))(r0, v0 + vrel, rest)
    offset = jnp.where(deg[:, None], s_star * axes, rad * d / jnp.sqrt(w))
    xs = jax.vmap(system.compose)(r0 + offset, v0 + vrel, rest)
    third = n // 3
    first, second = slice(0, third), slice(third, 2 * third)
    xs = xs.at[first].set(jax.vmap(lambda x, c: _solve_h1_zero(x, b, c, system))(
        xs[first], _rows(local, first)))
    xs = xs.at[second].set(jax.vmap(lambda x, c: _solve_h0_zero(x, b, c, system))(
        xs[second], r0[second]))
    # samples pushed outside the sampling region by the h1 = 0 shift are dropped
    in_region = jnp.linalg.norm(jax.vmap(system.velocity)(xs) - v0, axis=1) <= vel * (1.0 + 1e-9)
    margin, base, gain, h1v = jax.vmap(lambda t, x, c: _margins(t, x, c, problem, bounded))(ts, xs, local)
    h0v = jax.vmap(lambda t, x, c: system_h0(t, x, (b, c, system)))(ts, xs, local)
    devs = jax.vmap(lambda x, c: deviation(system.position(x), c, b))(xs, r0)
    return ts, xs, margin, gain, h0v, h1v, devs, in_region, deg


def _rows(tree, index):
    return jax.tree_util.tree_map(lambda a: a[index], tree)


def _draws(keys, m):
    """Return the check's five draws, each the very array ``jax.random`` gives for its key.

    ``keys`` give, in order: the times' uniform (m,), the offset directions' normal (m, 3),
    the radii's uniform (m, 1), the relative velocities' normal (m, 3) and their scales'
    uniform (m, 1); drawn in one pass (:mod:`barrierplan.systems.draws`).
    """
    u_t, u_d, u_rad, u_v, u_scale = uniform_draws(keys, ((m,), (m, 3), (m, 1), (m, 3), (m, 1)))
    return u_t, standard_normal(u_d), u_rad, standard_normal(u_v), u_scale


def degenerate_offset(b: BarrierParams) -> float:
    r"""Return s* with :math:`\nabla_r h_0 \cdot R e_3 = 0` for :math:`r - r_0 = s^* R e_3` (W = I), m.

    Solves :math:`2 s + \kappa a_2 / (1 + (a_2 s + a_3)^2) = 0`,
    :math:`\kappa = \epsilon^2\beta a_1/(\pi/2)`, by bisection.

    Parameters
    ----------
    b : BarrierParams
        Uses ε, β, a1, a2, a3.

    Returns
    -------
    float
        s*, m; NaN when the bracket holds no root.
    """
    kappa = float(b.epsilon) ** 2 * float(b.beta) * float(b.a1) / (math.pi / 2)

    def g(s):
        return 2 * s + kappa * b.a2 / (1 + (b.a2 * s + b.a3) ** 2)

    lo, hi = -abs(kappa * b.a2) - 1.0, abs(kappa * b.a2) + 1.0
    if g(lo) * g(hi) > 0:
        return float("nan")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def check_implication(b: BarrierParams, *, n_samples: int = 20000, seed: int = 0) -> float:
    r"""Return max ||r - r0||_W / ε over random (r - r0, ξ) with h0 >= 0 (7a, 9b: must be < 1).

    Samples r - r0 uniformly in the box ±1.5 ε / √w and attitudes uniformly in the Euler box.

    Parameters
    ----------
    b : BarrierParams
        The barrier's parameters.
    n_samples : int, optional
        Number of random (offset, attitude) samples (default 20000).
    seed : int, optional
        Seed of the draw (default 0).

    Returns
    -------
    float
        The largest normalised deviation among samples with :math:`h_0 \ge 0` (dimensionless;
        0 when none has).
    """
    rng = np.random.default_rng(seed)
    w = np.asarray(b.norm_weights, float)
    e = rng.uniform(-1.5, 1.5, (n_samples, 3)) * float(b.epsilon) / np.sqrt(w)
    ang = rng.uniform(-math.pi, math.pi, (n_samples, 3))
    ang[:, 1] /= 2
    hv = jax.vmap(lambda ee, a: h0_value(ee, a, jnp.zeros(3), b))(jnp.asarray(e), jnp.asarray(ang))
    dev = np.sqrt((w * e * e).sum(axis=1)) / float(b.epsilon)
    ok = np.asarray(hv) >= 0
    return float(dev[ok].max()) if ok.any() else 0.0


@dataclasses.dataclass(frozen=True)
class CertifierSettings:
    """Where and how densely :func:`certify_leg` samples the safe set C.

    Attributes
    ----------
    n_samples : int
        States sampled in C.
    seed : int
    velocity_bound : float
        |v − ṙ0| sampled up to this, m/s.
    tilt_bound : float
        |φ|, |θ| sampled up to this, rad.
    rate_bound : float
        |ω_i| sampled up to this, rad/s.
    """

    n_samples: int = 3000
    seed: int = 0
    velocity_bound: float = 3.0
    tilt_bound: float = math.radians(45.0)
    rate_bound: float = 3.0


def certify_leg(loop, r_from, r_to, duration: float,
                settings: CertifierSettings = CertifierSettings()) -> Certificate:
    r"""Check (9a)–(9c) numerically for the reach barrier from ``r_from`` to ``r_to`` in ``duration`` s.

    An invariance barrier is ``r_from == r_to`` ((7a), (7b)). See the module docstring for
    the sampling and the margin. The condition checked is the one the safety filter enforces:
    with the loop's disturbance set D, input bounds and sampled-data margin δ, some admissible
    u must give :math:`\gamma_2 h_1 + \min_{d \in D}\mathcal{L}h_1 \ge \delta`.

    Parameters
    ----------
    loop : barrierplan.controllers.closed_loop.ClosedLoop
        Read: ``plant``, ``barrier``, ``disturbance``, ``filter.input_bounds``,
        ``filter.margin`` (the same value the simulator flies).
    r_from, r_to : array_like, shape (3,)
        Waypoints, m.
    duration : float
        T_ij, s (> 0 unless r_from == r_to).
    settings : CertifierSettings

    Returns
    -------
    Certificate

    Raises
    ------
    barrierplan.errors.ScenarioError
        A non-finite or out-of-range argument.

    Examples
    --------
    >>> from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings
    >>> from barrierplan.controllers.geometric import TrackerGains
    >>> from barrierplan.systems.quadrotor import QuadrotorParams
    >>> loop = ClosedLoop(QuadrotorParams.paper(), BarrierParams.paper(),
    ...                   TrackerGains(kx=10.0, kv=14.0, kR=4.0, kOmega=0.36), FilterSettings(),
    ...                   DisturbanceSet(30.0))
    >>> c = certify_leg(loop, (0, 0, 5), (10, 0, 5), 20.0, CertifierSettings(n_samples=300))
    >>> c.ok, c.implications_ok
    (True, True)
    """
    a = finite_array("r_from", r_from, (3,))
    bvec = finite_array("r_to", r_to, (3,))
    T = float(duration)
    if not math.isfinite(T) or T < 0 or (T == 0 and not np.array_equal(a, bvec)):
        raise ScenarioError(f"certify_leg: duration must be > 0 s for a reach leg, got {duration!r}")
    d_max = nonnegative("disturbance.bound", loop.disturbance.bound)
    bounds = loop.filter.input_bounds
    if bounds is None:
        lo = hi = None
    else:
        lo = tuple(float(v) for v in np.asarray(bounds.lower))
        hi = tuple(float(v) for v in np.asarray(bounds.upper))
    st = settings
    key = (tuple((bvec - a).round(12).tolist()), round(T, 12), _params_key(loop.barrier),
           (type(loop.plant).__qualname__, _params_key(loop.plant)), d_max, lo, hi,
           int(st.n_samples), int(st.seed),
           float(st.velocity_bound), float(st.tilt_bound), float(st.rate_bound),
           float(loop.filter.margin))
    return _certify_cached(key, loop.barrier, loop.plant)


def _params_key(p):
    return tuple(tuple(np.ravel(np.asarray(v)).tolist()) for v in jax.tree_util.tree_leaves(p))


_CACHE: dict = {}


def _certify_cached(key, b, system) -> Certificate:
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    disp, T, _, _, d_max, lo, hi, n, seed, vel, tilt, rate, delta = key
    leg = Leg(r_from=(0.0, 0.0, 0.0), r_to=disp, t_start=0.0, duration=T)
    bounded = lo is not None
    # NumPy, not jnp: an eager jnp.asarray of a tuple compiles a conversion in every process
    lower = np.asarray(lo if bounded else (0.0,) * system.input_dim, float)
    upper = np.asarray(hi if bounded else (0.0,) * system.input_dim, float)
    s_star = degenerate_offset(b)
    n_deg = 256 if (math.isfinite(s_star) and np.allclose(np.asarray(b.norm_weights), 1.0)) else 0
    bounds = {"velocity_bound": vel, "tilt_bound": tilt, "rate_bound": rate}
    out = _CHECK(seed, (b, leg, system, d_max, lower, upper), (s_star if n_deg else 0.0, bounds),
                     n=n, n_deg=n_deg, bounded=bounded)
    ts, xs, margin, gain, h0v, h1v, devs, in_region, deg, in_c, ends = map(np.asarray, out)
    inside = in_c & ~deg
    ok_pts = margin >= delta - 1e-9
    count = int(inside.sum())
    frac = float(ok_pts[inside].mean()) if count else 1.0
    if count:
        idx = np.flatnonzero(inside)[int(np.argmin(margin[inside]))]
        worst, wstate, wtime = float(margin[idx]), tuple(xs[idx].tolist()), float(ts[idx])
        min_gain = float(gain[inside].min())
    else:
        worst, wstate, wtime, min_gain = float("inf"), (), 0.0, float("inf")
    deg_n = int((in_c & deg).sum())
    deg_v = int((in_c & deg & ~ok_pts).sum())
    eps = float(b.epsilon)
    pos = (h0v >= 0) & ~deg
    ratio = float(devs[pos].max() / eps) if pos.any() else 0.0
    implications_ok = bool(ratio <= 1.0 and bool(ends))
    cert = Certificate(
        ok=bool(frac == 1.0 and implications_ok), fraction=frac, n_samples=count,
        worst_margin=worst, worst_state=wstate, worst_time=wtime, implications_ok=implications_ok,
        max_deviation_ratio=ratio, degenerate_samples=deg_n, degenerate_violations=deg_v,
        min_input_gain=min_gain, duration=T, displacement=tuple(disp),
    )
    _CACHE[key] = cert
    return cert
