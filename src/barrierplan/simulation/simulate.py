r"""The closed loop on any :class:`~barrierplan.systems.protocol.System`, in one jitted ``lax.scan`` (Section IV).

Per control update (every ``control_every`` integration steps): the supervisor picks the leg
(and logs its mode) from the plant's position, the plant's nominal tracker gives :math:`u^*`
(the quadrotor's SE(3) tracker), autodiff gives h1 and its Lie derivatives along the plant,
the safety filter gives u (held until the next update) in the plant's QP metric, and the wind
model gives d. Per integration step: classical RK4 of the plant's dynamics (eq. 12) with u held and the wind's time
profile evaluated at the stage times (turbulence by a recurrence of its modes' sines; a :class:`~barrierplan.systems.disturbances.WorstCase`
adversary reacts to :math:`L_{g_d}h_1` of the last control update). Every ``log_every`` steps
the state, reference, h0, h1, inputs, wind, mode, filter status and slack are logged.

Compiled functions are cached by JAX per (configuration, pytree structure, shapes); nothing
runs in Python per step. The persistent compilation cache (``barrierplan._jax``) keeps them
between processes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from barrierplan._jax import OptionsIfKnown, jax, jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan.barriers.barrier import isolated, materialize
from barrierplan.barriers.quadrotor import barrier_constraint, h0_axis
from barrierplan.barriers.reference import Leg, LocalReference, leg_duration
from barrierplan.controllers.closed_loop import ClosedLoop
from barrierplan.controllers.safety_filter import FilterResult, FilterStatus, filter_input
from barrierplan.errors import ScenarioError
from barrierplan.simulation.trace import Trace
from barrierplan.systems.disturbances import WindModel
from barrierplan.systems.quadrotor import QuadrotorParams, dynamics
from barrierplan.systems.quadrotor import rk4 as quadrotor_rk4


class AbstractSupervisor:
    """Chooses the leg the tracker and the barrier follow (the interface the hybrid controller implements).

    Concrete supervisors are frozen dataclasses registered as pytrees.
    """

    def init(self):
        """Return the initial carry (a pytree of arrays)."""
        raise NotImplementedError

    def step(self, carry, t, x):
        """Return ``(carry, leg, mode)`` at time t (s) at the plant's position x (3,); pure JAX, once per control update.

        ``mode`` is an int32 scalar, logged as ``abstract_state``. (The loop passes the
        position, :meth:`System.position <barrierplan.systems.protocol.System.position>`:
        the labels h_X of Section II-C are a function of it; a full state also works for
        the built-in supervisors, which read its first three entries.)

        Parameters
        ----------
        carry : pytree
            The carry from :meth:`init` or the previous step.
        t : scalar array
            Time, s.
        x : array, shape (3,) or longer
            The plant's position, m (its first three entries are read).

        Returns
        -------
        carry : pytree
            The updated carry.
        leg : Leg
            The leg to follow now.
        mode : int32 scalar
            Logged as ``abstract_state``.
        """
        raise NotImplementedError


@pytree_dataclass
class ScheduleSupervisor(AbstractSupervisor):
    """Follow ``legs`` in order by time, then hold the last waypoint forever (``barrierplan fly``).

    Parameters
    ----------
    legs : Leg
        Batched legs, arrays of shape (K, 3) / (K,), in time order (each starting where and
        when the previous ends).
    hold : Leg
        The invariance leg entered after the last leg ends (mode K); legs are modes 0..K-1.

    Examples
    --------
    >>> from barrierplan.barriers.reference import reference
    >>> sup = ScheduleSupervisor.from_waypoints([(0, 0, 5), (10, 0, 5)], max_speed=2.0,
    ...                                         max_acceleration=1.0)
    >>> _, leg, mode = sup.step(sup.init(), 1e6, jnp.zeros(12))
    >>> reference(leg, 1e6).tolist(), int(mode)
    ([10.0, 0.0, 5.0], 1)
    """

    legs: Leg
    hold: Leg

    def init(self):
        """Return the initial carry (unused: the schedule depends on t only).

        Returns
        -------
        int32 scalar
            0.
        """
        return jnp.int32(0)

    def step(self, carry, t, x):
        """Return the leg scheduled at t: leg k while it runs, the hold leg after the last one.

        Parameters
        ----------
        carry : pytree
            The carry from :meth:`init` or the previous step.
        t : scalar array
            Time, s.
        x : array, shape (3,) or longer
            The plant's position, m (its first three entries are read).

        Returns
        -------
        carry : int32 scalar
            Unchanged.
        leg : Leg
            The current leg.
        mode : int32 scalar
            k for leg k, K once holding.
        """
        starts = jnp.asarray(self.legs.t_start)
        K = starts.shape[0]
        k = jnp.clip(jnp.sum(t >= starts) - 1, 0, K - 1)
        leg = jax.tree_util.tree_map(lambda a: jnp.asarray(a)[k], self.legs)
        done = t >= jnp.asarray(self.hold.t_start)
        leg = jax.tree_util.tree_map(lambda a, b: jnp.where(done, jnp.asarray(a), b), self.hold, leg)
        mode = jnp.where(done, K, k).astype(jnp.int32)
        return carry, leg, mode

    @classmethod
    def from_waypoints(cls, waypoints, *, max_speed: float, max_acceleration: float,
                       t_start: float = 0.0) -> ScheduleSupervisor:
        """Legs between consecutive waypoints, each of the shortest duration within the limits (:func:`leg_duration`).

        One waypoint gives a single invariance leg.

        Parameters
        ----------
        waypoints : array_like, shape (N, 3)
            Waypoints, m (N >= 1).
        max_speed : float
            Speed limit of each leg's centre, m/s.
        max_acceleration : float
            Acceleration limit of each leg's centre, m/s².
        t_start : float, optional
            Time the first leg starts, s (default 0).

        Returns
        -------
        ScheduleSupervisor
            The legs, then a hold at the last waypoint.

        Raises
        ------
        barrierplan.errors.ScenarioError
            The waypoints are not finite (x, y, z) triples.
        """
        w = np.asarray(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 1 or not np.isfinite(w).all():
            raise ScenarioError(f"waypoints: expected finite (x, y, z) triples, got {waypoints!r}")
        if w.shape[0] == 1:
            w = np.vstack([w, w])
        t = float(t_start)
        starts, durations = [], []
        for a, b in zip(w[:-1], w[1:]):
            T = leg_duration(float(np.linalg.norm(b - a)), max_speed, max_acceleration)
            starts.append(t)
            durations.append(T)
            t += T
        legs = Leg(r_from=w[:-1], r_to=w[1:], t_start=np.array(starts), duration=np.array(durations))
        return cls(legs=legs, hold=Leg.hold(w[-1], t_start=t))

    @property
    def end_time(self) -> float:
        """Time the last leg ends (the route's time), s."""
        return float(np.asarray(self.hold.t_start))


def _flow(plant):
    """The plant's ``(x, u, d) -> dx/dt``: a System's ``dynamics``, or eq. (12) for QuadrotorParams."""
    if isinstance(plant, QuadrotorParams):
        return lambda x, u, d: dynamics(x, u, d, plant)
    return plant.dynamics


def _rk4(x, u, d0, d_half, d1, dt, plant):
    """One RK4 step with the force d0 at t, d_half at t + dt/2 and d1 at t + dt.

    A plant with an ``rk4`` method of its own (the quadrotor: its stages' trigonometry by
    the addition theorems, :func:`barrierplan.systems.quadrotor.rk4`) takes the step itself.
    """
    if isinstance(plant, QuadrotorParams):
        return quadrotor_rk4(x, u, d0, d_half, d1, dt, plant)
    if hasattr(plant, "rk4"):
        return plant.rk4(x, u, d0, d_half, d1, dt)
    f = _flow(plant)
    k1 = f(x, u, d0)
    k2 = f(x + 0.5 * dt * k1, u, d_half)
    k3 = f(x + 0.5 * dt * k2, u, d_half)
    k4 = f(x + dt * k3, u, d1)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_step(x, u, d, t, dt, plant):
    """Return the state after one classical RK4 step with u and the force d(t) held.

    Parameters
    ----------
    x : array, shape (n,)
        State.
    u : array, shape (m,)
        Input, held over the step.
    d : callable or array, shape (3,)
        The force, N, or ``t -> force``.
    t, dt : float
        Start time and step, s.
    plant : System or QuadrotorParams
        The plant (QuadrotorParams: eq. 12).

    Returns
    -------
    array, shape (n,)
    """
    d_of_t = d if callable(d) else (lambda s: d)
    return _rk4(x, u, d_of_t(t), d_of_t(t + 0.5 * dt), d_of_t(t + dt), dt, plant)


def _once(t, tree):
    """Return ``tree`` unchanged, computed once into buffers: each float leaf divided by a 1 XLA cannot prove.

    XLA CPU copies a cheap producer into every kernel that reads it; a division is
    "expensive" to its fusion pass, so the quotient is computed once, in one kernel with
    what it is made of, and ``x / 1`` is exact. In a single flight this replaces
    :func:`~barrierplan.barriers.barrier.materialize` (a ``lax.cond``, which costs the
    conditional, its predicate and a copy kernel): 100.4 -> 89.3 kernels per control update
    on the paper's mission, bit for bit the same trace. In a batch the ``lax.cond`` is
    kept: its cost is shared by the runs, and the divided form fuses differently there
    (traces differ by ~1e-13). ``t`` is any finite traced scalar (``0 t + 1`` is the 1).
    """
    one = 0.0 * t + 1.0

    def div(a):
        a = jnp.asarray(a)
        return a / one.astype(a.dtype) if jnp.issubdtype(a.dtype, jnp.floating) else a

    return jax.tree_util.tree_map(div, tree)


def _control(t, x, leg, mode, loop: ClosedLoop, use_barrier, once=None):
    # The clipped phase is differentiated once; tracker and barrier use its exact local
    # expansion (value, r0', r0'' at t), which is much cheaper to differentiate again.
    # once(t, tree): _once in a single flight, materialize in a batch (see _once).
    plant, barrier, bounds = loop.plant, loop.barrier, loop.filter.input_bounds
    once = _once if once is None else once
    local = once(t, LocalReference.of(leg, t))
    u_nom = once(t, plant.track(t, x, local))
    a, c, lie = barrier_constraint(t, x, barrier, local, plant, loop.disturbance)
    a, c, lie = once(t, (a, c, lie))

    def filtered(u_nom, a, c):
        # margin δ >= 0: the filter asks γ2 h1 + min_d ℒh1 >= δ (the sampled-data margin)
        return filter_input(u_nom, a, c + loop.filter.margin, lambda_f=loop.filter.lambda_f,
                            bounds=bounds, weights=plant.qp_weights(loop.filter.lambda_f))

    def nominal(u_nom, a, c):
        u = u_nom if bounds is None else jnp.clip(u_nom, bounds.lower, bounds.upper)
        # axis 0: the inputs (a batch-last batch's runs are the trailing axis)
        return FilterResult(u=u, status=jnp.int32(FilterStatus.INACTIVE),
                            slack=jnp.maximum(c - jnp.sum(a * u, axis=0), 0.0), multiplier=jnp.asarray(0.0))

    # use_barrier is traced: one compiled loop flies both the barrier and the nominal flight
    res = jax.tree_util.tree_map(lambda f, n: jnp.where(use_barrier, f, n),
                                 filtered(u_nom, a, c), nominal(u_nom, a, c))
    # Materialise the filter's output before the integrator: otherwise XLA fuses the whole
    # barrier computation into every RK4 stage kernel and recomputes it there (~5x slower).
    res, lgd = once(t, (res, lie.lgd))
    r0, position = local.r0, plant.position(x)
    h0 = h0_axis(position, plant.thrust_axis(x), r0, barrier)
    euler, omega = plant.trace_fields(x)
    record = dict(
        t=t, position=position, velocity=plant.velocity(x), euler=euler, omega=omega, reference=r0,
        h0=h0, h1=lie.h, u_nominal=u_nom, u=res.u,
        abstract_state=mode, filter_status=res.status, slack=res.slack,
    )
    return res.u, lgd, record


def _run(cfg, x0, supervisor, wind, loop: ClosedLoop, dt, t0, reducer=None):
    # reducer (optional): folds each logged record into a small state instead of stacking it
    # (see simulate_batch_reduced); None returns the stacked records.
    control_every, updates_per_log, n_log, use_barrier, batched = cfg
    plant, once = loop.plant, (materialize if batched else _once)

    def integrate(x, u, lgd, i, wstate):
        """control_every RK4 steps with u held; returns the state, the wind state and d at the first step."""
        def one(x, wstate, j):
            t = t0 + (i + j) * dt
            (d0, dh, d1), wstate = wind.stage_forces(t, dt, lgd, wstate)
            return _rk4(x, u, d0, dh, d1, dt, plant), wstate, d0

        x, wstate, d_first = one(x, wstate, 0)
        if control_every > 1:
            x, wstate = jax.lax.fori_loop(1, control_every, lambda j, c: one(*c, j)[:2], (x, wstate))
        return x, wstate, d_first

    def fly(t, x, leg, mode, i, wstate):
        u, lgd, record = _control(t, x, leg, mode, loop, use_barrier, once)
        x, wstate, record["disturbance"] = integrate(x, u, lgd, i, wstate)
        return x, wstate, record

    # A supervisor with tables over 512 bytes (the hybrid controller's) reads them outside a
    # branch that holds the rest of the update; a small one (a schedule) runs inline, where a
    # branch would only add its cost (see _SMALL_BUFFER).
    large = reads_tables_apart(supervisor)
    if hasattr(supervisor, "loop_form"):
        # Its tables in pieces of <= _SMALL_BUFFER bytes, cut once before the loop, so that
        # the loop's body around the branch runs in sequence too (HybridSupervisor.loop_form):
        # 2.37 -> 2.07 us per step of the paper's mission, alternating in one process, bit
        # for bit the same trace (with the tables whole in the body: 1.1e-13 apart, no faster).
        supervisor = supervisor.loop_form()
        large = reads_tables_apart(supervisor)

    def plain(state):
        x, carry, i, wstate = state
        t = t0 + i * dt
        carry, leg, mode = supervisor.step(carry, t, plant.position(x))
        x, wstate, record = fly(t, x, leg, mode, i, wstate)
        return (x, carry, i + control_every, wstate), record

    layout = _passed_through(wind, t0, dt, wind.loop_state(t0, dt))

    def fly_changing(t, x, leg, mode, i, changing, fixed):
        x, wstate, record = fly(t, x, leg, mode, i, _join(changing, fixed, layout))
        return x, _split(wstate, layout)[0], record

    def split(state):
        x, carry, i, wstate = state
        t = t0 + i * dt
        carry, leg, mode = supervisor.step(carry, t, plant.position(x))
        if layout is None:
            x, wstate, record = isolated(t0, fly, t, x, leg, mode, i, wstate)
        else:
            # The wind's constant leaves (the turbulence's per-step constants) enter the
            # branch as operands only: returned from it, each cost a copy kernel per update
            # (89.3 -> 87.1 kernels per update in a single flight; bit for bit the same).
            changing, fixed = _split(wstate, layout)
            # The branch's predicate (t0 finite) is the run's, not the update's: the same at
            # every update, so XLA computes it once before the loop instead of once per update.
            x, changing, record = isolated(t0, fly_changing, t, x, leg, mode, i, changing, fixed)
            wstate = _join(changing, fixed, layout)
        return (x, carry, i + control_every, wstate), record

    def update(state, _):
        return split(state) if large else plain(state)

    def log_interval(state, _):
        # The wind's phasors are re-anchored exactly at every logged sample (no drift).
        x, carry, i, wstate = state
        state = (x, carry, i, wind.reanchor(t0 + i * dt, wstate))
        # the logging interval writes the trace: its own kernels are always tracked
        state, record = split(state) if large else isolated(t0 + i * dt, plain, state)
        if updates_per_log > 1:
            state, _ = jax.lax.scan(lambda s, _: (update(s, None)[0], None), state, None,
                                    length=updates_per_log - 1,
                                    unroll=min(_UNROLL, updates_per_log - 1))
        return state, record

    state = (x0, supervisor.init(), jnp.int32(0), wind.loop_state(t0, dt))
    if reducer is None:
        _, records = jax.lax.scan(log_interval, state, None, length=n_log)
        return records

    def fold(carry, _):
        state, acc = carry
        state, record = log_interval(state, None)
        return (state, reducer.update(acc, record)), None

    (_, acc), _ = jax.lax.scan(fold, (state, reducer.init()), None, length=n_log)
    return reducer.finish(acc)


def _passed_through(wind, t0, dt, wstate):
    """Which leaves of the wind's loop state ``stage_forces`` returns unchanged, as a tuple of bools (None: none).

    Found by tracing it once: a leaf passed through is the very tracer it was given. (The
    turbulence's per-step constants are computed once per flight and carried unchanged.)
    """
    seen = []

    def probe(st):
        # L_gd h1 of the wind's batch shape: (3,), or (3, B) for a batch-last model
        _, new = wind.stage_forces(t0, dt, jnp.zeros((3,) + jnp.shape(wind.bound)), st)
        if jax.tree_util.tree_structure(new) == jax.tree_util.tree_structure(st):
            seen.append(tuple(a is b for a, b in zip(jax.tree_util.tree_leaves(new), jax.tree_util.tree_leaves(st))))
        return new

    jax.eval_shape(probe, wstate)
    if not (seen and any(seen[0])):
        return None
    return jax.tree_util.tree_structure(wstate), seen[0]


def _split(wstate, layout):
    """``(changing, fixed)``: lists of the wind state's leaves, by ``layout`` from :func:`_passed_through`."""
    leaves, (_, fixed) = jax.tree_util.tree_leaves(wstate), layout
    return [a for a, f in zip(leaves, fixed) if not f], [a for a, f in zip(leaves, fixed) if f]


def _join(changing, fixed, layout):
    """The wind state from :func:`_split`'s two lists."""
    (treedef, mask), changing, fixed = layout, iter(changing), iter(fixed)
    return jax.tree_util.tree_unflatten(treedef, [next(fixed) if f else next(changing) for f in mask])


#: XLA CPU's ``execute_sequential_buffer_threshold``, bytes. Its runtime runs a computation's
#: kernels strictly in sequence, with no dependency tracking, only when every buffer they
#: touch is at most this. The loop's bodies touch the trace's arrays and the supervisor's
#: tables, so their kernels are tracked as a graph, which cost about a third of a step
#: (measured with ``perf`` on one core). A branch (:func:`isolated`) gets an executor of its
#: own, and when its operands are small its kernels run in sequence.
_SMALL_BUFFER = 512


_COMPILED: dict = {}

#: XLA options of the loop's compilation (this computation only; nothing else in the process;
#: an XLA that does not know them compiles with its defaults, :class:`~barrierplan._jax.OptionsIfKnown`).
#: Region analysis lets copy insertion see that a conditional's branches and the loop bodies
#: may write their results over their operands, which removes copy kernels of the carry: a
#: single flight of the paper's mission 87.1 -> 82.6 kernels per control update, the same
#: traces bit for bit (single and batched), measured alternating in one process.
_XLA_OPTIONS = {"xla_cpu_copy_insertion_use_region_analysis": True}

#: XLA options added for a batch-last batch's loop (:func:`simulate_batch_last`). XLA CPU hands
#: some reductions and elementwise products (the turbulence's sums over its modes, of
#: (3, 16, C) phasors) to YNNPACK, one library call each; its own fused loops are faster
#: there: 256 campaign flights, alternating in one process (6 rounds, load 2.6), 245 -> 224
#: ns per drone-step batch-last, the same traces bit for bit; the vmapped loop 308 -> 301,
#: within the noise, so it keeps the defaults.
_BATCH_LAST_XLA_OPTIONS = {"xla_cpu_experimental_ynn_fusion_type": ""}


#: Control updates per iteration of the inner loop. Session 2 measured 3 fastest (one core,
#: µs per closed-loop step: 5.9/5.8/5.7 with 1, 5.5 with 2, 5.2/4.8/5.1 with 3). With the
#: loop at ~53 kernels per update (session 7, paper's mission, one process alternating,
#: 11 rounds, CPU): 1.442 with 1, 1.503 with 2, 1.448 with 3; batched (256 campaign flights,
#: M drone-steps per CPU-second) 2.40 with 1, 2.36 with 3; but jit(run) compiles in 3.2 s
#: CPU with 1 against 4.2-4.9 s with 2-3 (cold, twice each): 1.
_UNROLL = 1

#: Runs per vmapped chunk in :func:`simulate_batch_vmapped`, flown chunk after chunk (``lax.map``).
#: Measured on the built-in mission's campaign chunks (one core, µs per run-step): 4.5 at 8,
#: 3.4 at 16, 2.8 at 32, 2.4-3.0 at 64, 3.1-3.6 at 128-256 (larger batches leave the cache).
BATCH_CHUNK = 64


def _chunked_vmap(run, batch_supervisor):
    """Return ``run`` vmapped over the leading axis, evaluated :data:`BATCH_CHUNK` runs at a time.

    The batch is padded to a multiple of the chunk by repeating its last run (the padding is
    cut off the result), so one compilation serves every batch size in a range.
    """
    in_axes = (0, 0 if batch_supervisor else None, 0, None, None, None)
    return _chunked(jax.vmap(run, in_axes=in_axes), batch_supervisor)


def _chunked(vrun, batch_supervisor, chunk=None):
    """Return the batched ``vrun`` (leading batch axis in and out) evaluated ``chunk`` runs at a time (``lax.map``)."""
    size = BATCH_CHUNK if chunk is None else int(chunk)

    def batched(x0, supervisor, wind, dt, t0, barrier):
        n = x0.shape[0]
        if n <= size:
            return vrun(x0, supervisor, wind, dt, t0, barrier)
        chunks = -(-n // size)
        pad = chunks * size - n

        def split(a):
            a = jnp.asarray(a)
            if pad:
                a = jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)], axis=0)
            return a.reshape((chunks, size) + a.shape[1:])

        lanes = (x0, supervisor if batch_supervisor else None, wind)
        lanes = jax.tree_util.tree_map(split, lanes)

        def chunk(args):
            x, sup, w = args
            return vrun(x, sup if batch_supervisor else supervisor, w, dt, t0, barrier)

        out = jax.lax.map(chunk, lanes)
        return jax.tree_util.tree_map(lambda a: a.reshape((chunks * size,) + a.shape[2:])[:n], out)

    return batched


