r"""Monte-Carlo campaigns: many closed-loop flights under drawn winds and initial states.

A campaign flies N runs of one supervisor (the hybrid controller of Theorem 1, or a schedule)
on the 12-D model (eq. 12) with the CBF-QP of Section IV. Run ``i`` is drawn from its own seed
``SeedSequence([seed, i])``, so a run's wind and initial state do not depend on the chunking,
the executor, or on which chunks were already done when a campaign is resumed.

Runs are grouped into chunks of fixed size K; a chunk is one batch of the
simulation loop (flown batch-last: the state (12, K), see ``simulate_batch_reduced``) (:mod:`barrierplan.simulation.simulate`) *fused with the per-run reductions*
(one jitted XLA computation): the loop folds every logged sample into each run's reduction
state as it flies (:class:`RunReducer`) and holds no trace, so a chunk's memory does not grow
with the flights' length, and only a few numbers per run ever leave it: min h0 (and when),
min h1, the max deviation :math:`\|r - r_0\|_W`, samples inside each region, entries into each
proposition's regions, the clearance to obstacle regions, the filter-status counts, the
largest QP slack, controller faults, non-finite flags, the largest wind component, and the
observed-label word (the samples where the region set or the abstract state changes, enough
to re-check the mission exactly: labels only matter up to stuttering, Section II-D). A run
is determined by its stored draw, so the worst ones are re-flown for their full traces
(:func:`fly_traces` of :meth:`RunDraw.from_columns`).

Chunks run locally (one after the other in this process, or in a pool of worker processes,
one per core) or as tasks on a Dask cluster
(``dask.distributed``). Each finished chunk is written at once, atomically, as one file in
``DIR/runs.parquet/`` (a Parquet dataset; ``.npz`` files in ``DIR/runs.npz/`` when pyarrow is
missing), so an interrupted campaign loses at most the chunks in flight, and ``resume`` flies
only the chunks whose file is missing. Chunks are always padded to K runs, so every chunk is
the same XLA computation: the results are bit-for-bit the same locally and on Dask.

The winds all share one pytree structure, the sum of a turbulence, a gust, a sinusoid, a
constant wind and the worst-case adversary, with unused amplitudes 0 (see :class:`WindDraw`).
Drawn (``random``) winds keep :math:`\sum_k a_k \le d_{max}`, so every component of their sum
is inside :math:`D = \{|d_i| \le d_{max}\}` without the clip of
:class:`~barrierplan.systems.disturbances.WindModel`; ``worst_case`` runs fly the adversary
:math:`d_i = -d_{max}\,\mathrm{sign}(L_{g_d}h_{1,i})` (the vertex of D the robust barrier
condition guards against).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from barrierplan._jax import jax, jnp
from barrierplan.barriers.quadrotor import h0_value, h1_lie_derivatives
from barrierplan.barriers.reference import reference
from barrierplan.controllers.closed_loop import ClosedLoop
from barrierplan.controllers.safety_filter import FilterStatus
from barrierplan.errors import Error, ScenarioError
from barrierplan.simulation import simulate as _sim
from barrierplan.systems import disturbances as dist

#: Wind families a run can be drawn from.
FAMILIES = ("random", "worst_case")
#: ``--wind`` choices: one family, or both alternating by run index (even: random).
WIND_CHOICES = ("random", "worst-case", "both")
#: Filter statuses counted per run (FilterStatus values 0..3); anything else is ``status_other``.
N_STATUS = len(FilterStatus)


class CampaignError(Error, RuntimeError):
    """A campaign cannot run or resume as asked (the message names the fix)."""


# ----------------------------------------------------------------------------- regions


@dataclass(frozen=True)
class RegionTable:
    """Regions as padded half-space systems :math:`A r \\le b` (boxes also as lower/upper).

    Parameters
    ----------
    names : tuple of str
        Region names, R of them (at most 62: their membership is a bit mask).
    labels : tuple of tuple of str
        The propositions true inside each region.
    A : array (R, F, 3)
        Half-space normals (dimensionless, any scale), padded with rows ``0 r <= 1``.
    b : array (R, F)
        Half-space offsets (m times the normal's scale; m for unit normals), padded with ones.
    lower, upper : arrays (R, 3)
        The box of a box region, m (NaN for a polytope).
    is_box : array (R,) bool
        Whether each region is a box (clearance is then exact Euclidean distance).
    """

    names: tuple
    labels: tuple
    A: np.ndarray
    b: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    is_box: np.ndarray

    @classmethod
    def from_regions(cls, regions) -> RegionTable:
        """Build from objects with ``name``, ``kind`` ("box" / "polytope"), ``labels`` and the shape's fields.

        Parameters
        ----------
        regions : iterable
            The scenario's regions: a box has ``lower`` and ``upper`` (3,), m; a polytope has
            ``A`` (F, 3) and ``b`` (F,) with :math:`A r \\le b`, r in m. A missing ``kind`` means box.

        Returns
        -------
        RegionTable
            The regions in the given order, padded to the largest face count F.

        Raises
        ------
        ScenarioError
            More than 62 regions, or an unknown ``kind``.
        """
        regions = list(regions)
        if len(regions) > 62:
            raise ScenarioError(f"{len(regions)} regions: a campaign supports at most 62")
        rows = []
        for r in regions:
            match getattr(r, "kind", "box"):
                case "box":
                    lo, hi = np.asarray(r.lower, float), np.asarray(r.upper, float)
                    A = np.vstack([np.eye(3), -np.eye(3)])
                    b = np.concatenate([hi, -lo])
                    rows.append((A, b, lo, hi, True))
                case "polytope":
                    A, b = np.asarray(r.A, float), np.asarray(r.b, float)
                    rows.append((A, b, np.full(3, np.nan), np.full(3, np.nan), False))
                case other:
                    raise ScenarioError(f"region '{r.name}': unknown kind {other!r}")
        F = max([len(b) for _, b, *_ in rows], default=1)
        R = len(rows)
        A_all = np.zeros((R, F, 3))
        b_all = np.ones((R, F))
        for i, (A, b, *_rest) in enumerate(rows):
            A_all[i, : len(b)] = A
            b_all[i, : len(b)] = b
        return cls(
            names=tuple(r.name for r in regions),
            labels=tuple(tuple(r.labels) for r in regions),
            A=A_all, b=b_all,
            lower=np.array([x[2] for x in rows]).reshape(R, 3),
            upper=np.array([x[3] for x in rows]).reshape(R, 3),
            is_box=np.array([x[4] for x in rows], bool).reshape(R),
        )

    @property
    def propositions(self) -> tuple[str, ...]:
        """Every proposition some region carries, sorted."""
        return tuple(sorted({p for labs in self.labels for p in labs}))

    def prop_matrix(self) -> np.ndarray:
        """Which region carries which proposition.

        Returns
        -------
        numpy.ndarray of bool, shape (R, P)
            Entry (r, p) is True when region r carries proposition p (p in the order of
            :attr:`propositions`).
        """
        props = self.propositions
        return np.array([[p in labs for p in props] for labs in self.labels], bool).reshape(
            len(self.labels), len(props))

    def labels_of_bits(self, bits: int) -> frozenset[str]:
        """The label set :math:`h_\\mathcal{X}(x)` of a region-membership bit mask.

        Parameters
        ----------
        bits : int
            Bit i set when the position is inside region i (order of :attr:`names`).

        Returns
        -------
        frozenset of str
            The union of the labels of the regions whose bit is set (empty outside every region).
        """
        return frozenset(p for i, labs in enumerate(self.labels) if bits >> i & 1 for p in labs)


# ----------------------------------------------------------------------------- winds


def _unit(v) -> tuple[float, float, float]:
    v = np.asarray(v, float)
    n = float(np.linalg.norm(v))
    if not n > 0:
        raise ScenarioError(f"wind direction must be non-zero, got {v.tolist()}")
    return tuple(float(x) for x in v / n)


@dataclass(frozen=True)
class WindDraw:
    r"""One run's wind: turbulence + gust + sinusoid + constant + worst case (amplitudes in N, 0 = off).

    Every run of a campaign has this same structure, so the runs stack into one batch.
    ``peak`` (the sum of the amplitudes) bounds every component of the summed force.

    Attributes
    ----------
    turbulence_amplitude : float
        Bound on each component of the turbulence (a seeded sum of random-phase sinusoids), N.
    turbulence_correlation_time : float
        Its correlation time, s.
    turbulence_seed : int
        Seed of its noise.
    gust_amplitude : float
        Peak force of the gust, N.
    gust_start, gust_end : float
        When the gust starts and ends, s from the start of the flight.
    gust_rise : float
        Duration of its C² rise (and of its fall before ``gust_end``), s.
    gust_direction, sinusoid_direction, constant_direction : tuple of float
        Unit directions (3,) of the gust, the sinusoid and the constant wind.
    sinusoid_amplitude : float
        Amplitude of the sinusoidal wind, N.
    sinusoid_period : float
        Its period, s.
    sinusoid_phase : float
        Its phase, rad.
    constant_amplitude : float
        Magnitude of the constant wind, N.
    worst_case_amplitude : float
        Amplitude of the adversary :math:`-a\,\mathrm{sign}(L_{g_d}h_{1,i})`, N.
    """

    turbulence_amplitude: float = 0.0
    turbulence_correlation_time: float = 1.0
    turbulence_seed: int = 0
    gust_amplitude: float = 0.0
    gust_start: float = 0.0
    gust_end: float = 1.0
    gust_rise: float = 0.0
    gust_direction: tuple = (-1.0, 0.0, 0.0)
    sinusoid_amplitude: float = 0.0
    sinusoid_direction: tuple = (-1.0, 0.0, 0.0)
    sinusoid_period: float = 10.0
    sinusoid_phase: float = 0.0
    constant_amplitude: float = 0.0
    constant_direction: tuple = (-1.0, 0.0, 0.0)
    worst_case_amplitude: float = 0.0

    @property
    def peak(self) -> float:
        """Sum of the amplitudes, N: an upper bound on every |d_i| of the summed wind."""
        return (self.turbulence_amplitude + self.gust_amplitude + self.sinusoid_amplitude
                + self.constant_amplitude + self.worst_case_amplitude)

    def model(self, bound: float) -> dist.WindModel:
        """The wind as a :class:`~barrierplan.systems.disturbances.WindModel` with d_max = ``bound``.

        Parameters
        ----------
        bound : float
            :math:`d_{max}` of D, N: the model clips each component of the summed force to it.

        Returns
        -------
        WindModel
            The five profiles (inactive ones with amplitude 0), so every run has one structure.
        """
        return dist.WindModel(profiles=(
            dist.Turbulence(amplitude=self.turbulence_amplitude,
                            correlation_time=self.turbulence_correlation_time,
                            seed=int(self.turbulence_seed)),
            dist.Gust(start=self.gust_start, end=self.gust_end, direction=self.gust_direction,
                      amplitude=self.gust_amplitude, rise=self.gust_rise),
            dist.SinusoidWind(direction=self.sinusoid_direction, amplitude=self.sinusoid_amplitude,
                              period=self.sinusoid_period, phase=self.sinusoid_phase),
            dist.ConstantWind(direction=self.constant_direction, amplitude=self.constant_amplitude),
            dist.WorstCase(amplitude=self.worst_case_amplitude),
        ), bound=bound)

    def profiles(self) -> list[dict]:
        """The active profiles as scenario ``[[disturbance.wind]]`` tables (replayable by ``run``).

        Returns
        -------
        list of dict
            One table per profile with a positive amplitude (N; times in s, phase in rad).
        """
        out = []
        if self.turbulence_amplitude > 0:
            out.append({"kind": "turbulence", "amplitude": self.turbulence_amplitude,
                        "correlation_time": self.turbulence_correlation_time,
                        "seed": int(self.turbulence_seed)})
        if self.gust_amplitude > 0:
            out.append({"kind": "gust", "amplitude": self.gust_amplitude, "start": self.gust_start,
                        "end": self.gust_end, "rise": self.gust_rise,
                        "direction": list(self.gust_direction)})
        if self.sinusoid_amplitude > 0:
            out.append({"kind": "sinusoid", "amplitude": self.sinusoid_amplitude,
                        "direction": list(self.sinusoid_direction),
                        "period": self.sinusoid_period, "phase": self.sinusoid_phase})
        if self.constant_amplitude > 0:
            out.append({"kind": "constant", "amplitude": self.constant_amplitude,
                        "direction": list(self.constant_direction)})
        if self.worst_case_amplitude > 0:
            out.append({"kind": "worst_case", "amplitude": self.worst_case_amplitude})
        return out

    def to_row(self) -> dict:
        """Flat columns ``wind_<field>`` (directions as three columns).

        Returns
        -------
        dict
            ``wind_<field>`` to float (``wind_turbulence_seed`` an int), a direction as
            ``wind_<field>_x``, ``_y`` and ``_z``: one row of the run store.
        """
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, tuple):
                for k, x in zip("xyz", v):
                    out[f"wind_{f.name}_{k}"] = float(x)
            elif f.name == "turbulence_seed":
                out[f"wind_{f.name}"] = int(v)
            else:
                out[f"wind_{f.name}"] = float(v)
        return out

    @classmethod
    def from_row(cls, row: dict) -> WindDraw:
        """Inverse of :meth:`to_row`.

        Parameters
        ----------
        row : dict
            The ``wind_*`` columns of one run (other keys are ignored).

        Returns
        -------
        WindDraw
        """
        kw = {}
        for f in dataclasses.fields(cls):
            if f.name.endswith("direction"):
                kw[f.name] = tuple(float(row[f"wind_{f.name}_{k}"]) for k in "xyz")
            elif f.name == "turbulence_seed":
                kw[f.name] = int(row[f"wind_{f.name}"])
            else:
                kw[f.name] = float(row[f"wind_{f.name}"])
        return cls(**kw)


def _sphere(rng) -> tuple[float, float, float]:
    v = rng.normal(size=3)
    while not np.linalg.norm(v) > 1e-9:
        v = rng.normal(size=3)
    return _unit(v)


def draw_random_wind(rng: np.random.Generator, bound: float, duration: float) -> WindDraw:
    r"""Draw a wind inside D: a random share of ``bound`` split over the four profiles.

    The total :math:`\sum_k a_k = s\,d_{max}` with :math:`s \sim U(0.3, 1)` is split by a
    Dirichlet(0.5) draw (mostly one or two dominant profiles); directions are uniform on the
    sphere (vertical pushes included); the gust starts anywhere in the flight and lasts 2–40 s;
    sinusoid periods are 0.5–30 s; turbulence correlation times 0.2–5 s.

    Parameters
    ----------
    rng : numpy.random.Generator
        The run's own generator (drawn from ``SeedSequence([seed, i])``).
    bound : float
        :math:`d_{max}` of D, N.
    duration : float
        The flight's duration, s (the gust starts in [0, duration - 1]).

    Returns
    -------
    WindDraw
        A wind whose amplitudes sum to at most ``bound`` (worst case off).
    """
    total = bound * rng.uniform(0.3, 1.0)
    share = rng.dirichlet(np.full(4, 0.5)) * total
    # Rounding must never let the sum exceed the bound.
    share = np.minimum(share, np.maximum(bound - (share.sum() - share), 0.0))
    g_len = rng.uniform(2.0, 40.0)
    g_start = rng.uniform(0.0, max(duration - 1.0, 0.0))
    g_rise = rng.uniform(0.1, min(5.0, g_len / 2.0))  # > 0: a scenario file needs rise > 0
    return WindDraw(
        turbulence_amplitude=float(share[0]),
        turbulence_correlation_time=float(rng.uniform(0.2, 5.0)),
        turbulence_seed=int(rng.integers(0, 2**31 - 1)),
        gust_amplitude=float(share[1]),
        gust_start=float(g_start), gust_end=float(g_start + g_len), gust_rise=float(g_rise),
        gust_direction=_sphere(rng),
        sinusoid_amplitude=float(share[2]),
        sinusoid_direction=_sphere(rng),
        sinusoid_period=float(rng.uniform(0.5, 30.0)),
        sinusoid_phase=float(rng.uniform(0.0, 2.0 * math.pi)),
        constant_amplitude=float(share[3]),
        constant_direction=_sphere(rng),
    )


# ----------------------------------------------------------------------------- flights


@dataclass(frozen=True)
class CampaignSetup:
    """Everything the runs of a campaign share: the controller, the model and what to measure.

    Parameters
    ----------
    supervisor : AbstractSupervisor
        The hybrid controller (``controllers.hybrid.HybridSupervisor``) or a schedule.
    loop : ClosedLoop
        Plant, barrier, tracker, filter, D and timing (as flown by
        :func:`~barrierplan.simulation.simulate.simulate`); reductions are over the logged
        samples (every ``loop.timing.log_every`` integration steps). Random winds are drawn
        inside ``loop.disturbance``.
    duration : float
        Flight time, s.
    regions : RegionTable
        The scenario's regions (membership, labels, clearance).
    obstacles : tuple of bool
        Which regions count as obstacles (hits and clearance).
    use_barrier : bool
        False: the nominal tracker alone.
    max_events : int
        Capacity of the observed-label word per run (an overflow is flagged, never silent).
    """

    supervisor: object
    loop: ClosedLoop
    duration: float
    regions: RegionTable
    obstacles: tuple
    use_barrier: bool = True
    max_events: int = 4096

    def __post_init__(self):
        if len(self.obstacles) != len(self.regions.names):
            raise ScenarioError(
                f"CampaignSetup: obstacles has {len(self.obstacles)} flags for {len(self.regions.names)} regions")
        if not (isinstance(self.max_events, int) and self.max_events >= 2):
            raise ScenarioError(f"CampaignSetup: max_events must be an integer >= 2, got {self.max_events!r}")
        if not isinstance(self.loop, ClosedLoop):
            raise ScenarioError(f"CampaignSetup: loop must be a ClosedLoop, got {type(self.loop).__name__}")
        if not (float(self.loop.disturbance.bound) > 0 and math.isfinite(self.loop.disturbance.bound)):
            raise ScenarioError("CampaignSetup: the disturbance set's bound must be a positive number of N, "
                                f"got {self.loop.disturbance.bound!r}")
        self.loop.timing.samples(self.duration)

    @property
    def bound(self) -> float:
        """d_max of D, N (winds are drawn inside it)."""
        return float(self.loop.disturbance.bound)

    @property
    def samples_per_run(self) -> int:
        """Logged samples per run (t = 0, Δ, ..., duration with Δ = dt log_every)."""
        return self.loop.timing.samples(self.duration)

    @property
    def steps_per_run(self) -> int:
        """Closed-loop integration steps per run."""
        return self.samples_per_run * self.loop.timing.log_every

    def initial_leg(self):
        """The supervisor's leg at t = 0 from hover at its start (defines the initial barrier set).

        Returns
        -------
        Leg
            The supervisor's leg (reference segment and its barrier parameters) at t = 0, s.
        """
        return _initial_leg(self.supervisor)

    def barrier_values(self, x0) -> tuple[float, float]:
        """(h0, h1) at t = 0 in state x0 for the initial leg.

        Parameters
        ----------
        x0 : array_like, shape (12,)
            State: position (m), velocity (m/s), roll/pitch/yaw (rad), body rates (rad/s).

        Returns
        -------
        tuple of float
            h0 (eq. 13, m^2) and h1 (eq. 14); x0 is in the initial set when both are >= 0.
        """
        leg = self.initial_leg()
        h0, h1 = _initial_barriers(jnp.asarray(x0, float), reference(leg, 0.0), leg,
                                   self.loop.barrier, self.loop.plant)
        return float(h0), float(h1)

    def fingerprint(self) -> str:
        """A hash of every array and number of the flight (a resume must fly the same thing).

        Returns
        -------
        str
            16 hex digits of a SHA-256 over the supervisor, model, barrier, tracker, input
            bounds, D, timing, filter gains, regions and options.
        """
        h = hashlib.sha256()
        loop = self.loop
        leaves = jax.tree_util.tree_leaves((self.supervisor, loop.plant, loop.barrier, loop.tracker,
                                            loop.filter.input_bounds, loop.disturbance))
        for leaf in leaves:
            a = np.ascontiguousarray(np.asarray(leaf))
            h.update(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
        for v in (self.duration, loop.timing, loop.filter.lambda_f, loop.filter.margin,
                  self.use_barrier, self.max_events, self.obstacles,
                  self.regions.names, self.regions.labels):
            h.update(repr(v).encode())
        for a in (self.regions.A, self.regions.b):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]

    def host(self) -> CampaignSetup:
        """A copy whose arrays are NumPy (cheap to pickle to Dask workers).

        Returns
        -------
        CampaignSetup
            The same flight, with the supervisor's arrays converted to NumPy.
        """
        to_np = lambda t: jax.tree_util.tree_map(np.asarray, t)  # noqa: E731
        return dataclasses.replace(self, supervisor=to_np(self.supervisor))


@dataclass(frozen=True)
class RunDraw:
    """One drawn run: its index, family, initial state (12,) and wind.

    Attributes
    ----------
    index : int
        Run index i (its seed is ``SeedSequence([seed, i])``).
    family : {"random", "worst_case"}
        The wind family it was drawn from.
    x0 : tuple of float
        Initial state (12,): position (m), velocity (m/s), roll/pitch/yaw (rad), rates (rad/s).
    wind : WindDraw
        Its wind.
    """

    index: int
    family: str
    x0: tuple
    wind: WindDraw

    @classmethod
    def from_columns(cls, columns: dict, i: int) -> RunDraw:
        """The draw of row ``i`` of a campaign's columns (to re-fly that run exactly).

        Parameters
        ----------
        columns : dict
            Columns as :func:`fly_chunk` or :meth:`RunStore.read` give them.
        i : int
            Row index (not the run index).

        Returns
        -------
        RunDraw
        """
        return cls(index=int(columns["run"][i]), family=str(columns["family"][i]),
                   x0=tuple(float(columns[f"x0_{j}"][i]) for j in range(12)),
                   wind=WindDraw.from_row({k: columns[k][i] for k in columns if k.startswith("wind_")}))


@dataclass(frozen=True)
class DrawPlan:
    r"""How runs are drawn, and how they are grouped into chunks.

    Parameters
    ----------
    runs : int
        N.
    seed : int
        Run i is drawn from ``SeedSequence([seed, i])``.
    wind : str
        ``random``, ``worst-case`` or ``both`` (even runs random, odd runs worst case).
    chunk : int
        Runs per batch (K); the last chunk is padded. A campaign of fewer runs uses
        K = runs (a batch is never padded beyond the campaign).
    position_radius : float
        Initial position offsets are uniform in the ball of this radius times ε around the
        initial leg's centre, m/m.
    tilt : float
        Initial roll, pitch and yaw uniform in ±tilt, rad. Velocity and rates are 0 (hover).
        A draw outside :math:`\{h_0 \ge 0, h_1 \ge 0\}` (the initial set of the second-order
        barrier) is drawn again.
    """

    runs: int
    seed: int = 0
    wind: str = "both"
    chunk: int = 64
    position_radius: float = 0.5
    tilt: float = 0.05

    def __post_init__(self):
        for key in ("runs", "chunk"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise CampaignError(f"--{key} must be a positive integer, got {v!r}")
        object.__setattr__(self, "chunk", min(self.chunk, self.runs))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise CampaignError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.wind not in WIND_CHOICES:
            raise CampaignError(f"--wind must be one of {', '.join(WIND_CHOICES)}, got {self.wind!r}")
        if not (0.0 <= self.position_radius < 1.0):
            raise CampaignError(f"position_radius must be in [0, 1) (a fraction of epsilon), got {self.position_radius}")
        if not (0.0 <= self.tilt < 0.5):
            raise CampaignError(f"tilt must be in [0, 0.5) rad, got {self.tilt}")

    @property
    def n_chunks(self) -> int:
        """Number of chunks, ceil(runs / chunk)."""
        return -(-self.runs // self.chunk)

    def chunk_runs(self, k: int) -> range:
        """The run indices of chunk ``k``.

        Parameters
        ----------
        k : int
            Chunk index, 0 to ``n_chunks - 1``.

        Returns
        -------
        range
            Runs ``k * chunk`` up to (not including) ``min((k + 1) * chunk, runs)``.
        """
        return range(k * self.chunk, min((k + 1) * self.chunk, self.runs))

    def family(self, i: int) -> str:
        """The wind family of run ``i``.

        Parameters
        ----------
        i : int
            Run index.

        Returns
        -------
        str
            ``random`` or ``worst_case`` (with ``both``: even runs random, odd ones worst case).
        """
        match self.wind:
            case "random":
                return "random"
            case "worst-case":
                return "worst_case"
            case "both":
                return "random" if i % 2 == 0 else "worst_case"
            case _:
                raise CampaignError(f"unknown wind choice {self.wind!r}")


@jax.jit
def _initial_leg(supervisor):
    """The leg of :meth:`CampaignSetup.initial_leg`, jitted once per process.

    Called eagerly, the supervisor's ``lax.cond`` traced and compiled its branches anew on
    every call and kept each compilation: every chunk a worker drew grew it by ~3.5 MB
    (10,000 runs on 2 workers: 0.5 GB each).
    """
    carry = supervisor.init()
    t = jnp.asarray(0.0)
    _, leg, _ = supervisor.step(carry, t, jnp.zeros(12))
    # The supervisor labels x(t); at t = 0 from hover at r0 (the state the run starts near).
    x = jnp.zeros(12).at[:3].set(reference(leg, t))
    _, leg, _ = supervisor.step(carry, t, x)
    return leg


@jax.jit
def _initial_barriers(x, r0, leg, barrier, quad):
    """(h0, h1) at t = 0 (eqs. 13, 14), jitted: draws check every candidate initial state."""
    return (h0_value(x[0:3], x[6:9], r0, barrier),
            h1_lie_derivatives(jnp.asarray(0.0), x, barrier, leg, quad).h)


def draw_run(spec: DrawPlan, flight: CampaignSetup, i: int, *, _leg=None) -> RunDraw:
    """Draw run ``i`` (its own seed; independent of every other run).

    Parameters
    ----------
    spec : DrawPlan
        Seed, wind choice and initial-state spread.
    flight : CampaignSetup
        The flight (its initial leg, epsilon of the barrier, m, and d_max, N).
    i : int
        Run index.
    _leg : Leg, optional
        The initial leg, when the caller already computed it (private: saves a supervisor step).

    Returns
    -------
    RunDraw
        An initial state with h0 >= 0 and h1 >= 0 and a wind of ``spec.family(i)``.

    Raises
    ------
    CampaignError
        No initial state inside the initial set was found in 1000 draws.
    """
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, i]))
    family = spec.family(i)
    leg = flight.initial_leg() if _leg is None else _leg
    r0 = np.asarray(reference(leg, 0.0))
    eps = float(flight.loop.barrier.epsilon)
    for _ in range(1000):
        v = rng.normal(size=3)
        v = v / max(np.linalg.norm(v), 1e-12) * spec.position_radius * eps * rng.uniform() ** (1 / 3)
        x0 = np.zeros(12)
        x0[:3] = r0 + v
        x0[6:9] = rng.uniform(-spec.tilt, spec.tilt, 3)
        h0, h1 = (float(v) for v in _initial_barriers(jnp.asarray(x0), jnp.asarray(r0), leg,
                                                       flight.loop.barrier, flight.loop.plant))
        if h0 >= 0.0 and h1 >= 0.0:
            break
    else:
        raise CampaignError(
            "could not draw an initial state with h0 >= 0 and h1 >= 0 in 1000 tries; "
            "lower position_radius or tilt")
    match family:
        case "random":
            wind = draw_random_wind(rng, flight.bound, flight.duration)
        case "worst_case":
            wind = WindDraw(worst_case_amplitude=float(flight.bound))
        case _:
            raise CampaignError(f"unknown family {family!r}")
    return RunDraw(index=i, family=family, x0=tuple(float(v) for v in x0), wind=wind)


def draw_runs(spec: DrawPlan, flight: CampaignSetup, indices: Sequence[int]) -> list[RunDraw]:
    """Draw several runs (see :func:`draw_run`).

    Parameters
    ----------
    spec : DrawPlan
        Seed, wind choice and initial-state spread.
    flight : CampaignSetup
        The flight.
    indices : sequence of int
        Run indices to draw.

    Returns
    -------
    list of RunDraw
        One draw per index, in order; each the same as :func:`draw_run` alone would give.
    """
    leg = flight.initial_leg()
    return [draw_run(spec, flight, int(i), _leg=leg) for i in indices]


# ----------------------------------------------------------------------------- reductions


def _membership(A, b, pos):
    """(R,) bool: ``pos`` (3,) is inside each region, A r <= b row-wise (boxes closed, as pipeline's checks)."""
    return jnp.all(A @ pos <= b, axis=1)


def _clearance(A, b, lo, hi, is_box, pos):
    """(R,) distance from ``pos`` to each region, m (0 inside).

    Euclidean to a box; for a polytope the largest half-space distance, a lower bound on the
    true distance.
    """
    gap = jnp.maximum(jnp.maximum(lo - pos, pos - hi), 0.0)
    d_box = jnp.sqrt(jnp.sum(gap * gap, axis=1))
    an = jnp.maximum(jnp.linalg.norm(A, axis=2), 1e-300)
    d_poly = jnp.maximum(jnp.max((A @ pos - b) / an, axis=1), 0.0)
    return jnp.where(is_box, d_box, d_poly)


#: The logged fields whose finiteness ``all_finite`` reports.
_FINITE_FIELDS = ("position", "velocity", "euler", "omega", "h0", "h1", "u", "u_nominal",
                  "disturbance", "slack")


@dataclass(frozen=True, eq=False)
class RunReducer:
    r"""A run's reductions, folded in one logged sample at a time as the loop flies.

    The loop of :func:`~barrierplan.simulation.simulate.simulate_batch_reduced` carries the
    state :meth:`init` makes, folds every logged record into it with :meth:`update` and
    returns :meth:`finish` of it, so a flight's memory does not grow with its length. The
    arrays are baked into the compiled loop as constants (:meth:`key` names them).

    Parameters
    ----------
    A : array (R, F, 3)
        The regions' half-space normals (:class:`RegionTable`).
    b : array (R, F)
        Their offsets, m.
    lower, upper : arrays (R, 3)
        Box bounds, m (0 for a polytope: unused there).
    is_box : array (R,) bool
        Whether each region is a box.
    props : array (R, P) bool
        Region r carries proposition p.
    obstacles : array (R,) bool
        Which regions are obstacles (hits and clearance).
    weights : array (3,)
        The barrier's norm weights W of :math:`\|r - r_0\|_W`.
    max_events : int
        Capacity of the observed-label word.
    """

    A: np.ndarray
    b: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    is_box: np.ndarray
    props: np.ndarray
    obstacles: np.ndarray
    weights: np.ndarray
    max_events: int

    @classmethod
    def of(cls, flight: CampaignSetup) -> RunReducer:
        """The reducer of a campaign flight (its regions, obstacles, W and ``max_events``).

        Parameters
        ----------
        flight : CampaignSetup

        Returns
        -------
        RunReducer
        """
        reg = flight.regions
        R, P = len(reg.names), len(reg.propositions)
        return cls(A=np.asarray(reg.A, float), b=np.asarray(reg.b, float),
                   lower=np.nan_to_num(reg.lower, nan=0.0), upper=np.nan_to_num(reg.upper, nan=0.0),
                   is_box=np.asarray(reg.is_box, bool), props=reg.prop_matrix().reshape(R, P),
                   obstacles=np.asarray(flight.obstacles, bool).reshape(R),
                   weights=np.asarray(flight.loop.barrier.norm_weights, float).reshape(3),
                   max_events=int(flight.max_events))

    def key(self) -> tuple:
        """A hashable value of every array and number (the compilation cache's key).

        Returns
        -------
        tuple
        """
        arrays = (self.A, self.b, self.lower, self.upper, self.is_box, self.props,
                  self.obstacles, self.weights)
        return (self.max_events,) + tuple((a.shape, str(a.dtype), a.tobytes()) for a in arrays)

    def init(self) -> dict:
        """The state before the first sample (a dict of JAX arrays, one run's).

        Returns
        -------
        dict
        """
        R, P = self.props.shape
        E = self.max_events
        i64, f64 = jnp.int64, jnp.float64
        return dict(
            k=jnp.asarray(0, i64), min_h0=jnp.asarray(jnp.inf, f64), t_min_h0=jnp.asarray(jnp.nan, f64),
            min_h1=jnp.asarray(jnp.inf, f64), final_h0=jnp.asarray(jnp.nan, f64),
            max_deviation=jnp.asarray(-jnp.inf, f64), region_samples=jnp.zeros(R, i64),
            obstacle_samples=jnp.asarray(0, i64), entries=jnp.zeros(P, i64),
            in_prop=jnp.zeros(P, bool), clearance=jnp.asarray(jnp.inf, f64),
            status_counts=jnp.zeros(N_STATUS, i64), max_slack=jnp.asarray(-jnp.inf, f64),
            faults=jnp.asarray(0, i64), all_finite=jnp.asarray(True),
            max_disturbance=jnp.asarray(-jnp.inf, f64), active=jnp.asarray(0, i64),
            bits=jnp.asarray(-1, i64), mode=jnp.asarray(-1, jnp.int32), n_events=jnp.asarray(0, i64),
            ev_sample=jnp.full(E, -1, i64), ev_bits=jnp.full(E, -1, i64), ev_mode=jnp.full(E, -1, jnp.int32),
        )

    def update(self, acc: dict, rec: dict) -> dict:
        """Fold one logged sample ``rec`` (the Trace fields of one run at one time) into ``acc``.

        Parameters
        ----------
        acc : dict
            The state so far (:meth:`init`).
        rec : dict
            One logged record: ``t`` (s), ``position`` (3,) m, ``reference`` (3,) m, ``h0``,
            ``h1``, ``u``, ``u_nominal``, ``disturbance`` (3,) N, ``abstract_state``,
            ``filter_status``, ``slack``, and the other state fields.

        Returns
        -------
        dict
            The new state.
        """
        A, b = jnp.asarray(self.A), jnp.asarray(self.b)
        R = self.props.shape[0]
        k, pos, h0 = acc["k"], rec["position"], rec["h0"]
        first = k == 0
        # first minimum, as argmin (a NaN is the minimum, as in NumPy)
        lower = first | (h0 < acc["min_h0"]) | (jnp.isnan(h0) & ~jnp.isnan(acc["min_h0"]))
        e = pos - rec["reference"]
        dev = jnp.sqrt(jnp.sum(jnp.asarray(self.weights) * e * e))
        inside = _membership(A, b, pos)  # (R,)
        bits = jnp.sum(jnp.where(inside, jnp.left_shift(jnp.int64(1), jnp.arange(R, dtype=jnp.int64)), 0))
        in_prop = jnp.any(inside[:, None] & jnp.asarray(self.props), axis=0)  # (P,)
        obst = jnp.asarray(self.obstacles)
        d = _clearance(A, b, jnp.asarray(self.lower), jnp.asarray(self.upper), jnp.asarray(self.is_box), pos)
        status, mode = rec["filter_status"], rec["abstract_state"]
        finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(rec[f])) for f in _FINITE_FIELDS]))
        # Observed-label word: the samples where (region set, abstract state) changes.
        changed = first | (bits != acc["bits"]) | (mode != acc["mode"])
        slot = jnp.where(changed, acc["n_events"], self.max_events)  # out of range: dropped
        u_changed = jnp.max(jnp.abs(rec["u"] - rec["u_nominal"])) > 1e-9
        return dict(
            k=k + 1, min_h0=jnp.where(lower, h0, acc["min_h0"]),
            t_min_h0=jnp.where(lower, rec["t"], acc["t_min_h0"]),
            min_h1=jnp.minimum(acc["min_h1"], rec["h1"]), final_h0=h0,
            max_deviation=jnp.maximum(acc["max_deviation"], dev),
            region_samples=acc["region_samples"] + inside,
            obstacle_samples=acc["obstacle_samples"] + jnp.sum(inside & obst),
            entries=acc["entries"] + (in_prop & ~acc["in_prop"]), in_prop=in_prop,
            clearance=jnp.minimum(acc["clearance"], jnp.min(jnp.where(obst, d, jnp.inf), initial=jnp.inf)),
            status_counts=acc["status_counts"] + (status == jnp.arange(N_STATUS)),
            max_slack=jnp.maximum(acc["max_slack"], rec["slack"]),
            faults=acc["faults"] + (mode < 0), all_finite=acc["all_finite"] & finite,
            max_disturbance=jnp.maximum(acc["max_disturbance"], jnp.max(jnp.abs(rec["disturbance"]))),
            active=acc["active"] + u_changed, bits=bits, mode=mode.astype(jnp.int32),
            n_events=acc["n_events"] + changed,
            ev_sample=acc["ev_sample"].at[slot].set(k, mode="drop"),
            ev_bits=acc["ev_bits"].at[slot].set(bits, mode="drop"),
            ev_mode=acc["ev_mode"].at[slot].set(mode, mode="drop"),
        )

    def finish(self, acc: dict) -> dict:
        """The run's columns from its final state (see :func:`fly_chunk`).

        Parameters
        ----------
        acc : dict
            The state after the last sample.

        Returns
        -------
        dict
            ``samples``, ``min_h0`` (m²) and ``t_min_h0`` (s), ``min_h1``, ``final_h0``,
            ``max_deviation`` (m), ``region_samples`` (R,), ``obstacle_samples``, ``entries``
            (P,), ``clearance`` (m), ``status_counts`` (4,), ``status_other``, ``max_slack``,
            ``faults``, ``all_finite``, ``max_disturbance`` (N), ``barrier_active_fraction``,
            ``n_events`` and the word ``ev_sample``, ``ev_bits``, ``ev_mode`` (max_events,).
        """
        n = acc["k"]
        out = {k: acc[k] for k in ("min_h0", "t_min_h0", "min_h1", "final_h0", "max_deviation",
                                   "region_samples", "obstacle_samples", "entries", "clearance",
                                   "status_counts", "max_slack", "faults", "all_finite",
                                   "max_disturbance", "n_events", "ev_sample", "ev_bits", "ev_mode")}
        out.update(samples=n, status_other=n - jnp.sum(acc["status_counts"]),
                   barrier_active_fraction=acc["active"] / n)
        return out


