r"""Bounded wind-force profiles and the disturbance set D (Section IV).

Every profile is a frozen dataclass registered as a pytree with ``force(t, lgd_h1=None)``
returning a world-frame force in N, shape (3,). :class:`WindModel` sums its profiles and clips
each component to the box :math:`D = \{d : |d_i| \le d_{max}\}` that the robust barrier
condition guards against, so the applied force is always inside D.

:class:`WorstCase` is the adversary the barrier is designed against: at each instant it picks
the vertex of its box that minimises :math:`\mathcal{L}h_1`, i.e.
:math:`d_i = -a\,\mathrm{sign}(L_{g_d} h_{1,i})`; it needs :math:`L_{g_d}h_1` from the loop.
"""

from __future__ import annotations

import math

import numpy as np

from barrierplan._jax import jnp
from barrierplan._pytree import pytree_dataclass
from barrierplan._validate import (
    finite_array,
    finite_scalar,
    is_concrete,
    nonnegative,
    positive,
)
from barrierplan.errors import ScenarioError
from barrierplan.systems.trig import sin, sin_cos

_KEY = "disturbance.wind"


@pytree_dataclass
class DisturbanceSet:
    r"""The disturbance set :math:`D = \{d : |d_i| \le d_{max}\}` the barrier is designed against.

    One definition gives the robust term of the barrier condition, the adversary's choice and
    the clip of the applied wind (hj_reachability keeps D on the dynamics the same way).

    Parameters
    ----------
    bound : float
        :math:`d_{max}`, N (>= 0).

    Examples
    --------
    >>> D = DisturbanceSet(bound=30.0)
    >>> D.extreme_point(jnp.array([1.0, -2.0, 0.0])).tolist()
    [-30.0, 30.0, -0.0]
    >>> float(D.robust_term(jnp.array([1.0, -2.0, 0.0])))
    -90.0
    """

    bound: float

    def __post_init__(self):
        if is_concrete(self.bound):
            object.__setattr__(self, "bound", nonnegative("disturbance.bound", self.bound))

    def extreme_point(self, direction):
        r"""The d in D minimising :math:`\text{direction} \cdot d` (a vertex: :math:`-d_{max}\,\mathrm{sign}`).

        Parameters
        ----------
        direction : array_like, shape (3,)
            The vector d is paired with, e.g. :math:`L_{g_d}h_1` (any units).

        Returns
        -------
        array, shape (3,)
            The minimising vertex of D, N.
        """
        return -self.bound * jnp.sign(jnp.asarray(direction))

    def robust_term(self, lgd):
        r""":math:`\min_{d \in D} L_{g_d}h\,d = -d_{max}\|L_{g_d}h\|_1`.

        Parameters
        ----------
        lgd : array_like, shape (3,)
            :math:`L_{g_d}h`, the barrier's gradient along the disturbance input (units of h per N s).

        Returns
        -------
        scalar array
            The worst disturbance contribution to :math:`\dot h` (units of h per s; <= 0).
        """
        # over the components (axis 0): also B terms at once for a batch-last lgd (3, B)
        return -self.bound * jnp.sum(jnp.abs(jnp.asarray(lgd)), axis=0)

    def clip(self, d):
        """The nearest point of D to the force d (componentwise clip), N.

        Parameters
        ----------
        d : array_like, shape (3,)
            A force, N.

        Returns
        -------
        array, shape (3,)
            d with each component clipped to :math:`[-d_{max}, d_{max}]`, N.
        """
        return jnp.clip(d, -self.bound, self.bound)


def _unit_direction(key, direction):
    d = finite_array(f"{key}.direction", direction, (3,))
    n = float(np.linalg.norm(d))
    if n == 0.0:
        raise ScenarioError(f"{key}.direction: must be non-zero, got {d.tolist()}")
    out = d / n
    out.setflags(write=False)
    return out