def _per_run(tree, runs):
    """``tree`` (one run's state) repeated for each of ``runs`` runs along a new leading axis."""
    return jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (runs,) + jnp.shape(a)), tree)


@pytree_dataclass(static=("runs", "batched"))
class _Lanes(AbstractSupervisor):
    """A supervisor for the batch-last loop: ``inner`` vmapped over the runs, its legs batch-last.

    The loop of a batch-last batch hands it the positions (3, B); the inner supervisor's step
    (and its batching rule for events, ``controllers.hybrid._on_event``) runs vmapped over them,
    and the leg's (B, 3) leaves come back transposed to (3, B), so that the tracker and the
    barrier read each component as a row of runs. The carry is the inner one per run (B, ...).
    """

    inner: object
    runs: int
    batched: bool = False

    def init(self):
        if self.batched:
            return jax.vmap(lambda s: s.init())(self.inner)
        return _per_run(self.inner.init(), self.runs)

    def step(self, carry, t, x):
        step = jax.vmap(lambda s, c, p: s.step(c, t, p), in_axes=(0 if self.batched else None, 0, 1))
        carry, leg, mode = step(self.inner, carry, x)
        leg = Leg(r_from=leg.r_from.T, r_to=leg.r_to.T, t_start=leg.t_start, duration=leg.duration)
        return carry, leg, mode

    def loop_form(self):
        # a shared supervisor's tables in pieces (HybridSupervisor.loop_form); per-run ones stay whole
        if self.batched or not hasattr(self.inner, "loop_form"):
            return self
        return _Lanes(self.inner.loop_form(), self.runs, self.batched)