def fly_chunk(flight: CampaignSetup, runs: Sequence[RunDraw], pad_to: int | None = None) -> dict:
    """Fly runs as one batch and return their reductions as columns (NumPy arrays).

    The reductions are folded into the flight loop as it flies (:class:`RunReducer`): no
    per-sample trace is held, so memory does not grow with the duration. ``pad_to`` pads the
    batch with copies of the last run (dropped from the result) so that every chunk of a
    campaign is the same compiled computation.

    Parameters
    ----------
    flight : CampaignSetup
    runs : sequence of RunDraw
    pad_to : int, optional
        Runs in the flown batch.

    Returns
    -------
    dict of numpy.ndarray
        One row per run: ``run``, ``family``, ``x0_0`` .. ``x0_11``, the ``wind_*`` columns,
        ``wind_peak`` (N) and the reductions of :meth:`RunReducer.finish`.
    """
    runs = list(runs)
    if not runs:
        raise CampaignError("fly_chunk: no runs")
    size = min(max(len(runs), pad_to or 0), SUB_BATCH)
    parts = []
    for start in range(0, len(runs), size):
        part = runs[start:start + size]
        x0, winds = _batch(flight, part, size)
        out = _sim.simulate_batch_reduced(flight.loop, flight.supervisor, winds, x0, float(flight.duration),
                                          RunReducer.of(flight), use_barrier=bool(flight.use_barrier))
        parts.append(_trim_events({k: v[: len(part)] for k, v in out.items()}))
    out = _concatenate(parts)
    cols: dict = {
        "run": np.array([r.index for r in runs], np.int64),
        "family": np.array([r.family for r in runs]),
    }
    x0a = np.array([r.x0 for r in runs], float)
    for j in range(12):
        cols[f"x0_{j}"] = x0a[:, j]
    rows = [r.wind.to_row() for r in runs]
    for k in rows[0]:
        cols[k] = np.array([row[k] for row in rows])
    cols["wind_peak"] = np.array([r.wind.peak for r in runs], float)
    cols.update(out)
    return cols