def _smootherstep(s):
    """C^2 ramp 0 -> 1 on [0, 1] (6s^5 - 15s^4 + 10s^3), clipped outside."""
    s = jnp.clip(s, 0.0, 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


@pytree_dataclass
class ConstantWind:
    """A constant force ``amplitude * direction / |direction|`` (N).

    Attributes
    ----------
    direction : array_like, shape (3,)
        Direction the force pushes (normalised on construction; must be non-zero).
    amplitude : float
        Force magnitude, N (>= 0).

    Examples
    --------
    >>> ConstantWind(direction=(0, 2.0, 0), amplitude=3.0).force(0.0).tolist()
    [0.0, 3.0, 0.0]
    """

    direction: object
    amplitude: float

    def __post_init__(self):
        if is_concrete(self.direction, self.amplitude):
            object.__setattr__(self, "direction", _unit_direction(_KEY, self.direction))
            object.__setattr__(self, "amplitude", nonnegative(f"{_KEY}.amplitude", self.amplitude))

    def force(self, t, lgd_h1=None):
        """Return the force at time t (s), shape (3,).

            Parameters
            ----------
            t : float or array
                Time t, s.
            lgd_h1 : array, shape (3,), optional
                The barrier's disturbance gradient :math:`L_{g_d}h_1`; unused by this profile.

            Returns
            -------
            array, shape (3,)
                World-frame force d(t), N.
        """
        return jnp.asarray(self.amplitude) * jnp.asarray(self.direction) + 0.0 * t


@pytree_dataclass
class Gust:
    r"""A gust: zero, a C² rise over ``rise`` s from ``start``, full amplitude, a fall ending at ``end``.

    Full amplitude on [start + rise, end - rise]; zero outside [start, end]. The ramp is the
    quintic smootherstep, so the force is C² in t.

    Parameters
    ----------
    start, end : float
        s, start < end.
    direction : array_like, shape (3,)
        Direction the force pushes (normalised); "from the east" is (-1, 0, 0).
    amplitude : float
        N, >= 0.
    rise : float
        s, 0 <= 2 rise <= end - start (0 gives a step).

    Examples
    --------
    >>> g = Gust.paper()
    >>> [abs(float(g.force(t)[0])) for t in (59.0, 70.0, 81.0)]
    [0.0, 30.0, 0.0]
    """

    start: float
    end: float
    direction: object
    amplitude: float
    rise: float

    def __post_init__(self):
        if not is_concrete(self.start, self.end, self.direction, self.amplitude, self.rise):
            return
        start = finite_scalar(f"{_KEY}.start", self.start)
        end = finite_scalar(f"{_KEY}.end", self.end)
        rise = nonnegative(f"{_KEY}.rise", self.rise)
        if not end > start:
            raise ScenarioError(f"{_KEY}.end: must be after start {start}, got {end}")
        if 2.0 * rise > end - start:
            raise ScenarioError(
                f"{_KEY}.rise: rise and fall ({2 * rise} s) must fit in [start, end] "
                f"({end - start} s); shorten rise"
            )
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(self, "rise", rise)
        object.__setattr__(self, "direction", _unit_direction(_KEY, self.direction))
        object.__setattr__(self, "amplitude", nonnegative(f"{_KEY}.amplitude", self.amplitude))

    @classmethod
    def paper(cls) -> Gust:
        """The built-in scenario's gust: 30 N from the east between t = 60 and 80 s, 2 s ramps.

        Returns
        -------
        Gust
            The paper's gust.
        """
        return cls(start=60.0, end=80.0, direction=(-1.0, 0.0, 0.0), amplitude=30.0, rise=2.0)

    def envelope(self, t):
        """Return the gust's scale in [0, 1] at time t.

        Parameters
        ----------
        t : float or array
            Time t, s.

        Returns
        -------
        scalar array
            0 outside [start, end], 1 on [start + rise, end - rise], the C² ramp between.
        """
        # times 1/rise rather than divided by rise: in the loop a division ends an XLA kernel,
        # and the gust at RK4's three stage times was six of them per step; the reciprocal is
        # one, shared (the ramp moves by at most an ulp of its argument)
        inv = 1.0 / jnp.maximum(self.rise, 1e-12)
        up = _smootherstep((t - self.start) * inv)
        down = _smootherstep((self.end - t) * inv)
        return jnp.minimum(up, down)

    def force(self, t, lgd_h1=None):
        """Return the force at time t (s), shape (3,).

            Parameters
            ----------
            t : float or array
                Time t, s.
            lgd_h1 : array, shape (3,), optional
                The barrier's disturbance gradient :math:`L_{g_d}h_1`; unused by this profile.

            Returns
            -------
            array, shape (3,)
                World-frame force d(t), N.
        """
        return self.envelope(t) * self.amplitude * jnp.asarray(self.direction)


@pytree_dataclass
class SinusoidWind:
    """``amplitude * direction * sin(2 pi t / period + phase)`` (N).

    Attributes
    ----------
    direction : array_like, shape (3,)
        Direction the force pushes (normalised on construction; must be non-zero).
    amplitude : float
        Peak force, N (>= 0).
    period : float
        Period, s (> 0).
    phase : float
        Phase at t = 0, rad.

    Examples
    --------
    >>> w = SinusoidWind(direction=(1, 0, 0), amplitude=2.0, period=4.0, phase=0.0)
    >>> round(float(w.force(1.0)[0]), 12)
    2.0
    """

    direction: object
    amplitude: float
    period: float
    phase: float

    def __post_init__(self):
        if not is_concrete(self.direction, self.amplitude, self.period, self.phase):
            return
        object.__setattr__(self, "direction", _unit_direction(_KEY, self.direction))
        object.__setattr__(self, "amplitude", nonnegative(f"{_KEY}.amplitude", self.amplitude))
        object.__setattr__(self, "period", positive(f"{_KEY}.period", self.period))
        object.__setattr__(self, "phase", finite_scalar(f"{_KEY}.phase", self.phase))

    def force(self, t, lgd_h1=None):
        """Return the force at time t (s), shape (3,).

            Parameters
            ----------
            t : float or array
                Time t, s.
            lgd_h1 : array, shape (3,), optional
                The barrier's disturbance gradient :math:`L_{g_d}h_1`; unused by this profile.

            Returns
            -------
            array, shape (3,)
                World-frame force d(t), N.
        """
        s = sin(2.0 * math.pi * t / self.period + self.phase)
        return self.amplitude * s * jnp.asarray(self.direction)


_TURBULENCE_MODES = 16


@pytree_dataclass
class Turbulence:
    r"""Seeded, smooth, bounded turbulence: per axis a sum of random-phase sinusoids.

    :math:`d_i(t) = a \sum_k w_k \sin(\Omega_{ik} t + \varphi_{ik})` with
    :math:`\sum_k w_k = 1`, so :math:`|d_i| \le a` always; the angular frequencies are drawn
    log-uniformly in :math:`[0.2, 5] / \tau_c` (a band around the correlation time
    :math:`\tau_c`), the weights fall off as :math:`\Omega^{-5/6}` (a von Kármán-like slope).
    The same seed gives the same wind.

    Attributes
    ----------
    amplitude : float
        a, the bound on each component, N (>= 0).
    correlation_time : float
        :math:`\tau_c`, s (> 0).
    seed : int
        Seed of the modes' draw (>= 0).
    omegas, phases, weights : array, shape (3, M), derived
        The modes' angular frequencies :math:`\Omega_{ik}` (rad/s), phases :math:`\varphi_{ik}`
        (rad) and weights :math:`w_k` (sum 1 per axis); computed from the three above, not set.

    Examples
    --------
    >>> w = Turbulence(amplitude=5.0, correlation_time=2.0, seed=3)
    >>> bool(abs(w.force(1.0)).max() <= 5.0)
    True
    """

    amplitude: float
    correlation_time: float
    seed: int
    omegas: object = None
    phases: object = None
    weights: object = None

    def __post_init__(self):
        if not is_concrete(self.amplitude, self.correlation_time, self.seed):
            return
        amp = nonnegative(f"{_KEY}.amplitude", self.amplitude)
        tau = positive(f"{_KEY}.correlation_time", self.correlation_time)
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or int(self.seed) < 0:
            raise ScenarioError(f"{_KEY}.seed: expected a non-negative integer, got {self.seed!r}")
        rng = np.random.default_rng(int(self.seed))
        omegas = np.exp(rng.uniform(np.log(0.2), np.log(5.0), (3, _TURBULENCE_MODES))) / tau
        phases = rng.uniform(0.0, 2.0 * np.pi, (3, _TURBULENCE_MODES))
        weights = omegas ** (-5.0 / 6.0)
        weights = weights / weights.sum(axis=1, keepdims=True)
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "correlation_time", tau)
        object.__setattr__(self, "seed", np.int64(int(self.seed)))
        object.__setattr__(self, "omegas", omegas)
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "weights", weights)

    def force(self, t, lgd_h1=None):
        """Return the force at time t (s), shape (3,).

            Parameters
            ----------
            t : float or array
                Time t, s.
            lgd_h1 : array, shape (3,), optional
                The barrier's disturbance gradient :math:`L_{g_d}h_1`; unused by this profile.

            Returns
            -------
            array, shape (3,)
                World-frame force d(t), N.
        """
        return self._sum(sin(self._phase(t)))

    def _phase(self, t):
        return jnp.asarray(self.omegas) * t + jnp.asarray(self.phases)

    def _sum(self, s):
        return self.amplitude * jnp.sum(jnp.asarray(self.weights) * s, axis=1)

    def loop_state(self, t, dt):
        r"""The modes' sine phasors at t and t - dt, their force, and the step's constants: ``((p, p_prev, force), (k, m, cos_full, sin_full))``.

        The simulator advances the modes by a recurrence instead of evaluating 48 sines at
        every RK4 stage, which made the wind most of a batched step's cost; it re-anchors
        them exactly at every logged sample (:meth:`WindModel.reanchor`), the constants
        being computed once. The phasors carry the modes' weights and the amplitude
        (``p = a w sin``; the recurrence is linear). A step is the three-term recurrence of
        the sine, :math:`s_{n+1} = 2\cos(\Omega\,dt)\, s_n - s_{n-1}`, and the half-step
        force :math:`\sum_k (s_n + s_{n+1}) / (2\cos(\Omega\,dt/2))` (the sum of two sines):
        per mode three arrays read (p, p_prev, k) where the rotation of (sin, cos) phasors
        read four and wrote two, a memory-bound kernel in a batch (the turbulence was a third
        of a batched step). Against the rotation, one process alternating, 1000 campaign
        flights x 2 s, 6 rounds, load 0.9-1.0: vmapped 408 -> 358 ns per drone-step,
        batch-last (chunks of 1000) 314 -> 250; the paper's 300 s flight 1.95 -> 1.80 us per
        step (7 rounds; no slower). Over a logging interval (10 steps of 1 ms) the forces
        agree with :meth:`force` to 6e-14 N for a 30 N turbulence at any correlation time
        from 0.3 to 600 s; the paper's trace moved by at most 5.7e-14 N in u. The force at a
        step's end is carried as the next step's force at its start (one sum per step fewer).

        Parameters
        ----------
        t : float
            Time t, s.
        dt : float
            The integrator's step, s.

        Returns
        -------
        tuple
            ``((p, p_prev, force), (k, m, cos_full, sin_full))``: the sine phasors at t and
            t - dt (3, M), N, and their force at t (3,), N (:meth:`anchored`); per mode
            :math:`k = 2\cos(\Omega\,dt)`, :math:`m = 1 / (2\cos(\Omega\,dt/2))` and the
            full step's cosine and sine (read only when re-anchoring), (3, M).
        """
        omegas = jnp.asarray(self.omegas)
        _, ch = sin_cos(0.5 * dt * omegas)
        sf, cf = sin_cos(dt * omegas)
        steps = (2.0 * cf, 0.5 / ch, cf, sf)
        return (self.anchored(t, steps), steps)

    def anchored(self, t, steps):
        """Return the loop's state at t from :meth:`loop_state`'s constants ``steps``: ``(p, p_prev, force)``.

        Parameters
        ----------
        t : float
            Time t, s.
        steps : tuple
            ``(k, m, cos_full, sin_full)`` of :meth:`loop_state`, each (3, M).

        Returns
        -------
        tuple
            The sine phasors at t and t - dt, each (3, M), N (``p_prev`` by rotating the
            phasors at t back by one step), and their sum over the modes, the force at t,
            (3,), N.
        """
        p, q = self.scaled_phasors(t)
        _, _, cf, sf = steps
        return p, p * cf - q * sf, jnp.sum(p, axis=1)

    def phasors(self, t):
        r"""Return ``(sin, cos)`` of the modes' phases at t, each (3, M).

        Parameters
        ----------
        t : float
            Time t, s.

        Returns
        -------
        tuple of array
            Sine and cosine of :math:`\Omega_{ik} t + \varphi_{ik}`.
        """
        return sin_cos(self._phase(t))

    def scaled_phasors(self, t):
        r"""Return ``(p, q) = a w (sin, cos)`` of the modes' phases at t, each (3, M), N: the loop's phasors.

        Parameters
        ----------
        t : float
            Time t, s.

        Returns
        -------
        tuple of array
            :math:`a w_k \sin(\Omega_{ik} t + \varphi_{ik})` and the same with the cosine, N;
            the force is the sum of the first over the modes.
        """
        s, c = self.phasors(t)
        scale = self.amplitude * jnp.asarray(self.weights)
        return scale * s, scale * c

    def stage_forces(self, state):
        """Return the forces at t, t + dt/2 and t + dt from :meth:`loop_state` ``state``, and the state at t + dt.

        Parameters
        ----------
        state : tuple
            The sine phasors at t and t - dt with the force at t, and the step's constants,
            as :meth:`loop_state` returns them.

        Returns
        -------
        forces : tuple of 3 arrays, shape (3,)
            Forces at RK4's stage times t, t + dt/2, t + dt, N.
        state : tuple
            The state at t + dt (the phasors at t + dt and t, with the force at t + dt).
        """
        (p, p_prev, d0), steps = state
        k, m = steps[0], steps[1]
        p2 = k * p - p_prev
        # sums over the modes, axis 1: (3, M) phasors, or (3, M, B) in a batch-last batch
        half = jnp.sum(m * (p + p2), axis=1)
        d1 = jnp.sum(p2, axis=1)
        return (d0, half, d1), ((p2, p, d1), steps)


