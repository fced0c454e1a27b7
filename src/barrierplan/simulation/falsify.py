r"""Falsification: search the wind profiles inside D for the one that brings h0 lowest.

The robust barrier condition (Section IV) guards against every force in
:math:`D = \{d : |d_i| \le d_{max}\}`; a sampled campaign shows typical winds, a falsifier looks
for the bad ones. The search space is a vector :math:`\theta \in [0, 1]^{18}` mapped onto a
:class:`~barrierplan.simulation.campaign.WindDraw` (turbulence + gust + sinusoid + constant +
the worst-case adversary) whose amplitudes add up to at most d_max, so every candidate is
inside D by construction (no clipping). The objective is the flight's min h0 (eq. 13) from
hover at the start; each generation of candidates is one batch.

Two optimizers: CMA-ES from the ``cma`` package (Hansen's reference implementation, used with
box bounds [0, 1]), and random search followed by a local refinement (Gaussian steps around
the incumbent, the step halved after a generation without improvement). The worst case found
is returned with its wind as scenario ``[[disturbance.wind]]`` tables, so it replays as a
normal ``barrierplan run``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from barrierplan.barriers.reference import reference
from barrierplan.simulation.campaign import (
    CampaignError,
    CampaignSetup,
    RunDraw,
    WindDraw,
    fly_chunk,
)

#: Length of the search vector theta (see :func:`theta_to_wind`).
DIM = 18
METHODS = ("cma", "random")


def _direction(u_az: float, u_z: float) -> tuple[float, float, float]:
    # Uniform u on [0, 1]^2 gives a uniform direction on the sphere (Archimedes).
    az = 2.0 * math.pi * u_az
    z = 2.0 * u_z - 1.0
    s = math.sqrt(max(0.0, 1.0 - z * z))
    return (s * math.cos(az), s * math.sin(az), z)


def theta_to_wind(theta, bound: float, horizon: float, turbulence_seed: int = 0) -> WindDraw:
    r"""Map :math:`\theta \in [0, 1]^{18}` to a wind inside D (amplitudes summing to :math:`\theta_0 d_{max}`).

    Layout: 0 total share; 1–5 relative weights of turbulence, gust, sinusoid, constant,
    worst case; 6 turbulence correlation time (0.2–5 s, log); 7 gust start (0 to horizon);
    8 gust length (2–40 s); 9 gust rise (0.1 s to half the length, at most 5 s); 10–11 gust
    direction; 12–13 sinusoid direction; 14 sinusoid period (0.5–30 s, log); 15 phase;
    16–17 constant direction. Values outside [0, 1] are clipped.

    Parameters
    ----------
    theta : array_like of float, shape (18,)
        The search vector, dimensionless; entries outside [0, 1] are clipped.
    bound : float
        The disturbance bound :math:`d_{max}` of D, N; the amplitudes sum to at most
        :math:`\theta_0 d_{max}`.
    horizon : float
        The flight's duration, s: the gust starts between 0 and ``horizon - 1``.
    turbulence_seed : int
        Seed of the turbulence component (not searched: theta is continuous).

    Returns
    -------
    WindDraw
        The wind, inside D by construction.

    Raises
    ------
    CampaignError
        ``theta`` does not have 18 entries.
    """
    th = np.clip(np.asarray(theta, float).reshape(-1), 0.0, 1.0)
    if th.shape != (DIM,):
        raise CampaignError(f"theta must have {DIM} entries, got {th.shape[0]}")
    w = th[1:6]
    w = w / w.sum() if w.sum() > 0 else np.full(5, 0.2)
    amp = th[0] * bound * w
    amp = np.minimum(amp, np.maximum(bound - (amp.sum() - amp), 0.0))
    g_len = 2.0 + 38.0 * th[8]
    g_start = th[7] * max(horizon - 1.0, 0.0)
    g_rise = 0.1 + th[9] * (min(5.0, g_len / 2.0) - 0.1)
    return WindDraw(
        turbulence_amplitude=float(amp[0]),
        turbulence_correlation_time=float(0.2 * 25.0 ** th[6]),
        turbulence_seed=int(turbulence_seed),
        gust_amplitude=float(amp[1]), gust_start=float(g_start), gust_end=float(g_start + g_len),
        gust_rise=float(g_rise), gust_direction=_direction(th[10], th[11]),
        sinusoid_amplitude=float(amp[2]), sinusoid_direction=_direction(th[12], th[13]),
        sinusoid_period=float(0.5 * 60.0 ** th[14]), sinusoid_phase=float(2.0 * math.pi * th[15]),
        constant_amplitude=float(amp[3]), constant_direction=_direction(th[16], th[17]),
        worst_case_amplitude=float(amp[4]),
    )


@dataclass(frozen=True)
class FalsificationResult:
    """The worst case a search found.

    Attributes
    ----------
    method : str
        ``cma`` (with the package version) or ``random``.
    wind : WindDraw
        The worst wind found; ``wind.profiles()`` are its scenario tables.
    theta : tuple of float
        The search vector in [0, 1]^18 that gives ``wind`` (see :func:`theta_to_wind`).
    min_h0, t_min_h0 : float
        Its min h0 over the flight (eq. 13, m^2) and when it occurred, s from the start.
    min_clearance : float
        Its clearance to obstacles, m.
    evaluations : int
        Flights flown.
    history : tuple of float
        The best min h0 after each generation (non-increasing).
    wall_s : float
        Wall-clock time of the search, s.
    """

    method: str
    wind: WindDraw
    theta: tuple
    min_h0: float
    t_min_h0: float
    min_clearance: float
    evaluations: int
    history: tuple
    wall_s: float

    def to_dict(self) -> dict:
        """The result as JSON-ready plain values (the falsification report's record).

        Returns
        -------
        dict
            ``method``, ``min_h0``, ``t_min_h0`` (s), ``min_clearance_m`` (m),
            ``evaluations``, ``history``, ``wall_s`` (s), ``wind`` (the scenario's
            ``[[disturbance.wind]]`` tables, see :meth:`WindDraw.profiles`) and ``theta``.
        """
        return {"method": self.method, "min_h0": self.min_h0, "t_min_h0": self.t_min_h0,
                "min_clearance_m": self.min_clearance, "evaluations": self.evaluations,
                "history": list(self.history), "wall_s": self.wall_s,
                "wind": self.wind.profiles(), "theta": list(self.theta)}


class _Objective:
    def __init__(self, flight: CampaignSetup, popsize: int, turbulence_seed: int):
        self.flight, self.popsize, self.seed = flight, popsize, turbulence_seed
        leg = flight.initial_leg()
        x0 = np.zeros(12)
        x0[:3] = np.asarray(reference(leg, 0.0))
        self.x0 = tuple(float(v) for v in x0)
        self.best = None
        self.evaluations = 0

    def __call__(self, thetas) -> np.ndarray:
        winds = [theta_to_wind(t, self.flight.bound, self.flight.duration, self.seed) for t in thetas]
        runs = [RunDraw(index=i, family="falsify", x0=self.x0, wind=w) for i, w in enumerate(winds)]
        cols = fly_chunk(self.flight, runs, pad_to=self.popsize)
        f = np.asarray(cols["min_h0"], float)
        # A NaN flight is the worst outcome there is, not a value to skip.
        f = np.where(np.isfinite(f), f, -np.inf)
        self.evaluations += len(thetas)
        k = int(np.argmin(f))
        if self.best is None or f[k] < self.best[0]:
            self.best = (float(f[k]), tuple(float(v) for v in np.clip(thetas[k], 0, 1)), winds[k],
                         float(cols["t_min_h0"][k]), float(cols["clearance"][k]))
        return f


def falsify(flight: CampaignSetup, *, budget: int = 64, popsize: int = 8, seed: int = 0,
            method: str = "cma", sigma0: float = 0.3, turbulence_seed: int = 0) -> FalsificationResult:
    """Search winds inside D for the lowest min h0 of one flight from hover at the start.

    Parameters
    ----------
    flight : CampaignSetup
        The controller and model (its ``duration`` is the horizon searched).
    budget : int
        Flights to fly in all (rounded up to whole generations).
    popsize : int
        Candidates per generation (one batch).
    seed : int
        Seeds the optimizer (the same seed gives the same search).
    method : {"cma", "random"}
        CMA-ES (needs ``pip install cma``) or random search with local refinement.
    sigma0 : float
        Initial step size in theta units (CMA-ES; the refinement's first step).
    turbulence_seed : int
        Seed of every candidate's turbulence component (fixed for the whole search, so the
        objective is a deterministic function of theta).

    Returns
    -------
    FalsificationResult

    Raises
    ------
    CampaignError
        A bad option, or ``cma`` not installed for method "cma".
    """
    if method not in METHODS:
        raise CampaignError(f"falsification method must be one of {', '.join(METHODS)}, got {method!r}")
    for key, v in (("budget", budget), ("popsize", popsize)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 2:
            raise CampaignError(f"falsification {key} must be an integer >= 2, got {v!r}")
    if not (0 < sigma0 <= 1):
        raise CampaignError(f"sigma0 must be in (0, 1], got {sigma0}")
    t0 = time.perf_counter()
    obj = _Objective(flight, popsize, turbulence_seed)
    generations = -(-budget // popsize)
    history = []
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xFA15]))
    match method:
        case "cma":
            try:
                import cma
            except ImportError:
                raise CampaignError("falsification method 'cma' needs the cma package: "
                                    "pip install \"barrierplan[campaign]\" (or use method 'random')") from None
            es = cma.CMAEvolutionStrategy(
                rng.uniform(0.25, 0.75, DIM).tolist(), sigma0,
                {"bounds": [0.0, 1.0], "popsize": popsize, "seed": int(seed) + 1,
                 "verbose": -9, "verb_log": 0, "verb_disp": 0, "maxiter": generations,
                 "tolfun": 0.0, "tolx": 0.0, "tolflatfitness": generations + 1},
            )
            for _ in range(generations):
                thetas = [np.asarray(x, float) for x in es.ask()]
                f = obj(thetas)
                # CMA-ES ranks candidates; -inf (a non-finite flight) must stay the best rank.
                es.tell(thetas, np.where(np.isfinite(f), f, -1e300).tolist())
                history.append(obj.best[0])
            name = f"cma-es (cma {getattr(cma, '__version__', '?').split()[0]})"
        case "random":
            n_random = max(1, generations // 2)
            for _ in range(n_random):
                obj(list(rng.uniform(0.0, 1.0, (popsize, DIM))))
                history.append(obj.best[0])
            step = sigma0
            for _ in range(generations - n_random):
                before = obj.best[0]
                centre = np.asarray(obj.best[1])
                obj(list(np.clip(centre + step * rng.normal(size=(popsize, DIM)), 0.0, 1.0)))
                if not obj.best[0] < before:
                    step = max(step / 2.0, 1e-3)
                history.append(obj.best[0])
            name = "random search + local refinement"
        case _:
            raise CampaignError(f"unknown method {method!r}")
    best = obj.best
    return FalsificationResult(method=name, wind=best[2], theta=best[1], min_h0=best[0],
                               t_min_h0=best[3], min_clearance=best[4],
                               evaluations=obj.evaluations, history=tuple(history),
                               wall_s=time.perf_counter() - t0)