#: Runs per call of the compiled loop inside a chunk (the batch-last loop's chunk of runs). The
#: loop returns each run's label-event columns at their full capacity (``max_events`` slots,
#: 98 kB a run); cutting them after every call to the longest word flown keeps a chunk's
#: memory from growing with ``--chunk`` (1,024 runs held 84 MB per copy of those columns).
SUB_BATCH = _sim.BATCH_LAST_CHUNK

#: The label-event columns: one slot per change of (label set, mode), -1 beyond ``n_events``.
EVENT_COLUMNS = ("ev_sample", "ev_bits", "ev_mode")


def _trim_events(cols: dict) -> dict:
    """``cols`` with the event columns cut to the longest word among its runs (at least 1 slot).

    A run whose word overflowed keeps the full capacity, so ``n_events > width`` still tells
    an overflow (the evidence reads it that way).
    """
    width = max(1, min(int(np.max(cols["n_events"])), cols["ev_sample"].shape[1]))
    return {k: (v[:, :width] if k in EVENT_COLUMNS else v) for k, v in cols.items()}


def _concatenate(parts: list) -> dict:
    """The rows of column dicts one after the other; event columns padded with -1 to the widest."""
    if len(parts) == 1:
        return parts[0]
    width = max((p[k].shape[1] for p in parts for k in EVENT_COLUMNS if k in p), default=0)

    def widen(k, v):
        if k not in EVENT_COLUMNS or v.shape[1] == width:
            return v
        return np.concatenate([v, np.full((len(v), width - v.shape[1]), -1, v.dtype)], axis=1)

    return {k: np.concatenate([widen(k, p[k]) for p in parts]) for k in parts[0]}