@dataclass(frozen=True, eq=False)
class _LanesReducer:
    """A reducer for the batch-last loop: ``inner``'s state per run (B, ...), each record's runs on its trailing axis.

    The loop hands it records whose batched fields are (..., B) and whose time is shared;
    the inner reducer folds each run's own sample (vmapped), so it sees the same records as
    in a single flight, and ``finish`` gives its outputs with a leading batch axis B.
    """

    inner: object
    runs: int

    def init(self):
        return _per_run(self.inner.init(), self.runs)

    def update(self, state, record):
        axes = {k: (None if k == "t" else -1) for k in record}
        return jax.vmap(self.inner.update, in_axes=(0, axes))(state, record)

    def finish(self, state):
        return jax.vmap(self.inner.finish)(state)


def _batch_last(run, batch_supervisor, reduced):
    """Return ``run`` (one batch-last batch: x0 (n, B), wind leaves (..., B)) with batch-first arguments and results.

    Each leaf of the wind moves its leading batch axis last (its bound (B,) then names the
    batch shape); each logged field comes back as (B, N, ...), the time broadcast to (B, N);
    a reducer's outputs (``reduced``) come back as :class:`_LanesReducer` gives them, (B, ...).
    """

    def lanes(x0, supervisor, wind, dt, t0, barrier):
        n = x0.shape[0]
        wind = jax.tree_util.tree_map(lambda a: jnp.moveaxis(jnp.asarray(a), 0, -1), wind)
        out = run(x0.T, _Lanes(supervisor, n, batch_supervisor), wind, dt, t0, barrier, lanes=n)
        if reduced:
            return out
        return {k: (jnp.broadcast_to(v, (n,) + v.shape) if k == "t" else jnp.moveaxis(v, -1, 0))
                for k, v in out.items()}

    return lanes