@pytree_dataclass
class WorstCase:
    r"""The adversary: :math:`d_i = -a\,\mathrm{sign}(L_{g_d}h_{1,i})`, the d in the box of half-width a minimising :math:`\mathcal{L}h_1`.

    Attributes
    ----------
    amplitude : float
        a, the box's half-width, N (>= 0).

    Examples
    --------
    >>> WorstCase(amplitude=30.0).force(0.0, jnp.array([1.0, -2.0, 0.0])).tolist()
    [-30.0, 30.0, -0.0]
    """

    amplitude: float

    def __post_init__(self):
        if is_concrete(self.amplitude):
            object.__setattr__(self, "amplitude", nonnegative(f"{_KEY}.amplitude", self.amplitude))

    def force(self, t, lgd_h1=None):
        """Return the worst force for the barrier gradient ``lgd_h1`` (shape (3,)).

            Parameters
            ----------
            t : float or array
                Time t, s.
            lgd_h1 : array, shape (3,)
                The barrier's disturbance gradient :math:`L_{g_d}h_1` from the loop (required; the
                default None raises TypeError).

            Returns
            -------
            array, shape (3,)
                World-frame force d(t), N.
        """
        if lgd_h1 is None:
            raise TypeError("WorstCase.force needs lgd_h1, the barrier's L_gd h1 from the loop")
        return DisturbanceSet(self.amplitude).extreme_point(lgd_h1)