def _batch(flight: CampaignSetup, runs: list, pad_to: int | None):
    """Initial states (B, 12) and the stacked winds of ``runs``, padded to ``pad_to`` with the last run."""
    B = max(len(runs), pad_to or 0)
    padded = runs + [runs[-1]] * (B - len(runs))
    x0 = jnp.asarray(np.array([r.x0 for r in padded], float))
    return x0, _sim.stack([r.wind.model(flight.bound) for r in padded])


def fly_traces(flight: CampaignSetup, runs: Sequence[RunDraw]):
    """Re-fly runs from their draws for their full traces (the worst runs of a campaign).

    A run is determined by its draw alone, so this is the same flight :func:`fly_chunk`
    reduced: its trace gives the same min h0 and the same word.

    Parameters
    ----------
    flight : CampaignSetup
    runs : sequence of RunDraw
        E.g. :meth:`RunDraw.from_columns` of the worst rows.

    Returns
    -------
    Trace
        Arrays (B, N, ...), one row per run.
    """
    runs = list(runs)
    if not runs:
        raise CampaignError("fly_traces: no runs")
    x0, winds = _batch(flight, runs, None)
    return _sim.simulate_batch(flight.loop, flight.supervisor, winds, x0, float(flight.duration),
                               use_barrier=bool(flight.use_barrier))