def _compiled(cfg, batched, batch_supervisor, loop: ClosedLoop, reducer=None, last_chunk=None):
    """Return the jitted loop with the closed loop's parameters baked in as constants.

    Constant parameters let XLA fold them (1/J, ε², the products of eq. 13): the closed-loop
    step is about 2x cheaper than with traced parameters. One compilation per distinct
    closed loop (and per configuration, pytree structure and shapes); the persistent cache
    keeps them between processes. A batch is vmapped, or flown batch-last in chunks of
    ``last_chunk`` runs.
    """
    key = (cfg, batched, batch_supervisor, loop.key(), None if reducer is None else reducer.key(), last_chunk)
    fn = _COMPILED.get(key)
    if fn is None:

        def run(x0, supervisor, wind, dt, t0, barrier, lanes=None):
            # lanes: the runs of a batch-last batch, whose reducer folds each run's own samples
            fold = reducer if lanes is None or reducer is None else _LanesReducer(reducer, lanes)
            return _run(cfg + (barrier, batched), x0, supervisor, wind, loop, dt, t0, fold)

        if batched and last_chunk is not None:
            # chunks of last_chunk runs, each flown batch-last (_batch_last)
            run = _chunked(_batch_last(run, batch_supervisor, reducer is not None), batch_supervisor, last_chunk)
        elif batched:
            run = _chunked_vmap(run, batch_supervisor)
        if last_chunk is None:
            fn = OptionsIfKnown(run, _XLA_OPTIONS)
        else:
            fn = OptionsIfKnown(run, dict(_XLA_OPTIONS, **_BATCH_LAST_XLA_OPTIONS), _XLA_OPTIONS)
        _COMPILED[key] = fn
    return fn