Profile = ConstantWind | Gust | SinusoidWind | Turbulence | WorstCase


@pytree_dataclass
class WindModel:
    r"""The applied wind: the sum of ``profiles``, clipped componentwise to D = {|d_i| <= bound}.

    Parameters
    ----------
    profiles : tuple
        Profiles (any of this module's classes); may be empty (no wind).
    bound : float
        d_max in N (>= 0): the applied force is clipped to D = {|d_i| <= bound}. The design's
        D (the robust term of the filter and the certificate) is the closed loop's own
        :class:`DisturbanceSet`; a scenario sets both from ``disturbance.bound``.

    Examples
    --------
    >>> w = WindModel(profiles=(ConstantWind((1, 0, 0), 20.0), ConstantWind((1, 0, 0), 20.0)), bound=30.0)
    >>> w.force(0.0, jnp.zeros(3)).tolist()
    [30.0, 0.0, 0.0]
    """

    profiles: tuple
    bound: float

    def __post_init__(self):
        profiles = tuple(self.profiles)
        for i, prof in enumerate(profiles):
            if not isinstance(prof, ConstantWind | Gust | SinusoidWind | Turbulence | WorstCase):
                raise ScenarioError(
                    f"{_KEY}[{i}]: expected a wind profile (constant, gust, sinusoid, "
                    f"turbulence, worst_case), got {type(prof).__name__}"
                )
        object.__setattr__(self, "profiles", profiles)
        if is_concrete(self.bound):
            object.__setattr__(self, "bound", nonnegative("disturbance.bound", self.bound))

    @classmethod
    def calm(cls, bound: float) -> WindModel:
        """No wind, with the assumed bound ``bound`` (N).

        Parameters
        ----------
        bound : float
            :math:`d_{max}`, N (>= 0).

        Returns
        -------
        WindModel
            A model with no profiles.
        """
        return cls(profiles=(), bound=bound)

    def force(self, t, lgd_h1):
        """Return the applied force at time t (s) given the loop's L_gd h1, shape (3,), in D.

            Parameters
            ----------
            t : float or array
                Time t, s.
            lgd_h1 : array, shape (3,)
                The barrier's disturbance gradient :math:`L_{g_d}h_1`, read only by a
                :class:`WorstCase` profile.

            Returns
            -------
            array, shape (3,)
                World-frame force d(t), N.
        """
        total = self._zero_force(t)
        for prof in self.profiles:
            total = total + prof.force(t, lgd_h1)
        return DisturbanceSet(self.bound).clip(total)

    def _zero_force(self, t):
        """Zero force, (3,), or (3, B) for a batch-last model (its bound of shape (B,), each leaf's batch axis last)."""
        return jnp.zeros((3,) + jnp.shape(self.bound)) + 0.0 * t

    def loop_state(self, t, dt):
        """Return the simulator's wind state at time t for steps of dt (a pytree; () for stateless profiles).

        Parameters
        ----------
        t : float
            Time t, s.
        dt : float
            The integrator's step, s.

        Returns
        -------
        tuple
            One entry per profile: :meth:`Turbulence.loop_state` or ().
        """
        return tuple(p.loop_state(t, dt) if isinstance(p, Turbulence) else () for p in self.profiles)

    def reanchor(self, t, state):
        """Return ``state`` (from :meth:`loop_state`) with the turbulence phasors recomputed exactly at t.

        Parameters
        ----------
        t : float
            Time t, s, of the logged sample.
        state : tuple
            The wind state from :meth:`loop_state` or :meth:`stage_forces`.

        Returns
        -------
        tuple
            The same structure, free of the recurrence's accumulated rounding.
        """
        return tuple((p.anchored(t, st[1]), st[1]) if isinstance(p, Turbulence) else st
                     for p, st in zip(self.profiles, state))

    def stage_forces(self, t, dt, lgd_h1, state):
        """Return the applied forces at t, t + dt/2 and t + dt (RK4's stage times), each (3,) in D, and the state at t + dt.

        Equal to ``force`` at those times up to rounding (the turbulence phasors are rotated,
        not re-evaluated; a test bounds the difference).

        Parameters
        ----------
        t : float
            Time t, s.
        dt : float
            The integrator's step, s.
        lgd_h1 : array, shape (3,)
            The barrier's disturbance gradient :math:`L_{g_d}h_1`, read by a :class:`WorstCase`.
        state : tuple
            The wind state at t (:meth:`loop_state`).

        Returns
        -------
        forces : tuple of 3 arrays, shape (3,)
            Clipped forces at the three stage times, N.
        state : tuple
            The wind state at t + dt.
        """
        totals = [self._zero_force(t) for _ in range(3)]
        new = []
        for prof, st in zip(self.profiles, state):
            if isinstance(prof, Turbulence):
                forces, st = prof.stage_forces(st)
            else:
                forces = tuple(prof.force(s, lgd_h1) for s in (t, t + 0.5 * dt, t + dt))
            totals = [a + b for a, b in zip(totals, forces)]
            new.append(st)
        D = DisturbanceSet(self.bound)
        return tuple(D.clip(a) for a in totals), tuple(new)

    @property
    def has_worst_case(self) -> bool:
        """True when a profile needs the loop's L_gd h1 (a :class:`WorstCase`)."""
        return any(isinstance(p, WorstCase) for p in self.profiles)