# ----------------------------------------------------------------------------- storage


def _has_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


class RunStore:
    """Finished chunks under ``DIR``: ``runs.parquet/chunk-NNNNN.parquet`` or ``runs.npz/chunk-NNNNN.npz``.

    Files are written to a temporary name and renamed, so a file that exists is complete.

    Parameters
    ----------
    out : str or os.PathLike
        The campaign folder DIR.
    fmt : {"parquet", "npz"}, optional
        Storage format; default: the one already in DIR, else parquet when pyarrow is installed.

    Raises
    ------
    CampaignError
        An unknown format, or parquet without pyarrow.
    """

    def __init__(self, out: str | os.PathLike, fmt: str | None = None):
        self.out = Path(out)
        if fmt is None:
            existing = [f for f in ("parquet", "npz") if (self.out / f"runs.{f}").is_dir()]
            fmt = existing[0] if existing else ("parquet" if _has_pyarrow() else "npz")
        if fmt not in ("parquet", "npz"):
            raise CampaignError(f"unknown run store format {fmt!r}; use parquet or npz")
        if fmt == "parquet" and not _has_pyarrow():
            raise CampaignError(f"{self.out}/runs.parquet needs pyarrow: pip install \"barrierplan[campaign]\"")
        self.fmt = fmt
        self.dir = self.out / f"runs.{fmt}"

    def path(self, k: int) -> Path:
        """The file of chunk ``k``.

        Parameters
        ----------
        k : int
            Chunk index.

        Returns
        -------
        pathlib.Path
            ``DIR/runs.<fmt>/chunk-NNNNN.<fmt>`` (it may not exist yet).
        """
        return self.dir / f"chunk-{k:05d}.{self.fmt}"

    def done(self) -> set[int]:
        """The chunks whose file exists (complete, since files are renamed into place).

        Returns
        -------
        set of int
            Chunk indices; empty when DIR has no store yet.
        """
        if not self.dir.is_dir():
            return set()
        out = set()
        for p in self.dir.glob(f"chunk-*.{self.fmt}"):
            try:
                out.add(int(p.stem.split("-")[1]))
            except (IndexError, ValueError):
                continue
        return out

    def write(self, k: int, cols: dict) -> Path:
        """Write chunk ``k`` atomically (temporary file, then rename).

        Parameters
        ----------
        k : int
            Chunk index.
        cols : dict
            Its columns as :func:`fly_chunk` returns them (1-D or fixed-width 2-D arrays).

        Returns
        -------
        pathlib.Path
            The file written.
        """
        self.dir.mkdir(parents=True, exist_ok=True)
        final = self.path(k)
        tmp = final.with_name(final.name + ".tmp")
        if self.fmt == "parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            arrays = {}
            for name, v in cols.items():
                v = np.asarray(v)
                if v.ndim == 1:
                    arrays[name] = pa.array(v.tolist() if v.dtype.kind == "U" else v)
                else:
                    width = int(np.prod(v.shape[1:]))
                    flat = pa.array(v.reshape(-1))
                    arrays[name] = pa.FixedSizeListArray.from_arrays(flat, width)
            pq.write_table(pa.table(arrays), tmp)
        else:
            with open(tmp, "wb") as fh:
                np.savez(fh, **{k2: np.asarray(v) for k2, v in cols.items()})
        os.replace(tmp, final)
        return final

    def read(self) -> dict:
        """Every finished run's columns, sorted by run index.

        Returns
        -------
        dict
            Column name to array with one row per finished run (empty when no chunk is done).
        """
        parts = []
        for k in sorted(self.done()):
            p = self.path(k)
            if self.fmt == "parquet":
                import pyarrow.parquet as pq

                t = pq.read_table(p)
                cols = {}
                for name in t.column_names:
                    col = t.column(name).combine_chunks()
                    if hasattr(col.type, "list_size"):
                        flat = col.flatten().to_numpy(zero_copy_only=False)
                        cols[name] = flat.reshape(len(col), col.type.list_size)
                    else:
                        cols[name] = col.to_numpy(zero_copy_only=False)
                parts.append(cols)
            else:
                with np.load(p) as data:
                    parts.append({k2: data[k2] for k2 in data.files})
        if not parts:
            return {}
        cols = _concatenate(parts)
        if cols["family"].dtype == object:
            cols["family"] = cols["family"].astype(str)
        order = np.argsort(cols["run"], kind="stable")
        return {k: v[order] for k, v in cols.items()}