def _config(loop: ClosedLoop, duration, t0):
    if not (isinstance(t0, int | float) and math.isfinite(t0)):
        raise ScenarioError(f"simulate: t0 must be a finite number, got {t0!r}")
    timing = loop.timing
    n_log = timing.samples(duration)
    # use_barrier is not here: it is a traced argument of the loop (one compilation for both)
    return (timing.control_every, timing.log_every // timing.control_every, n_log)


def _check_inputs(loop, x0, wind):
    if not isinstance(loop, ClosedLoop):
        raise ScenarioError(f"simulate: loop must be a ClosedLoop, got {type(loop).__name__}")
    if not isinstance(wind, WindModel):
        raise ScenarioError(f"simulate: wind must be a WindModel, got {type(wind).__name__}")
    n = loop.plant.state_dim
    if np.shape(x0) != (n,):
        raise ScenarioError(f"simulate: x0 must have the plant's shape ({n},), got {np.shape(x0)}")
    if not np.isfinite(np.asarray(x0)).all():
        raise ScenarioError("simulate: x0 must be finite")


def simulate(loop: ClosedLoop, supervisor, wind: WindModel, x0, duration: float, *,
             use_barrier: bool = True, t0: float = 0.0) -> Trace:
    r"""Fly the closed loop for ``duration`` s and return the logged :class:`Trace`.

    Parameters
    ----------
    loop : ClosedLoop
        Plant, barrier, tracker, filter (λ_f, input bounds, the sampled-data margin δ), the
        disturbance set D of the robust condition, and the timing (dt, control and log
        periods).
    supervisor : AbstractSupervisor
        Gives the leg per control update (:class:`ScheduleSupervisor`, the hybrid controller).
    wind : WindModel
        The applied wind (clipped to its own bound).
    x0 : array, shape (n,)
        Initial state of the plant (the quadrotor's (r, v, ξ, ω)).
    duration : float
        s; the trace holds samples t0, t0 + Δ, ..., up to t0 + duration (Δ = dt log_every).
    use_barrier : bool
        False: the nominal tracker alone (h0, h1 still logged, ``slack`` = the violation).
    t0 : float
        Start time, s.

    Returns
    -------
    Trace

    Raises
    ------
    barrierplan.errors.ScenarioError
        An argument is of the wrong kind or out of range.
    """
    _check_inputs(loop, x0, wind)
    cfg = _config(loop, duration, t0)
    fn = _compiled(cfg, False, False, loop)
    records = fn(jnp.asarray(x0, jnp.float64), supervisor, wind,
                 jnp.asarray(loop.timing.dt, jnp.float64), jnp.asarray(t0, jnp.float64),
                 jnp.asarray(bool(use_barrier)))
    return Trace(**jax.device_get(records))


def reads_tables_apart(supervisor) -> bool:
    """Whether the loop reads ``supervisor``'s tables outside the branch of the update (see :func:`_run`).

    Parameters
    ----------
    supervisor : AbstractSupervisor
        Its leaves may be arrays or :class:`jax.ShapeDtypeStruct`.

    Returns
    -------
    bool
        True when a leaf is over :data:`_SMALL_BUFFER` bytes (the hybrid controller's tables).
    """
    return any(math.prod(jnp.shape(a)) * jnp.result_type(a).itemsize > _SMALL_BUFFER
               for a in jax.tree_util.tree_leaves(supervisor))


def compile_ahead(loop: ClosedLoop, supervisor, wind: WindModel, x0, duration: float, *,
                  t0: float = 0.0) -> None:
    """Compile :func:`simulate`'s loop for these arguments without flying it.

    Only shapes and dtypes are read: ``supervisor``'s leaves may be :class:`jax.ShapeDtypeStruct`,
    so the loop can be compiled (e.g. in a thread, while planning runs) before the tables are
    known. A later :func:`simulate` of the same loop, duration and shapes reuses it.

    Parameters
    ----------
    loop, supervisor, wind, x0, duration, t0
        As for :func:`simulate` (duration and t0 in s).
    """
    _check_inputs(loop, x0, wind)
    fn = _compiled(_config(loop, duration, t0), False, False, loop)
    scalar = jax.ShapeDtypeStruct((), jnp.float64)
    fn.compile(jnp.asarray(x0, jnp.float64), supervisor, wind, scalar, scalar,
               jax.ShapeDtypeStruct((), jnp.bool_))


def _batch_x0(who, loop, x0, wind):
    """Check a batch's arguments; return x0 as a (B, n) float64 array."""
    x0 = jnp.asarray(x0, jnp.float64)
    n = loop.plant.state_dim if isinstance(loop, ClosedLoop) else 12
    if x0.ndim != 2 or x0.shape[1] != n:
        raise ScenarioError(f"{who}: x0 must have shape (B, {n}), got {x0.shape}")
    _check_inputs(loop, x0[0], wind)
    return x0


def simulate_batch(loop: ClosedLoop, supervisor, wind: WindModel, x0, duration: float, *,
                   batch_supervisor: bool = False, use_barrier: bool = True,
                   t0: float = 0.0) -> Trace:
    """Fly a batch of runs, batch-last when the plant broadcasts (:func:`broadcasts`), else vmapped; arrays of the Trace are (B, N, ...).

    Parameters
    ----------
    loop : ClosedLoop
        As for :func:`simulate`.
    supervisor : AbstractSupervisor
        Shared, or batched (leading axis B on every leaf) when ``batch_supervisor``.
    wind : WindModel
        Every leaf with a leading batch axis B (build it with :func:`stack`).
    x0 : array, shape (B, n)
        Initial states of the plant.
    duration : float
        s, as for :func:`simulate`.
    batch_supervisor : bool
        Whether ``supervisor`` is batched.
    use_barrier : bool
        False: the nominal tracker alone.
    t0 : float
        Start time, s.

    Returns
    -------
    Trace
        Batched: arrays (B, N, ...).
    """
    how = BatchLast(batch_supervisor=batch_supervisor, use_barrier=use_barrier, t0=t0)
    return _fly_batch(loop, supervisor, wind, x0, duration, how, _last_chunk(loop, how))


#: Runs per chunk of :func:`simulate_batch` and :func:`simulate_batch_last` by default.
#: ``bench_batch_last.py``, 1000 campaign flights, speed-up over the vmapped batch by runs
#: per chunk (7 rounds, load 1.0-1.1): 64 1.24x, 128 1.40x, 256 1.33x, 1000 1.56x (one
#: round of 1000 at 1.07x); 256 runs' turbulence state (1.5 KB a run) fits a core's L2.
BATCH_LAST_CHUNK = 256


@dataclass(frozen=True)
class BatchLast:
    """How :func:`simulate_batch_last` flies a batch: chunks of ``chunk`` runs with the batch axis last.

    Attributes
    ----------
    chunk : int
        Runs per chunk (>= 1), each flown with the state (n, chunk): every component a
        contiguous row of runs, so XLA's elementwise kernels vectorise across them.
    batch_supervisor : bool
        Whether the supervisor is batched (leading axis B on every leaf).
    use_barrier : bool
        False: the nominal tracker alone.
    t0 : float
        Start time, s.

    Raises
    ------
    barrierplan.errors.ScenarioError
        ``chunk`` is not a positive integer.
    """

    chunk: int = BATCH_LAST_CHUNK
    batch_supervisor: bool = False
    use_barrier: bool = True
    t0: float = 0.0

    def __post_init__(self):
        if isinstance(self.chunk, bool) or not isinstance(self.chunk, int | np.integer) or self.chunk < 1:
            raise ScenarioError(f"batch-last: chunk must be a positive integer (runs), got {self.chunk!r}")
        object.__setattr__(self, "chunk", int(self.chunk))


def broadcasts(plant) -> bool:
    """Whether ``plant``'s functions broadcast over a trailing batch axis (state (n, B)), so batches fly batch-last.

    The quadrotor's do (tested against one run at a time). A
    :class:`~barrierplan.systems.protocol.System` says so with ``batch_last = True``; one
    written for a single state (n,), as most are, is flown vmapped instead
    (:func:`simulate_batch_vmapped`): batch-last, a ``jnp.concatenate`` of its components or
    a ``jnp.cross`` over the last axis would fail or, worse, mix the runs.

    Parameters
    ----------
    plant : System or QuadrotorParams
        The closed loop's plant.

    Returns
    -------
    bool
    """
    return isinstance(plant, QuadrotorParams) or getattr(plant, "batch_last", False) is True


def _last_chunk(loop, how):
    """``how.chunk`` for a plant that broadcasts (:func:`broadcasts`): chunks flown batch-last; else None (vmapped)."""
    return how.chunk if broadcasts(loop.plant) else None


def _batch_last_plant(who, loop):
    if isinstance(loop, ClosedLoop) and not broadcasts(loop.plant):
        raise ScenarioError(f"{who}: the plant {type(loop.plant).__name__} does not declare batch_last = True "
                            "(its functions must broadcast over a trailing batch axis); fly it with "
                            "simulate_batch, which vmaps such a plant")


def _fly_batch(loop, supervisor, wind, x0, duration, how: BatchLast, last_chunk, reducer=None):
    """Fly a batch vmapped (``last_chunk`` None) or batch-last in chunks of ``last_chunk`` runs; records or the reducer's outputs."""
    x0 = _batch_x0("simulate_batch" + ("_reduced" if reducer is not None else ""), loop, x0, wind)
    cfg = _config(loop, duration, how.t0)
    fn = _compiled(cfg, True, how.batch_supervisor, loop, reducer, last_chunk)
    out = fn(x0, supervisor, wind, jnp.asarray(loop.timing.dt, jnp.float64),
             jnp.asarray(how.t0, jnp.float64), jnp.asarray(bool(how.use_barrier)))
    out = jax.device_get(out)
    return Trace(**out) if reducer is None else {k: np.asarray(v) for k, v in out.items()}


def simulate_batch_last(loop: ClosedLoop, supervisor, wind: WindModel, x0, duration: float,
                        how: BatchLast = BatchLast()) -> Trace:
    """Fly a batch like :func:`simulate_batch`, each chunk with the batch axis last; the same Trace to rounding.

    The same functions of the step (dynamics, barrier, tracker, QP, wind) broadcast over a
    trailing batch axis; the supervisor's step runs vmapped on the runs' positions. Traces
    agree with :func:`simulate_batch` to ~1e-12 (XLA fuses the two layouts differently).

    Parameters
    ----------
    loop : ClosedLoop
        As for :func:`simulate`.
    supervisor : AbstractSupervisor
        Shared, or batched when ``how.batch_supervisor``.
    wind : WindModel
        Every leaf with a leading batch axis B (:func:`stack`).
    x0 : array, shape (B, n)
        Initial states of the plant.
    duration : float
        s, as for :func:`simulate`.
    how : BatchLast
        Runs per chunk, whether the supervisor is batched, use_barrier, t0 (s).

    Returns
    -------
    Trace
        Batched: arrays (B, N, ...).
    """
    _batch_last_plant("simulate_batch_last", loop)
    return _fly_batch(loop, supervisor, wind, x0, duration, _checked(how), how.chunk)


def simulate_batch_last_reduced(loop: ClosedLoop, supervisor, wind: WindModel, x0, duration: float,
                                reducer, how: BatchLast = BatchLast()) -> dict:
    """Fly a batch like :func:`simulate_batch_reduced`, each chunk with the batch axis last.

    Parameters
    ----------
    loop, supervisor, wind, x0, duration, reducer
        As for :func:`simulate_batch_reduced` (duration in s); the supervisor is shared.
    how : BatchLast
        Runs per chunk, use_barrier, t0 (s); ``batch_supervisor`` must be False.

    Returns
    -------
    dict of numpy.ndarray
        ``reducer.finish`` per run, each with a leading batch axis B.

    Raises
    ------
    barrierplan.errors.ScenarioError
        ``how`` is not a BatchLast or asks for a batched supervisor.
    """
    how = _checked(how)
    _batch_last_plant("simulate_batch_last_reduced", loop)
    if how.batch_supervisor:
        raise ScenarioError("simulate_batch_last_reduced: the supervisor is shared (batch_supervisor=False)")
    return _fly_batch(loop, supervisor, wind, x0, duration, how, how.chunk, reducer)


def _checked(how):
    if not isinstance(how, BatchLast):
        raise ScenarioError(f"simulate_batch_last: how must be a BatchLast, got {type(how).__name__}")
    return how


def simulate_batch_vmapped(loop: ClosedLoop, supervisor, wind: WindModel, x0, duration: float,
                           how: BatchLast = BatchLast()) -> Trace:
    """Fly a batch with ``jax.vmap`` of :func:`simulate`'s loop, :data:`BATCH_CHUNK` runs per vmap (the reference of ``bench_batch_last.py``).

    :func:`simulate_batch` flew this way before the batch-last layout, which is faster
    (``bench_batch_last.py``); the two agree to ~1e-12.

    Parameters
    ----------
    loop, supervisor, wind, x0, duration
        As for :func:`simulate_batch` (duration in s).
    how : BatchLast
        ``batch_supervisor``, ``use_barrier`` and ``t0`` (s); ``chunk`` is not read.

    Returns
    -------
    Trace
        Batched: arrays (B, N, ...).
    """
    return _fly_batch(loop, supervisor, wind, x0, duration, _checked(how), None)


def simulate_batch_reduced(loop: ClosedLoop, supervisor, wind: WindModel, x0, duration: float,
                           reducer, *, use_barrier: bool = True, t0: float = 0.0) -> dict:
    """Fly a batch like :func:`simulate_batch` (batch-last when the plant broadcasts), folding each run's samples into ``reducer`` as it flies.

    No per-sample array is kept: the loop carries the reducer's state (one per run) and
    returns only what ``reducer.finish`` makes of it, so memory does not grow with the
    duration or the number of logged samples.

    Parameters
    ----------
    loop : ClosedLoop
        Plant, barrier, tracker, filter, D and timing, as for :func:`simulate`.
    supervisor : AbstractSupervisor
        Shared by the runs.
    wind : WindModel
        Leaves with a leading batch axis B (:func:`stack`).
    x0 : array, shape (B, n)
        Initial states (n the plant's state dimension).
    duration : float
        s, as for :func:`simulate`.
    reducer : object
        ``init()`` -> state pytree; ``update(state, record)`` -> state, with ``record`` one
        logged sample (the :class:`Trace` fields of one run at one time); ``finish(state)``
        -> dict of arrays; ``key()`` -> a hashable value of everything it bakes into the
        compiled loop (its arrays are compile-time constants).
    use_barrier : bool
        False: the nominal tracker alone.
    t0 : float
        Start time, s.

    Returns
    -------
    dict of numpy.ndarray
        ``reducer.finish`` per run, each with a leading batch axis B.
    """
    how = BatchLast(use_barrier=use_barrier, t0=t0)
    return _fly_batch(loop, supervisor, wind, x0, duration, how, _last_chunk(loop, how), reducer)


def stack(trees):
    """Stack a list of pytrees with the same structure along a new leading axis (for batches).

    Parameters
    ----------
    trees : sequence of pytree
        Pytrees of one structure and equal leaf shapes.

    Returns
    -------
    pytree
        The same structure, each leaf of shape (len(trees), ...).
    """
    return jax.tree_util.tree_map(lambda *a: jnp.stack([jnp.asarray(v) for v in a]), *trees)


def release_compiled() -> None:
    """Drop every loop compiled so far and give the freed memory back to the operating system.

    For a process that moves on to flights of other shapes and will not fly these again (the
    campaign's one-off re-flights: its integration error at dt/2, the falsification, its
    replay). Each compiled loop holds ~150 MB, and glibc keeps freed memory in its arenas
    unless trimmed: without both, a campaign process of 64 flights of 30 s went from 626 MB
    after its chunks to 1.4 GB through its checks; with them its peak stays under 1 GB. A
    loop flown again afterwards is compiled again (or read from the persistent cache).
    """
    import ctypes
    import gc

    _COMPILED.clear()
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: the memory is reused, not returned
        pass