# ----------------------------------------------------------------------------- execution


@dataclass(frozen=True)
class ChunksResult:
    """What :func:`run_campaign` did: the columns of every finished run and the timings.

    Attributes
    ----------
    columns : dict
        Every finished run's columns (:meth:`RunStore.read`), including resumed chunks.
    chunks_flown : int
        Chunks flown in this call.
    chunks_resumed : int
        Chunks kept from an earlier run of the campaign.
    wall_s : float
        Wall-clock time of the call, s.
    fly_s : float
        Sum of the chunks' flight times (draw + fly), s; exceeds ``wall_s`` with parallel workers.
    executor : str
        ``local`` or ``dask``.
    complete : bool
        Every chunk of the campaign is finished (False after a stop or a time limit).
    finished_at : tuple of (float, int)
        Per chunk flown, in finishing order: (seconds since the call started, runs in the chunk).
    chunk_times : tuple of (int, int, float)
        Per chunk flown, in the same order: (worker process id, runs, its flight time in s).
    """

    columns: dict
    chunks_flown: int
    chunks_resumed: int
    wall_s: float
    fly_s: float
    executor: str
    complete: bool
    finished_at: tuple = ()
    chunk_times: tuple = ()

    @property
    def steady_runs_per_s(self) -> float | None:
        """Steady-state runs per second of the whole executor, without compilation.

        Each process compiles the batch on its first chunk. The rate is measured over one wall
        interval: from the moment the last process finished its first chunk to the end, the
        runs of the chunks finished in it over its length (not a sum of per-process rates,
        which would hide the processes slowing each other). None when no chunk finished
        after every process had compiled.
        """
        if not self.chunk_times or len(self.chunk_times) != len(self.finished_at):
            return None
        first: dict = {}
        for (pid, _, _), (stamp, _) in zip(self.chunk_times, self.finished_at, strict=True):
            first.setdefault(pid, stamp)
        start = max(first.values())
        after = [(stamp, runs) for stamp, runs in self.finished_at if stamp > start]
        if not after:
            return None
        end = max(stamp for stamp, _ in after)
        return float(sum(runs for _, runs in after) / (end - start)) if end > start else None


def _chunk_task(flight: CampaignSetup, spec: DrawPlan, k: int) -> tuple[int, dict, float, int]:
    t0 = time.perf_counter()
    runs = draw_runs(spec, flight, spec.chunk_runs(k))
    cols = fly_chunk(flight, runs, pad_to=spec.chunk)
    return k, cols, time.perf_counter() - t0, os.getpid()


def _manifest(flight: CampaignSetup, spec: DrawPlan) -> dict:
    return {"flight": flight.fingerprint(), "runs": spec.runs, "seed": spec.seed, "wind": spec.wind,
            "chunk": spec.chunk, "position_radius": spec.position_radius, "tilt": spec.tilt}


@dataclass(frozen=True)
class Execution:
    """Where and how a campaign's chunks are flown (not what is flown: that is the manifest).

    Attributes
    ----------
    executor : {"local", "dask"}
        ``local`` flies chunks in this machine's processes (``workers`` of them); ``dask`` submits one task
        per chunk to ``client``, or to ``dask.distributed.Client(scheduler)``, or (neither
        given) to a LocalCluster with one single-threaded worker process per core.
    scheduler : str, optional
        ``dask`` only: the scheduler's address (e.g. ``tcp://host:8786``).
    client : dask.distributed.Client, optional
        ``dask`` only: an existing client to submit to (wins over ``scheduler``).
    resume : bool
        Keep the finished chunks of an earlier, interrupted run of the same campaign (the
        manifest must match) and fly only the missing ones. Without it, a folder holding
        finished chunks is an error (never silently overwritten).
    progress : callable(done_runs, total_runs), optional
        Called after each finished chunk with the runs finished so far and the total.
    stop_after : int, optional
        Stop after this many chunks were flown in this call (simulates an interruption).
    fmt : {"parquet", "npz"}, optional
        The store's format (default: the folder's, else parquet when pyarrow is installed).
    connect_timeout : float
        Seconds to wait for the Dask scheduler at ``scheduler``.
    time_limit : float, optional
        Launch no new chunk after this many seconds (local), or cancel the chunks not yet
        finished (Dask): an honest partial campaign that ``resume`` continues.

    workers : int
        ``local`` only: 1 flies the chunks one after the other in this process; more starts
        that many worker processes (spawned, one single-threaded XLA each: use one per core)
        that fly chunks at once. The results are the same bit for bit either way.
    """

    executor: str = "local"
    scheduler: str | None = None
    client: object = None
    resume: bool = False
    progress: Callable[[int, int], None] | None = None
    stop_after: int | None = None
    fmt: str | None = None
    connect_timeout: float = 30.0
    time_limit: float | None = None
    workers: int = 1


def run_campaign(flight: CampaignSetup, spec: DrawPlan, out: str | os.PathLike,
                 execution: Execution = Execution()) -> ChunksResult:
    """Fly the campaign's chunks and stream each finished chunk to ``out``.

    Parameters
    ----------
    flight : CampaignSetup
    spec : DrawPlan
    out : path
        The campaign folder; ``manifest.json`` records what is being flown.
    execution : Execution
        Executor, workers, resume, limits (see :class:`Execution`).

    Returns
    -------
    ChunksResult

    Raises
    ------
    CampaignError
        The folder holds another campaign, or Dask is missing / unreachable.
    """
    ex = execution
    executor, resume, workers = ex.executor, ex.resume, ex.workers
    progress, stop_after, fmt, time_limit = ex.progress, ex.stop_after, ex.fmt, ex.time_limit
    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    store = RunStore(out, fmt)
    manifest = _manifest(flight, spec)
    mpath = out / "manifest.json"
    done = store.done()
    if mpath.exists():
        old = json.loads(mpath.read_text(encoding="utf-8"))
        if done and old != manifest:
            diff = sorted(k for k in manifest if old.get(k) != manifest[k])
            raise CampaignError(
                f"{out} holds another campaign (differs in {', '.join(diff)}); use another --out "
                f"or delete {store.dir}")
    if done and not resume:
        raise CampaignError(
            f"{out} already holds {len(done)} finished chunks; pass --resume to continue that "
            f"campaign, or use another --out")
    mpath.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    done &= set(range(spec.n_chunks))
    todo = [k for k in range(spec.n_chunks) if k not in done]
    total = spec.runs
    finished = sum(len(spec.chunk_runs(k)) for k in done)
    if progress:
        progress(finished, total)
    flown = 0
    fly_s = 0.0
    stamps: list = []
    times: list = []
    host = flight.host()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CampaignError(f"workers must be a positive integer, got {workers!r}")

    def record(k, cols, dt, pid):
        """Store one finished chunk; return True when the campaign must stop launching chunks."""
        nonlocal flown, fly_s, finished
        store.write(k, cols)
        stamps.append((time.perf_counter() - t_start, len(spec.chunk_runs(k))))
        times.append((pid, len(spec.chunk_runs(k)), dt))
        flown += 1
        fly_s += dt
        finished += len(spec.chunk_runs(k))
        if progress:
            progress(finished, total)
        late = time_limit is not None and time.perf_counter() - t_start > time_limit
        return late or interrupt.requested or (stop_after is not None and flown >= stop_after)

    with _Interrupt() as interrupt:
        _fly_chunks(ex, _Work(host, spec, tuple(todo), manifest["flight"]), record, interrupt,
                    lambda: time_limit is not None and time.perf_counter() - t_start > time_limit)
    cols = store.read()
    complete = len(store.done() & set(range(spec.n_chunks))) == spec.n_chunks
    if interrupt.requested:
        raise KeyboardInterrupt(
            f"campaign interrupted: {len(store.done())} of {spec.n_chunks} chunks are in {out}; "
            "--resume continues")
    return ChunksResult(columns=cols, chunks_flown=flown, chunks_resumed=len(done),
                        wall_s=time.perf_counter() - t_start, fly_s=fly_s, executor=executor,
                        complete=complete, finished_at=tuple(stamps),
                        chunk_times=tuple(times))


class _Interrupt:
    """Ctrl-C during a campaign: a flag the chunk loop reads, not an exception anywhere.

    Python raises KeyboardInterrupt wherever the main thread happens to be, including inside
    JAX's garbage-collection callbacks, which swallow it (the campaign then ran on). While a
    campaign flies, SIGINT only sets ``requested``; the loop stops after the chunk that is
    flying, keeps every finished chunk, and the campaign raises KeyboardInterrupt itself.
    """

    def __init__(self):
        self.requested = False
        self._previous = None

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._set)
        return self

    def _set(self, signum, frame):
        self.requested = True

    def __exit__(self, *exc):
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


def _ignore_sigint():
    """Worker processes leave Ctrl-C to the parent (which stops after their chunk)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


@dataclass(frozen=True)
class _Work:
    """The chunks one :func:`run_campaign` call flies, and what they fly."""

    host: CampaignSetup
    spec: DrawPlan
    todo: tuple
    tag: str  # the flight's fingerprint, in the Dask task keys


def _fly_chunks(ex: Execution, work: _Work, record, interrupt, late) -> None:
    """Fly ``work``'s chunks on ``ex``'s executor, handing each finished one to ``record``.

    ``record(k, cols, seconds, pid)`` stores a chunk and returns True when no further chunk
    may start; ``late()`` is True once the time limit has passed.
    """
    match ex.executor:
        case "local" if ex.workers == 1 or len(work.todo) <= 1:
            for k in work.todo:
                if interrupt.requested or (ex.stop_after is not None and ex.stop_after <= 0) or late():
                    break
                if record(*_chunk_task(work.host, work.spec, k)):
                    break
        case "local":
            _fly_pool(ex.workers, work, record, interrupt)
        case "dask":
            _fly_dask(ex, work, record)
        case _:
            raise CampaignError(f"--executor must be local or dask, got {ex.executor!r}")


def _fly_pool(workers: int, work: _Work, record, interrupt) -> None:
    """Fly the chunks in ``workers`` spawned worker processes."""
    import concurrent.futures as cf
    import multiprocessing

    # spawn, not fork: the parent already runs XLA's threads
    pool = cf.ProcessPoolExecutor(max_workers=min(workers, len(work.todo)),
                                  mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_ignore_sigint)
    try:
        pending = {pool.submit(_chunk_task, work.host, work.spec, k) for k in work.todo}
        stop = False
        while pending and not stop:
            # poll, so that a Ctrl-C (a flag now) is seen within half a second
            done, pending = cf.wait(pending, timeout=0.5, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                stop = record(*fut.result()) or stop
            stop = stop or interrupt.requested
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def dask_local_cluster(n_workers: int | None = None):
    """A Dask LocalCluster of single-threaded worker processes that keeps quiet on stderr.

    The nanny's and the workers' warnings (a worker killed at shutdown, memory notices) are
    logged only from ERROR up, so a campaign's stderr carries its own progress and messages;
    errors still reach the user.

    Parameters
    ----------
    n_workers : int, optional
        Worker processes (default: one per core).

    Returns
    -------
    dask.distributed.LocalCluster
    """
    import logging

    from dask.distributed import LocalCluster

    # ":0", a free port: with None the dashboard still takes 8787, and while another campaign's
    # cluster holds it distributed warns on stderr that it moved ("Hosting the HTTP server on
    # port ... instead")
    return LocalCluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                        processes=True, dashboard_address=":0", silence_logs=logging.ERROR)


def _fly_dask(ex: Execution, work: _Work, record) -> None:
    """Submit one task per chunk to ``ex.client``, ``ex.scheduler`` or a LocalCluster of ours."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise CampaignError(
            '--executor dask needs dask.distributed: pip install "barrierplan[campaign]"') from None
    client, own, cluster = ex.client, None, None
    try:
        if client is None and ex.scheduler:
            try:
                client = own = Client(ex.scheduler, timeout=ex.connect_timeout)
            except (OSError, TimeoutError) as exc:
                raise CampaignError(f"cannot reach the Dask scheduler {ex.scheduler}: {exc}") from None
        elif client is None:
            cluster = dask_local_cluster()
            client = own = Client(cluster)
        fl = client.scatter(work.host, broadcast=True)
        pending = {k: client.submit(_chunk_task, fl, work.spec, k, key=f"chunk-{work.tag}-{k}", pure=False)
                   for k in work.todo}
        for fut in as_completed(list(pending.values())):
            result = fut.result()
            # A future we hold keeps its result in the worker's memory: release each chunk once
            # it is stored, or a worker holds every chunk it flew (10,000 runs: 1.4 GB each).
            pending.pop(result[0]).release()
            fut.release()
            if record(*result):
                for f in pending.values():
                    f.cancel()
                break
    finally:
        for part in (own, cluster):
            if part is not None:
                _close_quietly(part)


def _close_quietly(part) -> None:
    """Close a Dask client or cluster of ours; a shutdown that times out is said, not raised.

    Every finished chunk is on disk before this runs, so a cluster slow to stop (workers
    busy on a loaded machine) must not turn a completed campaign into an internal error.
    """
    try:
        part.close()
    except (TimeoutError, OSError) as exc:
        import warnings

        warnings.warn(f"the Dask {type(part).__name__} did not close cleanly ({exc or type(exc).__name__}); "
                      "the finished chunks are stored, its workers are left to exit", stacklevel=2)


def observed_word(columns: dict, i: int, regions: RegionTable) -> tuple[list[frozenset], np.ndarray, np.ndarray]:
    """Run ``i``'s observed-label word: (label sets, abstract states, sample indices) at each change.

    Parameters
    ----------
    columns : dict
        A campaign's columns (:func:`fly_chunk`, :meth:`RunStore.read`).
    i : int
        Row index (not the run index).
    regions : RegionTable
        The campaign's regions (to turn membership bits into label sets).

    Returns
    -------
    labels : list of frozenset of str
        The label set from each change on.
    modes : numpy.ndarray of int
        The abstract state from each change on.
    samples : numpy.ndarray of int
        The logged sample index of each change (times ``dt * log_every`` gives s).
    """
    n = int(columns["n_events"][i])
    m = min(n, columns["ev_sample"].shape[1])
    bits = columns["ev_bits"][i][:m]
    return ([regions.labels_of_bits(int(b)) for b in bits], np.asarray(columns["ev_mode"][i][:m]),
            np.asarray(columns["ev_sample"][i][:m]))


def expanded_word(columns: dict, i: int, regions: RegionTable) -> tuple[list[frozenset], np.ndarray]:
    """Run ``i``'s label set and abstract state at every logged sample, rebuilt from its word.

    The word holds every change of (label set, abstract state), so between two changes both
    are constant: this is exactly the per-sample sequence the full trace would give.

    Parameters
    ----------
    columns : dict
        A campaign's columns (:func:`fly_chunk`, :meth:`RunStore.read`).
    i : int
        Row index (not the run index).
    regions : RegionTable
        The campaign's regions.

    Returns
    -------
    labels : list of frozenset of str
        The label set at each logged sample (``samples`` of them).
    modes : numpy.ndarray of int32
        The abstract state at each logged sample.
    """
    word, modes, samples = observed_word(columns, i, regions)
    n = int(columns["samples"][i])
    bounds = list(samples) + [n]
    letters: list[frozenset] = []
    out_modes = np.empty(n, np.int32)
    for j, letter in enumerate(word):
        a, b = int(bounds[j]), int(bounds[j + 1])
        letters.extend([letter] * (b - a))
        out_modes[a:b] = modes[j]
    return letters, out_modes
