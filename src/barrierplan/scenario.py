"""Scenarios: TOML → frozen dataclasses, every key checked, every default written back.

A scenario is what a user writes (docs/formats.md, "Scenarios"): the workspace, the
regions and their propositions, the LTL\\X mission, the vehicle (Table I), the barrier
(eqs. 13–14, Table I), the disturbance set D and the wind actually applied, and the knobs of
the tracker, the safety filter, the reference profile, the planner and the simulator.
Unknown keys are rejected with the list of known ones; every number is checked to be finite
and in range, and the message names the key and the fix.

``builtin()`` is the scenario that reproduces the paper's Section IV. The paper gives Table I,
ε, the 30 N disturbance bound and the 60–80 s gust, but not the environment's coordinates,
the weighted norm, λ_f, the tracker's gains or the wind profile: those are our choices,
written down here (docs/design.md, "Where the paper is silent").
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from barrierplan.errors import ScenarioError, SpecError, SpecSyntaxError

# ----------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class Workspace:
    """The box the vehicle flies in (``[workspace]``, required).

    Attributes
    ----------
    lower, upper : tuple of 3 float
        Opposite corners, m (world frame); lower < upper per axis. No default.
    """

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]


@dataclass(frozen=True)
class RegionConfig:
    """A named region. ``kind = "box"`` uses lower/upper; ``kind = "polytope"`` uses A r <= b.

    Attributes
    ----------
    name : str
        Unique, non-empty; names the region in messages and reports. No default.
    kind : str
        ``"box"`` (default) or ``"polytope"``.
    labels : tuple of str
        Propositions true inside (closed region); default ``(name,)``.
    lower, upper : tuple of 3 float or None
        A box's corners, m; None for a polytope.
    A : tuple of tuple of 3 float or None
        A polytope's face normals (rows; unit rows make ``b`` a distance in m); None for a box.
    b : tuple of float or None
        A polytope's offsets, m for unit rows of ``A``: the set {r : A r <= b}; None for a box.
    """

    name: str
    kind: str
    labels: tuple[str, ...]
    lower: tuple[float, float, float] | None = None
    upper: tuple[float, float, float] | None = None
    A: tuple[tuple[float, float, float], ...] | None = None
    b: tuple[float, ...] | None = None

    def contains_points(self, points) -> np.ndarray:
        """Which of ``points`` (N, 3) lie in the closed region (boundary included): (N,) bool.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            Positions r, m.

        Returns
        -------
        numpy.ndarray of bool, shape (N,)
            True where the point is in the region.
        """
        pts = np.asarray(points, float).reshape(-1, 3)
        match self.kind:
            case "box":
                return np.all((pts >= np.asarray(self.lower)) & (pts <= np.asarray(self.upper)), axis=1)
            case "polytope":
                return np.all(pts @ np.asarray(self.A).T <= np.asarray(self.b), axis=1)
            case _:
                raise ScenarioError(f"region '{self.name}': unknown kind {self.kind!r}")

    def contains(self, p) -> bool:
        """Whether position ``p`` (m, shape (3,)) lies in the closed region.

        Parameters
        ----------
        p : array_like, shape (3,)
            A position r, m.

        Returns
        -------
        bool
            True inside or on the boundary.
        """
        return bool(self.contains_points(p)[0])

    def grown(self, margin: float) -> RegionConfig:
        """The region grown by ``margin`` m: a box per axis, a polytope's faces moved out.

        Both contain every point within ``margin`` of the region (the body of a vehicle of
        that arm radius touches the region only if its position is in the grown one).

        Parameters
        ----------
        margin : float
            Growth, m (>= 0); 0 returns the region itself.

        Returns
        -------
        RegionConfig
            The grown region, same name and labels.
        """
        if margin == 0:
            return self
        match self.kind:
            case "box":
                return dataclasses.replace(
                    self, lower=tuple(v - margin for v in self.lower),
                    upper=tuple(v + margin for v in self.upper))
            case "polytope":
                norms = np.linalg.norm(np.asarray(self.A), axis=1)
                return dataclasses.replace(
                    self, b=tuple(float(v) for v in np.asarray(self.b) + margin * norms))
            case _:
                raise ScenarioError(f"region '{self.name}': unknown kind {self.kind!r}")

    def distance(self, points) -> np.ndarray:
        """Euclidean distance (m) from each point (N, 3) to the region, 0 inside.

        Exact for boxes; for polytopes the largest face distance, a lower bound that is exact
        when the nearest point lies on a face.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            Positions r, m.

        Returns
        -------
        numpy.ndarray, shape (N,)
            Distance, m (0 inside).
        """
        pts = np.asarray(points, float).reshape(-1, 3)
        match self.kind:
            case "box":
                gap = np.maximum(np.maximum(np.asarray(self.lower) - pts, 0.0),
                                 pts - np.asarray(self.upper))
                return np.sqrt(np.sum(gap * gap, axis=1))
            case "polytope":
                A = np.asarray(self.A)
                excess = (pts @ A.T - np.asarray(self.b)) / np.linalg.norm(A, axis=1)
                return np.maximum(excess.max(axis=1), 0.0)
            case _:
                raise ScenarioError(f"region '{self.name}': unknown kind {self.kind!r}")


@dataclass(frozen=True)
class Start:
    """Where the vehicle starts, hovering at rest (``[start]``, required).

    Attributes
    ----------
    position : tuple of 3 float
        r(0), m; inside the workspace and not inside a region labelled ``obstacle``. No default.
    """

    position: tuple[float, float, float]


@dataclass(frozen=True)
class BarrierConfig:
    """The barrier of eqs. (13)–(14), Table I (``[barrier]``).

    Attributes
    ----------
    epsilon : float
        Tube radius ε, m (> 0); default 2.0.
    beta : float
        β in (0, 1), the share of ε² given to the attitude (arctan) term; default 0.05.
    a1 : float
        a1 in [−1, 1) of eq. (13) (dimensionless); default 0.25.
    a2 : float
        Slope of the arctan argument, 1/m; default 2.0.
    a3 : float
        Offset of the arctan argument (dimensionless); default −2.0.
    gamma1 : float
        Class-K gain γ1 of eq. (14), 1/s (> 0); default 1.5.
    gamma2 : float
        Class-K gain γ2 of the QP, 1/s (> 0); default 4.5.
    norm_weights : tuple of 3 float
        W of ‖e‖_W = √(Σ w_i e_i²) (dimensionless, > 0); default (1, 1, 1).
    """

    epsilon: float
    beta: float
    a1: float
    a2: float
    a3: float
    gamma1: float
    gamma2: float
    norm_weights: tuple[float, float, float]


@dataclass(frozen=True)
class VehicleConfig:
    """The plant: its model, its parameters (Table I for the quadrotor) and its size.

    Attributes
    ----------
    mass : float
        kg (> 0); both models.
    inertia : tuple of 3 floats
        Diagonal of J, kg m^2 (> 0); the quadrotor only.
    gravity : float
        m/s^2 (>= 0); the quadrotor only (the double integrator's u is the force on top of
        a compensated weight).
    arm_radius : float
        How far the body reaches beyond its position, m (>= 0): obstacles are grown by it in
        planning, in the tubes' labels and in every check of the flight (0: a point).
    model : str
        ``"quadrotor"`` (eq. 12, :class:`~barrierplan.controllers.plants.QuadrotorSystem`,
        the default) or ``"double_integrator"``
        (:class:`~barrierplan.controllers.plants.DoubleIntegratorSystem`; its tracker
        gains are ``[tracker] kx, kv``).
    force_max : float
        The double integrator's input bound, N per axis (> 0; inf: unbounded, the default).
    """

    mass: float
    inertia: tuple[float, float, float]
    gravity: float
    arm_radius: float = 0.0
    model: str = "quadrotor"
    force_max: float = math.inf


@dataclass(frozen=True)
class WindConfig:
    """One wind profile; the profiles add up and the sum is clipped to D.

    Attributes
    ----------
    kind : str
        ``"constant"``, ``"gust"``, ``"sinusoid"``, ``"turbulence"`` or ``"worst_case"``.
    amplitude : float
        Force, N (>= 0; at most bound · √3 except ``worst_case``, whose default is the bound).
    direction : tuple of 3 float
        Direction the force pushes (normalised when flown); default (−1, 0, 0), "from the east".
    start, end : float
        A gust's window, s (start < end); defaults 0 and inf.
    rise : float
        A gust's C² ramp time, s (> 0; 2 · rise <= end − start); default 2.0.
    period : float
        A sinusoid's period, s (> 0); default 10.0 (required in TOML).
    phase : float
        A sinusoid's phase, rad; default 0.0.
    correlation_time : float
        Turbulence's correlation time τ_c, s (> 0); default 1.0.
    seed : int
        Turbulence's seed (>= 0); default the scenario's ``seed``.
    """

    kind: str
    amplitude: float
    direction: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    start: float = 0.0
    end: float = math.inf
    rise: float = 2.0
    period: float = 10.0
    phase: float = 0.0
    correlation_time: float = 1.0
    seed: int = 0


@dataclass(frozen=True)
class DisturbanceConfig:
    """The disturbance set D and the wind actually applied (``[disturbance]``).

    Attributes
    ----------
    bound : float
        D = {d : |d_i| <= bound}, N (>= 0); what the barrier guards against and what the applied
        wind is clipped to. Default 0.0 (D = {0}).
    wind : tuple of WindConfig
        The ``[[disturbance.wind]]`` profiles; their sum is the applied force. Default none.
    """

    bound: float
    wind: tuple[WindConfig, ...]


@dataclass(frozen=True)
class TrackerConfig:
    """Gains of the geometric SE(3) tracker (Lee, Leok & McClamroch 2010).

    Attributes
    ----------
    kx : float
        Position gain, N/m (> 0); default 10.0.
    kv : float
        Velocity gain, N s/m (> 0); default 14.0.
    kR : float
        Attitude gain, N m/rad (> 0); default 4.0.
    kOmega : float
        Angular-rate gain, N m s/rad (> 0); default 0.36.
    """

    kx: float
    kv: float
    kR: float
    kOmega: float


@dataclass(frozen=True)
class FilterConfig:
    r"""The CBF-QP of Section IV; ``lambda_f`` weighs thrust against torque changes.

    ``sampled_data_margin`` is δ >= 0 in :math:`\gamma_2 h_1 + \min_{d\in D}\mathcal{L}h_1 \ge \delta`
    (0 is the paper's QP). The QP holds at the control updates only; between them u and the
    worst-case wind are held, and under the worst-case wind h0 then dips to about −5e-4 at a
    1 ms period with δ = 0 (the dip halves with the period). The default, 100/s times the
    control period (0.1 at 1 ms), keeps it positive (measured in tests and the README).

    Attributes
    ----------
    lambda_f : float
        Weight of a thrust change against a torque change (dimensionless, > 0); default 1.0.
    thrust_min : float
        Lowest thrust f_z, N (>= 0); default 0.0.
    thrust_max : float
        Highest thrust, N (> mass · gravity); default inf (no bound, as in the paper).
    torque_max : float
        Largest torque per axis, N m (> 0); default inf.
    sampled_data_margin : float
        δ, m²/s² (>= 0); default 100/s × dt × control_every (0.1 at the defaults).
    """

    lambda_f: float
    thrust_min: float
    thrust_max: float
    torque_max: float
    sampled_data_margin: float = 0.0


@dataclass(frozen=True)
class ReferenceConfig:
    """Limits of the reference r0(t) along a leg, and the hold time in an invariance state.

    Attributes
    ----------
    max_speed : float
        Largest speed of r0(t), m/s (> 0); default 4.0.
    max_acceleration : float
        Largest acceleration of r0(t), m/s² (> 0); default 2.0.
    dwell : float
        Time held in an invariance state ξ_jj before moving on, s (> 0); default 1.0.
    """

    max_speed: float
    max_acceleration: float
    dwell: float


@dataclass(frozen=True)
class PlannerSection:
    """The sampling planner's budget and geometry (``"auto"`` in TOML is None here).

    ``samples`` (first round), ``max_samples`` and ``connection_radius`` (weighted m) default
    to values derived from the free volume, ε and the clearance (see
    ``barrierplan.abstraction.planner.PlannerConfig``); ``clearance`` (m) is kept from
    obstacles and the workspace boundary on top of ε; ``time_budget`` (s) is this process's CPU time.

    Attributes
    ----------
    samples : int or None
        Waypoints of the first round (>= 1); default None (``"auto"``).
    max_samples : int or None
        Largest roadmap, waypoints (>= 1); default None (``"auto"``).
    connection_radius : float or None
        Largest edge length, weighted m (> 0); default None (``"auto"``, PRM*'s r(n)).
    clearance : float
        Margin beyond ε from forbidden regions and the workspace boundary, weighted m (>= 0);
        default 0.25.
    max_rounds : int
        Sampling rounds at most (>= 1); default 30.
    time_budget : float
        CPU-time budget of the planner, s (> 0; other processes' load does not count);
        default 60.0.
    """

    samples: int | None
    max_samples: int | None
    connection_radius: float | None
    clearance: float
    max_rounds: int
    time_budget: float


@dataclass(frozen=True)
class SimulationConfig:
    """The simulator's clock (``[simulation]``).

    Attributes
    ----------
    dt : float
        RK4 integration step, s (> 0, <= 0.02); default 0.001.
    control_every : int
        Integration steps per control update (u held in between, >= 1); default 1.
    log_every : int
        Integration steps per logged sample, a multiple of ``control_every``; default 10.
    """

    dt: float
    control_every: int
    log_every: int


@dataclass(frozen=True)
class Scenario:
    r"""A whole scenario (docs/formats.md, section 7), every default filled in.

    Build one with :func:`from_dict`, :func:`load`, :func:`loads` or :func:`builtin`.

    Attributes
    ----------
    name : str
        Names the default output folder ``out/<name>``; default the file's stem.
    specification : str
        The LTL\X mission over the regions' labels; default ``"G !obstacle"``.
    duration : float
        Flight time of ``run`` and ``campaign``, s (> 0); default 300.0.
    seed : int
        Planner sampling, default turbulence and campaign seed (>= 0); default 0.
    workspace : Workspace
        The flight box (required).
    regions : tuple of RegionConfig
        The labelled regions; default none.
    start : Start
        The initial position (required).
    barrier : BarrierConfig
        ε, β, a1–a3, γ1, γ2 and W of eqs. (13)–(14).
    vehicle : VehicleConfig
        The plant's model and its parameters (Table I for the quadrotor).
    disturbance : DisturbanceConfig
        The set D and the applied wind.
    tracker : TrackerConfig
        The SE(3) tracker's gains.
    filter : FilterConfig
        The CBF-QP's weight, input bounds and margin δ.
    reference : ReferenceConfig
        Speed and acceleration limits of r0(t) and the dwell time.
    planner : PlannerSection
        The sampling planner's budget and geometry.
    simulation : SimulationConfig
        Integration step and control and logging periods.
    plant : System or None
        A :class:`~barrierplan.systems.protocol.System` of user code that flies instead of
        ``[vehicle] model`` (set by :meth:`with_plant`; not part of the TOML); default None.
    """

    name: str
    specification: str
    duration: float
    seed: int
    workspace: Workspace
    regions: tuple[RegionConfig, ...]
    start: Start
    barrier: BarrierConfig
    vehicle: VehicleConfig
    disturbance: DisturbanceConfig
    tracker: TrackerConfig
    filter: FilterConfig
    reference: ReferenceConfig
    planner: PlannerSection
    simulation: SimulationConfig
    #: A System of user code that flies instead of ``[vehicle] model`` (:meth:`with_plant`);
    #: not part of the TOML.
    plant: Any = None

    def region(self, name: str) -> RegionConfig:
        """Return the region called ``name``.

        Parameters
        ----------
        name : str
            A region's ``name``.

        Returns
        -------
        RegionConfig
            That region.

        Raises
        ------
        barrierplan.errors.ScenarioError
            No region has that name; the message lists the names.
        """
        for r in self.regions:
            if r.name == name:
                return r
        raise ScenarioError(f"no region named {name!r}; regions are {[r.name for r in self.regions]}")

    def regions_with(self, proposition: str) -> tuple[RegionConfig, ...]:
        """Return the regions labelled ``proposition``.

        Parameters
        ----------
        proposition : str
            A proposition of the mission.

        Returns
        -------
        tuple of RegionConfig
            In file order; empty when no region carries it.
        """
        return tuple(r for r in self.regions if proposition in r.labels)

    @property
    def body_regions(self) -> tuple[RegionConfig, ...]:
        """The regions as the vehicle's body meets them (one rule for planning and checks).

        Obstacles (regions labelled ``obstacle``) and every region carrying a proposition the
        mission forbids (``G !p``) grow by ``[vehicle] arm_radius``; the others are as given.
        """
        a = self.vehicle.arm_radius
        if a == 0:
            return self.regions
        keep_out = {"obstacle"} | set(self.forbidden)
        return tuple(r.grown(a) if keep_out & set(r.labels) else r for r in self.regions)

    # ------------------------------------------------------------------ the stages' values
    # The one place that turns the scenario's sections into the stages' own types.

    def closed_loop(self):
        """The closed loop (plant, barrier, filter, D, timing) this scenario flies.

        The plant is :attr:`plant` when user code set one (:meth:`with_plant`), else the
        ``[vehicle] model``'s System built from ``[vehicle]`` and ``[tracker]``.

        Returns
        -------
        barrierplan.controllers.closed_loop.ClosedLoop
        """
        from barrierplan.barriers.quadrotor import BarrierParams
        from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings, Timing
        from barrierplan.systems.disturbances import DisturbanceSet

        b, f, s = self.barrier, self.filter, self.simulation
        plant, bounds = self._plant()
        return ClosedLoop(
            plant=plant,
            barrier=BarrierParams(epsilon=b.epsilon, beta=b.beta, a1=b.a1, a2=b.a2, a3=b.a3,
                                  gamma1=b.gamma1, gamma2=b.gamma2, norm_weights=b.norm_weights),
            tracker=None,
            filter=FilterSettings(lambda_f=f.lambda_f, margin=f.sampled_data_margin,
                                  input_bounds=bounds),
            disturbance=DisturbanceSet(self.disturbance.bound),
            timing=Timing(dt=s.dt, control_every=s.control_every, log_every=s.log_every),
        )

    def _plant(self):
        """The System and its input box (None: unbounded) of ``[vehicle]`` (or :attr:`plant`)."""
        from barrierplan.controllers.geometric import TrackerGains
        from barrierplan.controllers.plants import DoubleIntegratorSystem, QuadrotorSystem
        from barrierplan.controllers.safety_filter import InputBounds
        from barrierplan.systems.quadrotor import QuadrotorParams

        v, t, f = self.vehicle, self.tracker, self.filter
        if self.plant is not None:
            return self.plant, None
        if v.model == "double_integrator":
            bounds = None if math.isinf(v.force_max) else InputBounds(
                lower=(-v.force_max,) * 3, upper=(v.force_max,) * 3)
            return DoubleIntegratorSystem(mass=v.mass, kx=t.kx, kv=t.kv), bounds
        bounded = f.thrust_min > 0 or not (math.isinf(f.thrust_max) and math.isinf(f.torque_max))
        plant = QuadrotorSystem(QuadrotorParams(mass=v.mass, inertia=v.inertia, gravity=v.gravity),
                                TrackerGains(kx=t.kx, kv=t.kv, kR=t.kR, kOmega=t.kOmega))
        return plant, (InputBounds.thrust_torque(f.thrust_min, f.thrust_max, f.torque_max)
                       if bounded else None)

    def with_plant(self, system) -> Scenario:
        """This scenario flown by ``system``, a :class:`~barrierplan.systems.protocol.System` of user code.

        Parameters
        ----------
        system : System
            Replaces ``[vehicle] model`` (with its ``[tracker]`` gains and input bounds: the
            System carries its tracker; it flies with unbounded input). ``[vehicle]
            arm_radius`` still sizes the body.

        Returns
        -------
        Scenario

        Raises
        ------
        ScenarioError
            ``system`` does not implement the protocol.
        """
        from barrierplan.systems.protocol import check_system

        check_system(system, "system")
        return dataclasses.replace(self, plant=system)

    def wind_model(self, winds=None):
        """The applied wind: the profiles of ``[[disturbance.wind]]`` (or ``winds``), clipped to D.

        Parameters
        ----------
        winds : sequence of WindConfig, optional
            Profiles to fly instead of the scenario's (e.g. a campaign's drawn wind).

        Returns
        -------
        barrierplan.systems.disturbances.WindModel
        """
        from barrierplan.systems import disturbances as dist

        def profile(w: WindConfig):
            match w.kind:
                case "constant":
                    return dist.ConstantWind(direction=w.direction, amplitude=w.amplitude)
                case "gust":
                    return dist.Gust(start=w.start, end=w.end, direction=w.direction,
                                     amplitude=w.amplitude, rise=w.rise)
                case "sinusoid":
                    return dist.SinusoidWind(direction=w.direction, amplitude=w.amplitude,
                                             period=w.period, phase=w.phase)
                case "turbulence":
                    return dist.Turbulence(amplitude=w.amplitude,
                                           correlation_time=w.correlation_time, seed=w.seed)
                case "worst_case":
                    return dist.WorstCase(amplitude=w.amplitude)
                case _:
                    raise ScenarioError(f"unknown wind kind {w.kind!r}")

        winds = self.disturbance.wind if winds is None else winds
        return dist.WindModel(profiles=tuple(profile(w) for w in winds),
                              bound=self.disturbance.bound)

    def planning_regions(self):
        """The regions as the planner's shapes, obstacles grown by the vehicle's size.

        Returns
        -------
        list of barrierplan.abstraction.regions.Region
        """
        from barrierplan.abstraction.regions import Box, Polytope, Region

        out = []
        for r in self.body_regions:
            match r.kind:
                case "box":
                    shape = Box(np.asarray(r.lower), np.asarray(r.upper))
                case "polytope":
                    shape = Polytope(np.asarray(r.A), np.asarray(r.b))
                case _:
                    raise ScenarioError(f"region '{r.name}': unknown kind {r.kind!r}")
            out.append(Region(name=r.name, shape=shape, labels=frozenset(r.labels)))
        return out

    @property
    def forbidden(self) -> frozenset[str]:
        """Propositions the mission forbids everywhere (top-level ``G !p``); empty if unparsable."""
        from barrierplan import ltl
        from barrierplan.abstraction.planner import forbidden_propositions

        try:
            return forbidden_propositions(ltl.parse(self.specification))
        except (SpecError, SpecSyntaxError):
            return frozenset()

    def labels_at(self, p) -> frozenset[str]:
        """The propositions true at position ``p`` (h_X of Section II-C).

        Parameters
        ----------
        p : array_like, shape (3,)
            A position r, m (regions as written, not grown).

        Returns
        -------
        frozenset of str
            The labels of every region containing ``p``.
        """
        return frozenset(lab for r in self.regions if r.contains(p) for lab in r.labels)

    @property
    def propositions(self) -> frozenset[str]:
        """Every label some region carries (the propositions a mission may name)."""
        return frozenset(lab for r in self.regions for lab in r.labels)


# ----------------------------------------------------------------------------- defaults

_DEFAULTS: dict[str, dict[str, Any]] = {
    "barrier": dict(
        epsilon=2.0, beta=0.05, a1=0.25, a2=2.0, a3=-2.0, gamma1=1.5, gamma2=4.5,
        norm_weights=(1.0, 1.0, 1.0),
    ),
    "vehicle": dict(mass=5.0, inertia=(0.01, 0.01, 0.01), gravity=9.81, arm_radius=0.0,
                    force_max=math.inf),
    # Gains chosen so that the nominal tracker alone is adequate in calm air but a 30 N gust
    # pushes it ~3 m off, out of the 2 m ε-tube (the paper's Fig. 6 situation).
    "tracker": dict(kx=10.0, kv=14.0, kR=4.0, kOmega=0.36),
    # λ_f = 1 weighs a 1 N thrust change like a 1 N m torque change; thrust/torque limits are
    # infinite by default, as in the paper (its barrier conditions assume unbounded input).
    # sampled_data_margin None: 100/s times the control period (FilterConfig).
    "filter": dict(lambda_f=1.0, thrust_min=0.0, thrust_max=math.inf, torque_max=math.inf,
                   sampled_data_margin=None),
    "reference": dict(max_speed=4.0, max_acceleration=2.0, dwell=1.0),
    "planner": dict(
        samples="auto", max_samples="auto", connection_radius="auto", clearance=0.25,
        max_rounds=30, time_budget=60.0,
    ),
    "simulation": dict(dt=1e-3, control_every=1, log_every=10),
}

#: The top-level scalars and their defaults (``name`` defaults to the file's stem).
_TOP_DEFAULTS: dict[str, Any] = dict(name=None, specification="G !obstacle", duration=300.0, seed=0)

#: Keys whose default does not tell their type: a number or "auto" (None: a number, no default).
_VALUE_TYPES = {
    "planner.samples": "integer", "planner.max_samples": "integer",
    "planner.connection_radius": "number", "filter.sampled_data_margin": "number",
}

#: Ranges, as JSON Schema keywords (the loader checks them and the schema states them).
#: Keys not listed are any finite number (or integer). Vectors: the range of each entry.
_RANGES: dict[str, dict[str, float]] = {
    "duration": {"exclusiveMinimum": 0}, "seed": {"minimum": 0},
    "barrier.epsilon": {"exclusiveMinimum": 0},
    "barrier.beta": {"exclusiveMinimum": 0, "exclusiveMaximum": 1},
    "barrier.a1": {"minimum": -1, "exclusiveMaximum": 1},
    "barrier.gamma1": {"exclusiveMinimum": 0}, "barrier.gamma2": {"exclusiveMinimum": 0},
    "barrier.norm_weights": {"exclusiveMinimum": 0},
    "vehicle.mass": {"exclusiveMinimum": 0}, "vehicle.inertia": {"exclusiveMinimum": 0},
    "vehicle.gravity": {"minimum": 0}, "vehicle.arm_radius": {"minimum": 0},
    "vehicle.force_max": {"exclusiveMinimum": 0},
    "tracker.kx": {"exclusiveMinimum": 0}, "tracker.kv": {"exclusiveMinimum": 0},
    "tracker.kR": {"exclusiveMinimum": 0}, "tracker.kOmega": {"exclusiveMinimum": 0},
    "filter.lambda_f": {"exclusiveMinimum": 0}, "filter.thrust_min": {"minimum": 0},
    "filter.thrust_max": {"exclusiveMinimum": 0}, "filter.torque_max": {"exclusiveMinimum": 0},
    "filter.sampled_data_margin": {"minimum": 0},
    "reference.max_speed": {"exclusiveMinimum": 0},
    "reference.max_acceleration": {"exclusiveMinimum": 0},
    "reference.dwell": {"exclusiveMinimum": 0},
    "planner.samples": {"minimum": 1}, "planner.max_samples": {"minimum": 1},
    "planner.connection_radius": {"exclusiveMinimum": 0}, "planner.clearance": {"minimum": 0},
    "planner.max_rounds": {"minimum": 1}, "planner.time_budget": {"exclusiveMinimum": 0},
    "simulation.dt": {"exclusiveMinimum": 0, "maximum": 0.02},
    "simulation.control_every": {"minimum": 1}, "simulation.log_every": {"minimum": 1},
    "disturbance.bound": {"minimum": 0},
    "wind.amplitude": {"minimum": 0}, "wind.start": {"minimum": 0}, "wind.end": {"minimum": 0},
    "wind.rise": {"exclusiveMinimum": 0}, "wind.period": {"exclusiveMinimum": 0},
    "wind.correlation_time": {"exclusiveMinimum": 0}, "wind.seed": {"minimum": 0},
}
#: Why a range is what it is (said in the error message).
_WHY = {
    "barrier.beta": "eq. 13",
    "barrier.a1": "eq. 13: a1 < 1, and a1 >= -1 so that h0 >= 0 implies ||r - r0|| <= epsilon",
    "simulation.dt": "coarser steps are too coarse for the 12-D model; default 0.001",
}
#: Numbers that may be ``inf`` (TOML's ``inf``).
_INF_OK = {"filter.thrust_max", "filter.torque_max", "wind.end", "vehicle.force_max"}

#: ``[vehicle] model``: the plants a scenario names, and the keys only one of them reads
#: (section -> keys); a scenario of the other model may not give them.
MODELS = ("quadrotor", "double_integrator")
_MODEL_ONLY = {
    "quadrotor": {"vehicle": {"inertia", "gravity"}, "tracker": {"kR", "kOmega"},
                  "filter": {"lambda_f", "thrust_min", "thrust_max", "torque_max"}},
    "double_integrator": {"vehicle": {"force_max"}},
}

#: Default δ of the filter per second of control period (FilterConfig.sampled_data_margin).
SAMPLED_DATA_MARGIN_RATE = 100.0

_WIND_KEYS = {
    "constant": {"kind", "amplitude", "direction"},
    "gust": {"kind", "amplitude", "direction", "start", "end", "rise"},
    "sinusoid": {"kind", "amplitude", "direction", "period", "phase"},
    "turbulence": {"kind", "amplitude", "correlation_time", "seed"},
    "worst_case": {"kind", "amplitude"},
}
_WIND_REQUIRED = {
    "constant": {"amplitude", "direction"},
    "gust": {"amplitude", "direction", "start", "end"},
    "sinusoid": {"amplitude", "direction", "period"},
    "turbulence": {"amplitude"},
    "worst_case": set(),
}

#: Region kinds: their keys and the keys each needs (``kind`` defaults to "box").
_REGION_KEYS = {
    "box": {"name", "kind", "labels", "lower", "upper"},
    "polytope": {"name", "kind", "labels", "A", "b"},
}
_REGION_REQUIRED = {"box": {"name", "lower", "upper"}, "polytope": {"name", "A", "b"}}

_TOP_KEYS = {
    "name", "specification", "duration", "seed", "workspace", "regions", "start", "barrier",
    "vehicle", "disturbance", "tracker", "filter", "reference", "planner", "simulation",
}
#: The order of the top-level keys in the schema and in written scenarios.
_TOP_ORDER = ("name", "specification", "duration", "seed", "workspace", "start", "regions", "barrier",
              "vehicle", "disturbance", "tracker", "filter", "reference", "planner", "simulation")
_TABLE_KEYS = {
    "workspace": {"lower", "upper"}, "start": {"position"}, "disturbance": {"bound", "wind"},
}

#: A scenario's name names its output folder (``out/<name>``): a safe file name only.
NAME_PATTERN = r"[A-Za-z0-9_][A-Za-z0-9_.-]*"
NAME_MAX_LENGTH = 100
_PROP_PATTERN = r"[a-z_][a-zA-Z0-9_]*"

# ----------------------------------------------------------------------------- checking


def _did_you_mean(word, choices) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to ``word``, or ''."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, sorted(choices), n=1, cutoff=0.6)
    if not close:
        close = [c for c in sorted(choices) if c.lower() == word.lower()]
    return f" (did you mean {close[0]!r}?)" if close else ""


def _check_keys(table: dict, known: set[str], where: str, *, elsewhere: dict | None = None) -> None:
    """Reject keys not in ``known``, suggesting the closest known key.

    ``elsewhere`` maps keys valid in a sibling form (another wind kind) to where they belong.
    """
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - known)
    if unknown:
        def hint(k):
            if elsewhere and k in elsewhere:
                return f" ({k!r} belongs to {elsewhere[k]})"
            return _did_you_mean(k, known)

        raise ScenarioError(
            f"{where}: unknown key{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(f'{k!r}{hint(k)}' for k in unknown)}; known keys are {', '.join(sorted(known))}"
        )


def _number(value, key: str, *, positive=False, nonneg=False, allow_inf=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{key} must be a number, got {value!r}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise ScenarioError(f"{key} must be finite, got {value!r}")
    if positive and not x > 0:
        raise ScenarioError(f"{key} must be > 0, got {value!r}")
    if nonneg and not x >= 0:
        raise ScenarioError(f"{key} must be >= 0, got {value!r}")
    return x


def _integer(value, key: str, *, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{key} must be an integer, got {value!r}")
    if minimum is not None and value < minimum:
        raise ScenarioError(f"{key} must be >= {minimum}, got {value!r}")
    return int(value)


def _range_text(rng: dict) -> str:
    lo = ("(", rng["exclusiveMinimum"]) if "exclusiveMinimum" in rng else ("[", rng.get("minimum"))
    hi = (")", rng["exclusiveMaximum"]) if "exclusiveMaximum" in rng else ("]", rng.get("maximum"))
    if lo[1] is not None and hi[1] is not None:
        return f"in {lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}"
    if lo[1] is not None:
        return f"{'>' if lo[0] == '(' else '>='} {lo[1]:g}"
    return f"{'<' if hi[0] == ')' else '<='} {hi[1]:g}"


def _in_range(x: float, rng: dict) -> bool:
    return not (("minimum" in rng and not x >= rng["minimum"])
                or ("exclusiveMinimum" in rng and not x > rng["exclusiveMinimum"])
                or ("maximum" in rng and not x <= rng["maximum"])
                or ("exclusiveMaximum" in rng and not x < rng["exclusiveMaximum"]))


def _ranged(value, key: str, rule: str, kind: str):
    """``value`` checked as a ``kind`` ("number" / "integer") in the range ``_RANGES[rule]``."""
    if kind == "integer":
        x = _integer(value, key)
    else:
        x = _number(value, key, allow_inf=rule in _INF_OK)
    rng = _RANGES.get(rule, {})
    if not _in_range(x, rng):
        why = f" ({_WHY[rule]})" if rule in _WHY else ""
        raise ScenarioError(f"{key} must be {_range_text(rng)}{why}, got {value!r}")
    return x


def _kind_of(rule: str, default) -> str:
    """The value type of a table key, from its default: number, integer, vector or auto-X."""
    if rule in _VALUE_TYPES:
        return ("auto-" if default == "auto" else "") + _VALUE_TYPES[rule]
    if isinstance(default, tuple):
        return "vector"
    if isinstance(default, int) and not isinstance(default, bool):
        return "integer"
    return "number"


def _value(value, section: str, key: str):
    """One key of a defaults section, checked against its type and range."""
    rule = f"{section}.{key}"
    kind = _kind_of(rule, _DEFAULTS[section][key])
    if kind == "vector":
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise ScenarioError(f"{rule} must be a list of 3 numbers, got {value!r}")
        return tuple(_ranged(v, f"{rule}[{i}]", rule, "number") for i, v in enumerate(value))
    if kind.startswith("auto-"):
        if value == "auto":
            return None
        if isinstance(value, str):
            raise ScenarioError(f'{rule} must be "auto" or a number, got {value!r}')
        kind = kind.removeprefix("auto-")
    if value is None:
        return None
    return _ranged(value, rule, rule, kind)


def _vector(value, key: str, n: int = 3, *, positive=False) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ScenarioError(f"{key} must be a list of {n} numbers, got {value!r}")
    return tuple(_number(v, f"{key}[{i}]", positive=positive) for i, v in enumerate(value))


def _string(value, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError(f"{key} must be a non-empty string, got {value!r}")
    return value


def _section(raw: dict, name: str) -> dict:
    """The ``[name]`` table with its defaults filled in, every key checked (None: derived later)."""
    defaults = _DEFAULTS[name]
    table = raw.get(name, {})
    _check_keys(table, set(defaults), f"[{name}]")
    merged = dict(defaults)
    merged.update(table)
    return {k: _value(v, name, k) for k, v in merged.items()}


def safe_name(text: str) -> str:
    """``text`` made a valid scenario name: other characters become '_', no leading '.'/'-'.

    Parameters
    ----------
    text : str
        Any text (e.g. a file stem).

    Returns
    -------
    str
        At most ``NAME_MAX_LENGTH`` characters matching ``NAME_PATTERN``; ``"scenario"`` if
        nothing is left.
    """
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", str(text)).lstrip(".-")[:NAME_MAX_LENGTH]
    return name or "scenario"


def check_name(name) -> str:
    """The scenario name, if it is a safe folder name (it names ``out/<name>``); else ScenarioError.

    Parameters
    ----------
    name : str
        The ``name`` key as read.

    Returns
    -------
    str
        ``name`` unchanged.
    """
    name = _string(name, "name")
    if len(name) > NAME_MAX_LENGTH or re.fullmatch(NAME_PATTERN, name) is None:
        raise ScenarioError(
            f"name {name!r} cannot name an output folder: use letters, digits, '_', '.' and '-' "
            f"only, not starting with '.' or '-', at most {NAME_MAX_LENGTH} characters "
            f"(e.g. name = {safe_name(name)!r})"
        )
    return name


def _choice(value, choices, key: str) -> str:
    if value not in choices:
        raise ScenarioError(
            f"{key} must be one of {', '.join(sorted(choices))}, got {value!r}{_did_you_mean(value, choices)}"
        )
    return value


def _parse_region(raw: dict, i: int) -> RegionConfig:
    where = f"regions[{i}]"
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a table ([[regions]]), got {raw!r}")
    if isinstance(raw.get("name"), str) and raw["name"].strip():
        where = f"region '{raw['name']}'"
    kind = raw.get("kind", "box")
    if kind not in _REGION_KEYS:
        raise ScenarioError(f"{where}: kind must be 'box' or 'polytope', got {kind!r}"
                            f"{_did_you_mean(kind, _REGION_KEYS)}")
    _check_keys(raw, _REGION_KEYS[kind], where)
    name = _string(raw.get("name"), f"{where}.name")
    labels = raw.get("labels", [name])
    if not isinstance(labels, list) or not all(isinstance(x, str) and x for x in labels):
        raise ScenarioError(f"{where}: labels must be a list of proposition names, got {labels!r}")
    for lab in labels:
        if not _is_prop_name(lab):
            raise ScenarioError(
                f"{where}: label {lab!r} is not a proposition name ({_PROP_PATTERN}); rename it"
            )
    match kind:
        case "box":
            if "lower" not in raw or "upper" not in raw:
                raise ScenarioError(f"{where}: a box needs 'lower' and 'upper' (3 numbers each)")
            lo = _vector(raw["lower"], f"{where}.lower")
            hi = _vector(raw["upper"], f"{where}.upper")
            if not all(a < b for a, b in zip(lo, hi)):
                raise ScenarioError(
                    f"{where}: lower {_fmt(lo)} must be below upper {_fmt(hi)} in every axis"
                )
            return RegionConfig(name=name, kind="box", labels=tuple(labels), lower=lo, upper=hi)
        case _:  # polytope
            A = raw.get("A")
            b = raw.get("b")
            if not isinstance(A, list) or not isinstance(b, list) or len(A) != len(b) or len(A) < 4:
                raise ScenarioError(
                    f"{where}: a polytope needs 'A' (a list of at least 4 rows of 3 numbers) and "
                    f"'b' (one number per row) describing A r <= b"
                )
            rows = tuple(_vector(row, f"{where}.A[{k}]") for k, row in enumerate(A))
            bs = tuple(_number(x, f"{where}.b[{k}]") for k, x in enumerate(b))
            return RegionConfig(name=name, kind="polytope", labels=tuple(labels), A=rows, b=bs)


def _wind_elsewhere(kind: str) -> dict[str, str]:
    """Keys of other wind kinds, and which kinds they belong to (for the unknown-key hint)."""
    other: dict[str, list[str]] = {}
    for k, keys in _WIND_KEYS.items():
        for key in keys - _WIND_KEYS[kind]:
            other.setdefault(key, []).append(k)
    return {key: " / ".join(sorted(ks)) + " winds" for key, ks in other.items()}


def _parse_wind(raw: dict, i: int, bound: float, seed: int) -> WindConfig:
    where = f"disturbance.wind[{i}]"
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a table ([[disturbance.wind]]), got {raw!r}")
    kind = _choice(raw.get("kind"), _WIND_KEYS, f"{where}.kind")
    _check_keys(raw, _WIND_KEYS[kind], f"{where} ({kind})", elsewhere=_wind_elsewhere(kind))
    missing = sorted(_WIND_REQUIRED[kind] - set(raw))
    if missing:
        raise ScenarioError(f"{where} ({kind}) needs {', '.join(missing)}")
    values: dict[str, Any] = {"kind": kind}
    values["amplitude"] = _ranged(raw.get("amplitude", bound), f"{where}.amplitude", "wind.amplitude", "number")
    if "direction" in raw:
        d = _vector(raw["direction"], f"{where}.direction")
        n = math.sqrt(sum(x * x for x in d))
        if n == 0:
            raise ScenarioError(f"{where}.direction must be a non-zero vector")
        values["direction"] = tuple(x / n for x in d)
    for k in ("start", "end", "rise", "period", "correlation_time", "phase"):
        if k in raw:
            values[k] = _ranged(raw[k], f"{where}.{k}", f"wind.{k}", "number")
    if values.get("start", 0.0) >= values.get("end", math.inf):
        raise ScenarioError(f"{where}: start must be before end")
    if kind == "gust" and 2 * values.get("rise", 2.0) > values["end"] - values["start"]:
        raise ScenarioError(f"{where}: 2 * rise must fit between start and end")
    values["seed"] = _ranged(raw.get("seed", seed), f"{where}.seed", "wind.seed", "integer")
    if values["amplitude"] > bound * math.sqrt(3) + 1e-12 and kind != "worst_case":
        raise ScenarioError(
            f"{where}.amplitude {values['amplitude']} exceeds what D = {{|d_i| <= {bound}}} can hold; "
            f"lower it or raise disturbance.bound"
        )
    return WindConfig(**values)


def _is_prop_name(s: str) -> bool:
    return re.fullmatch(_PROP_PATTERN, s) is not None


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:g}" for x in v) + "]"


def _table(raw: dict, name: str, default=None) -> dict:
    table = raw.get(name, default)
    if table is None:
        return None
    _check_keys(table, _TABLE_KEYS[name], f"[{name}]")
    return table


def from_dict(raw: dict, *, source: str = "scenario") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML table, checking every key.

    Parameters
    ----------
    raw : dict
        The TOML document as ``tomllib`` parses it.
    source : str
        Where it came from (a path, or ``"scenario"``); its stem is the default ``name``.

    Returns
    -------
    Scenario
        Every key checked, every default filled in.

    Raises
    ------
    ScenarioError
        Naming the key and the fix, for unknown keys (with the closest known one), bad types,
        non-finite numbers, out-of-range parameters, a name unusable as a folder name, regions
        outside the workspace, a start inside an obstacle, or a mission that names a
        proposition no region defines.
    """
    _check_keys(raw, _TOP_KEYS, source)
    name = check_name(raw["name"]) if "name" in raw else safe_name(Path(source).stem or "scenario")
    spec = _string(raw.get("specification", _TOP_DEFAULTS["specification"]), "specification")
    duration = _ranged(raw.get("duration", _TOP_DEFAULTS["duration"]), "duration", "duration", "number")
    seed = _ranged(raw.get("seed", _TOP_DEFAULTS["seed"]), "seed", "seed", "integer")

    ws = _table(raw, "workspace")
    if ws is None:
        raise ScenarioError("[workspace] is missing: give lower = [x, y, z] and upper = [x, y, z] in m")
    if "lower" not in ws or "upper" not in ws:
        raise ScenarioError("[workspace] needs both lower and upper")
    wlo, whi = _vector(ws["lower"], "workspace.lower"), _vector(ws["upper"], "workspace.upper")
    if not all(a < b for a, b in zip(wlo, whi)):
        raise ScenarioError(f"workspace: lower {_fmt(wlo)} must be below upper {_fmt(whi)} in every axis")
    workspace = Workspace(wlo, whi)

    raw_regions = raw.get("regions", [])
    if not isinstance(raw_regions, list):
        raise ScenarioError("regions must be an array of tables ([[regions]])")
    regions = tuple(_parse_region(r, i) for i, r in enumerate(raw_regions))
    names = [r.name for r in regions]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ScenarioError(f"region names must be unique; repeated: {', '.join(dup)}")

    st = _table(raw, "start")
    if st is None:
        raise ScenarioError("[start] is missing: give position = [x, y, z] (hovering at rest)")
    if "position" not in st:
        raise ScenarioError("[start] needs position = [x, y, z]")
    start = Start(_vector(st["position"], "start.position"))

    barrier = BarrierConfig(**_section(raw, "barrier"))
    vehicle = _parse_vehicle(raw)

    d = _table(raw, "disturbance", {"bound": 0.0})
    bound = _ranged(d.get("bound", 0.0), "disturbance.bound", "disturbance.bound", "number")
    raw_wind = d.get("wind", [])
    if not isinstance(raw_wind, list):
        raise ScenarioError("disturbance.wind must be an array of tables ([[disturbance.wind]])")
    disturbance = DisturbanceConfig(
        bound=bound, wind=tuple(_parse_wind(w, i, bound, seed) for i, w in enumerate(raw_wind))
    )

    tracker = TrackerConfig(**_section(raw, "tracker"))
    f = _section(raw, "filter")
    margin = f.pop("sampled_data_margin")
    filt = FilterConfig(**f)
    if vehicle.model == "quadrotor" and filt.thrust_max <= vehicle.mass * vehicle.gravity:
        raise ScenarioError(
            f"filter.thrust_max {filt.thrust_max} N cannot even hover the {vehicle.mass} kg vehicle "
            f"({vehicle.mass * vehicle.gravity:.2f} N); raise it"
        )
    reference = ReferenceConfig(**_section(raw, "reference"))
    planner = PlannerSection(**_section(raw, "planner"))
    simulation = SimulationConfig(**_section(raw, "simulation"))
    if simulation.log_every % simulation.control_every:
        raise ScenarioError(
            f"simulation.log_every ({simulation.log_every}) must be a multiple of "
            f"simulation.control_every ({simulation.control_every}); change one of them"
        )
    if margin is None:
        margin = SAMPLED_DATA_MARGIN_RATE * simulation.dt * simulation.control_every
    filt = dataclasses.replace(filt, sampled_data_margin=margin)

    scenario = Scenario(
        name=name, specification=spec, duration=duration, seed=seed, workspace=workspace,
        regions=regions, start=start, barrier=barrier, vehicle=vehicle, disturbance=disturbance,
        tracker=tracker, filter=filt, reference=reference, planner=planner, simulation=simulation,
    )
    _check_geometry(scenario)
    return scenario


def _parse_vehicle(raw: dict) -> VehicleConfig:
    """``[vehicle]`` with its model; keys only another model reads are rejected, in every section."""
    table = raw.get("vehicle", {})
    if not isinstance(table, dict):
        raise ScenarioError(f"[vehicle] must be a table, got {type(table).__name__}")
    model = _choice(table.get("model", "quadrotor"), MODELS, "vehicle.model")
    for other, sections in _MODEL_ONLY.items():
        if other == model:
            continue
        for name, keys in sections.items():
            given = raw.get(name, {})
            wrong = sorted(keys & set(given)) if isinstance(given, dict) else []
            if wrong:
                raise ScenarioError(
                    f"[{name}] {', '.join(wrong)}: {'apply' if len(wrong) > 1 else 'applies'} "
                    f"to vehicle.model = \"{other}\" only, not \"{model}\"; remove "
                    f"{'them' if len(wrong) > 1 else 'it'}")
    values = _section({"vehicle": {k: v for k, v in table.items() if k != "model"}}, "vehicle")
    return VehicleConfig(**values, model=model)


def _check_geometry(sc: Scenario) -> None:
    lo, hi = sc.workspace.lower, sc.workspace.upper
    for r in sc.regions:
        if r.kind == "box" and not all(l0 < b and a < h0 for a, b, l0, h0 in zip(r.lower, r.upper, lo, hi)):
            raise ScenarioError(
                f"region '{r.name}' {_fmt(r.lower)}–{_fmt(r.upper)} lies outside the workspace "
                f"{_fmt(lo)}–{_fmt(hi)}; move it inside"
            )
    p = sc.start.position
    if not all(a <= x <= b for a, x, b in zip(lo, p, hi)):
        raise ScenarioError(f"start.position {_fmt(p)} is outside the workspace {_fmt(lo)}–{_fmt(hi)}")
    for r in sc.regions:
        if "obstacle" in r.labels and r.contains(p):
            raise ScenarioError(
                f"start.position {_fmt(p)} is inside obstacle '{r.name}'; move the start or shrink the region"
            )


def check_specification(sc: Scenario):
    """Parse the mission and check that every proposition it names is some region's label.

    Returns the parsed formula. Raises ScenarioError naming the unknown proposition.

    Parameters
    ----------
    sc : Scenario
        Its ``specification`` and regions are read.

    Returns
    -------
    barrierplan.ltl.syntax.Formula
        The parsed mission.
    """
    from barrierplan import ltl

    try:
        formula = ltl.parse(sc.specification)
    except SpecSyntaxError as exc:
        raise ScenarioError(f"specification does not parse: {exc}") from None
    except SpecError as exc:
        raise ScenarioError(f"specification: {exc}") from None
    unknown = sorted(ltl.propositions(formula) - sc.propositions)
    if unknown:
        raise ScenarioError(
            f"specification names {', '.join(map(repr, unknown))}, which no region defines; "
            f"add a [[regions]] table with labels = [{', '.join(map(repr, unknown))}] or fix the "
            f"mission (defined propositions: {', '.join(sorted(sc.propositions)) or 'none'})"
        )
    return formula


# ----------------------------------------------------------------------------- static checks


def _support(region: RegionConfig, a: np.ndarray) -> float:
    """max a·r over the region (a box in closed form, a polytope by a linear program)."""
    if region.kind == "box":
        return float(np.sum(np.maximum(a * np.asarray(region.lower), a * np.asarray(region.upper))))
    from scipy.optimize import linprog

    res = linprog(-a, A_ub=np.asarray(region.A), b_ub=np.asarray(region.b), bounds=[(None, None)] * 3,
                  method="highs")
    return float(-res.fun) if res.status == 0 else math.inf


def _faces(region: RegionConfig) -> tuple[np.ndarray, np.ndarray]:
    if region.kind == "box":
        eye = np.eye(3)
        return np.vstack([eye, -eye]), np.concatenate([region.upper, -np.asarray(region.lower)])
    return np.asarray(region.A, float), np.asarray(region.b, float)


def _inside(inner: RegionConfig, outer: RegionConfig) -> bool:
    """Whether ``inner`` lies wholly inside ``outer`` (every face of outer bounds inner)."""
    A, b = _faces(outer)
    return all(_support(inner, a) <= bk + 1e-12 for a, bk in zip(A, b))


def _inscribed_radius(region: RegionConfig, weights) -> float:
    """The radius of the largest ball of the weighted norm ||e||_W inside the region."""
    w = np.asarray(weights, float)
    if region.kind == "box":
        return float(np.min((np.asarray(region.upper) - np.asarray(region.lower)) / 2 * np.sqrt(w)))
    from scipy.optimize import linprog

    A, b = _faces(region)
    scale = np.linalg.norm(A / np.sqrt(w), axis=1)  # the ball's support along each face normal
    res = linprog([0, 0, 0, -1], A_ub=np.hstack([A, scale[:, None]]), b_ub=b,
                  bounds=[(None, None)] * 3 + [(0, None)], method="highs")
    return float(-res.fun) if res.status == 0 else math.inf


def targets(sc: Scenario) -> tuple[RegionConfig, ...]:
    """The regions a mission can ask to visit: a proposition of the mission names them, and

    Parameters
    ----------
    sc : Scenario
        Its mission and regions are read.

    Returns
    -------
    tuple of RegionConfig
        In file order.
    """
    from barrierplan import ltl

    try:
        props = ltl.propositions(ltl.parse(sc.specification))
    except (SpecError, SpecSyntaxError):
        return ()
    keep_out = {"obstacle"} | set(sc.forbidden)
    return tuple(r for r in sc.regions
                 if set(r.labels) & (props - keep_out) and not keep_out & set(r.labels))


def static_warnings(sc: Scenario) -> list[str]:
    """What makes a target hard or impossible to visit, found before planning (one line each).

    * a target lying wholly inside an obstacle (as the vehicle's body meets it): no flight
      can be inside it without touching the obstacle;
    * a target in which the ε-ball of the barrier (weighted norm) does not fit: no tube fits
      inside it, so a visit is never certain (the planner may then answer "geometry").

    Parameters
    ----------
    sc : Scenario
        Its targets, obstacles (grown by the arm radius), ε and W are read.

    Returns
    -------
    list of str
        One warning per problem; empty when none.
    """
    out = []
    obstacles = [r for r in sc.body_regions if "obstacle" in r.labels]
    eps = sc.barrier.epsilon
    for t in targets(sc):
        for o in obstacles:
            if _inside(t, o):
                grown = " (grown by vehicle.arm_radius)" if sc.vehicle.arm_radius else ""
                out.append(f"target '{t.name}' lies wholly inside obstacle '{o.name}'{grown}: it can "
                           f"never be visited without touching the obstacle; move it or shrink '{o.name}'")
                break
        radius = _inscribed_radius(t, sc.barrier.norm_weights)
        if radius < eps * (1 - 1e-12):
            if t.kind == "box":
                w = np.asarray(sc.barrier.norm_weights)
                need = 2 * eps / np.sqrt(w)
                size = np.asarray(t.upper) - np.asarray(t.lower)
                ax = int(np.argmin(size / need))
                out.append(f"target '{t.name}' is {size[ax]:g} m wide in {'xyz'[ax]}, narrower than the "
                           f"epsilon-ball ({need[ax]:g} m across at barrier.epsilon = {eps:g}): no tube "
                           f"fits inside it, so a visit is never certain; widen it or lower barrier.epsilon")
            else:
                out.append(f"target '{t.name}' holds no epsilon-ball (the largest inside has radius "
                           f"{radius:.3g} < barrier.epsilon = {eps:g}): no tube fits inside it, so a "
                           f"visit is never certain; enlarge it or lower barrier.epsilon")
    return out


def check_flyable(sc: Scenario) -> None:
    """Raise ScenarioError if the hybrid controller (``run``, ``campaign``) cannot fly these regions.

    Asks :func:`barrierplan.controllers.hybrid.build_supervisor` itself, on a one-state
    abstraction, so that what it rejects (polytope regions, too many propositions) is found
    before planning rather than after.

    Parameters
    ----------
    sc : Scenario
        Its regions, as the vehicle's body meets them, are read.
    """
    from barrierplan.controllers.hybrid import build_supervisor
    from barrierplan.errors import TransitionSystemError

    system = {"states": ["s"], "inputs": ["u"], "transitions": [["s", "u", "s"]], "initial": ["s"],
              "labels": {"s": [[]]}}
    policy = {"memory": ["m"], "initial_memory": "m", "decide": [["m", "s", "u", "m"]], "observe": []}
    legs = {"r_from": np.zeros((1, 3)), "r_to": np.zeros((1, 3)), "duration": np.ones(1)}
    try:
        build_supervisor(system, legs, policy, sc.body_regions)
    except TransitionSystemError as exc:
        polytopes = [r.name for r in sc.regions if r.kind != "box"]
        what = (f"region{'s' if len(polytopes) > 1 else ''} {', '.join(map(repr, polytopes))} "
                f"{'are polytopes' if len(polytopes) > 1 else 'is a polytope'}, and " if polytopes else "")
        raise ScenarioError(
            f"{what}the hybrid controller that run and campaign fly cannot use this map ({exc}); "
            + ("give those regions as boxes (kind = \"box\", lower, upper), or fly a route with "
               "`barrierplan fly`" if polytopes else "simplify the map")
        ) from None


# ----------------------------------------------------------------------------- reading


def _decode(data: bytes | str, where: str) -> str:
    """Text of a scenario: UTF-8, with or without a byte-order mark."""
    if isinstance(data, bytes):
        try:
            data = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{where} is not UTF-8 text ({exc}); save it as UTF-8") from None
    return data.removeprefix("\ufeff")


def load(path: str | Path) -> Scenario:
    """Read a scenario TOML file (UTF-8, a byte-order mark allowed).

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.toml`` file; its stem is the default ``name``.

    Returns
    -------
    Scenario
        As :func:`from_dict` builds it.

    Raises
    ------
    barrierplan.errors.ScenarioError
        The file is missing, unreadable, not UTF-8, not TOML, or not a valid scenario.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"scenario file {str(path)!r} does not exist") from None
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario file {str(path)!r}: {exc}") from None
    text = _decode(data, f"scenario file {str(path)!r}")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return from_dict(raw, source=str(path))


def loads(text: str | bytes, *, source: str = "scenario") -> Scenario:
    """Read a scenario from TOML text (a byte-order mark allowed); ``source`` names it in errors.

    Parameters
    ----------
    text : str or bytes
        TOML text (bytes: UTF-8).
    source : str
        Names the text in errors; its stem is the default ``name``.

    Returns
    -------
    Scenario
        As :func:`from_dict` builds it.
    """
    text = _decode(text, source)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        prefix = "" if source == "scenario" else f"{source}: "
        raise ScenarioError(f"{prefix}not valid TOML: {exc}") from None
    return from_dict(raw, source=source)


# ----------------------------------------------------------------------------- schema


def json_schema() -> dict:
    """A JSON Schema (draft 2020-12) of the scenario format, generated from the loader's tables.

    Editors validate TOML against it (e.g. Taplo's ``#:schema`` directive). It states the keys,
    types, defaults and ranges the loader checks one key at a time; checks that relate keys
    (regions inside the workspace, ``thrust_max`` above the weight, the mission's
    propositions) are the loader's alone.

    Returns
    -------
    dict
        The schema, JSON-ready.
    """
    def number(rule: str, kind: str = "number") -> dict:
        s: dict[str, Any] = {"type": kind}
        s.update(_RANGES.get(rule, {}))
        return s

    def vector(rule: str | None = None) -> dict:
        return {"type": "array", "items": number(rule) if rule else {"type": "number"},
                "minItems": 3, "maxItems": 3}

    def section(name: str) -> dict:
        props: dict[str, Any] = {}
        for key, default in _DEFAULTS[name].items():
            rule = f"{name}.{key}"
            kind = _kind_of(rule, default)
            if kind == "vector":
                s = vector(rule)
                s["default"] = list(default)
            elif kind.startswith("auto-"):
                s = {"anyOf": [{"const": "auto"}, number(rule, kind.removeprefix("auto-"))],
                     "default": "auto"}
            else:
                s = number(rule, kind)
                if default is not None and math.isfinite(default):
                    s["default"] = default
                elif default is not None:
                    s["description"] = "default: inf (unbounded)"
                elif rule == "filter.sampled_data_margin":
                    s["description"] = (f"default: {SAMPLED_DATA_MARGIN_RATE:g}/s times the "
                                        "control period (simulation.dt * simulation.control_every)")
            props[key] = s
        return {"type": "object", "properties": props, "additionalProperties": False}

    wind_types = {f.name: f for f in fields(WindConfig)}

    def wind_key(key: str) -> dict:
        if key == "kind":
            return {"enum": sorted(_WIND_KEYS)}
        if key == "direction":
            return vector()
        kind = "integer" if wind_types[key].type in (int, "int") else "number"
        s = number(f"wind.{key}", kind)
        default = wind_types[key].default
        if key == "seed":
            s["description"] = "default: the scenario's seed"
        elif key == "amplitude":
            s["description"] = "N; default (worst_case): disturbance.bound"
        elif default is not dataclasses.MISSING and math.isfinite(default):
            s["default"] = default
        return s

    winds = []
    for kind, keys in sorted(_WIND_KEYS.items()):
        winds.append({
            "if": {"properties": {"kind": {"const": kind}}, "required": ["kind"]},
            "then": {"properties": {k: wind_key(k) for k in sorted(keys)},
                     "required": sorted({"kind"} | _WIND_REQUIRED[kind]), "additionalProperties": False},
        })
    region_keys = {
        "name": {"type": "string", "minLength": 1},
        "labels": {"type": "array", "items": {"type": "string", "pattern": f"^{_PROP_PATTERN}$"},
                   "description": "propositions true inside (default: [name]); 'obstacle' marks an obstacle"},
        "lower": vector(), "upper": vector(),
        "A": {"type": "array", "items": vector(), "minItems": 4},
        "b": {"type": "array", "items": {"type": "number"}, "minItems": 4},
    }

    def region_form(kind: str) -> dict:
        props = {k: ({"const": kind} if k == "kind" else region_keys[k]) for k in sorted(_REGION_KEYS[kind])}
        return {"properties": props, "required": sorted(_REGION_REQUIRED[kind]), "additionalProperties": False}

    region = {"type": "object", "properties": {"kind": {"enum": sorted(_REGION_KEYS), "default": "box"}},
              "if": {"properties": {"kind": {"const": "polytope"}}, "required": ["kind"]},
              "then": region_form("polytope"), "else": region_form("box")}

    props: dict[str, Any] = {
        "name": {"type": "string", "pattern": f"^{NAME_PATTERN}$", "maxLength": NAME_MAX_LENGTH,
                 "description": "names the output folder out/<name> (default: the file's stem)"},
        "specification": {"type": "string", "minLength": 1, "default": _TOP_DEFAULTS["specification"],
                          "description": "the LTL\\X mission, in Spot's syntax without X"},
        "duration": {**number("duration"), "default": _TOP_DEFAULTS["duration"]},
        "seed": {**number("seed", "integer"), "default": _TOP_DEFAULTS["seed"]},
        "workspace": {"type": "object", "properties": {"lower": vector(), "upper": vector()},
                      "required": ["lower", "upper"], "additionalProperties": False},
        "regions": {"type": "array", "items": {"$ref": "#/$defs/region"}},
        "start": {"type": "object", "properties": {"position": vector()}, "required": ["position"],
                  "additionalProperties": False},
        "disturbance": {"type": "object", "additionalProperties": False, "properties": {
            "bound": {**number("disturbance.bound"), "default": 0.0},
            "wind": {"type": "array", "items": {"$ref": "#/$defs/wind"}}}},
    }
    for name in _DEFAULTS:
        props[name] = section(name)
    props["vehicle"]["properties"] = {
        "model": {"enum": list(MODELS), "default": "quadrotor",
                  "description": "the plant; inertia and gravity, [tracker] kR/kOmega and [filter] "
                                 "lambda_f/thrust/torque keys are the quadrotor's, force_max (N per "
                                 "axis) the double integrator's"},
        **props["vehicle"]["properties"]}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "barrierplan scenario",
        "description": "A barrierplan scenario (TOML): the map, the mission, the vehicle, the barrier, "
                       "the wind and the knobs of planning and simulation.",
        "type": "object",
        "properties": {k: props[k] for k in _TOP_ORDER},
        "required": ["workspace", "start"],
        "additionalProperties": False,
        "$defs": {
            "region": region,
            "wind": {"type": "object", "required": ["kind"],
                     "properties": {"kind": {"enum": sorted(_WIND_KEYS)}}, "allOf": winds},
        },
    }


# ----------------------------------------------------------------------------- writing


def to_dict(sc: Scenario) -> dict:
    """The scenario as a TOML-ready table with every default filled in (TOML writes ``inf``).

    Parameters
    ----------
    sc : Scenario
        The scenario to write.

    Returns
    -------
    dict
        TOML-ready; ``"auto"`` for a planner value left to the planner, None entries dropped.
    """

    def clean(x):
        if isinstance(x, tuple):
            return [clean(v) for v in x]
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items() if v is not None}
        return x

    out: dict[str, Any] = {
        "name": sc.name, "specification": sc.specification, "duration": sc.duration,
        "seed": sc.seed,
        "workspace": clean(asdict(sc.workspace)),
        "start": clean(asdict(sc.start)),
    }
    regions = []
    for r in sc.regions:
        d = {"name": r.name, "kind": r.kind, "labels": list(r.labels)}
        if r.kind == "box":
            d.update(lower=list(r.lower), upper=list(r.upper))
        else:
            d.update(A=[list(row) for row in r.A], b=list(r.b))
        regions.append(d)
    out["regions"] = regions
    for sec in ("barrier", "vehicle", "tracker", "filter", "reference", "simulation"):
        out[sec] = clean(asdict(getattr(sc, sec)))
    # the keys only the other model reads are not written (the loader would refuse them)
    for other, sections in _MODEL_ONLY.items():
        if other != sc.vehicle.model:
            for name, keys in sections.items():
                out[name] = {k: v for k, v in out[name].items() if k not in keys}
    out["planner"] = {k: "auto" if v is None else v for k, v in asdict(sc.planner).items()}
    winds = []
    for w in sc.disturbance.wind:
        keys = _WIND_KEYS[w.kind]
        winds.append(clean({f.name: getattr(w, f.name) for f in fields(w) if f.name in keys}))
    out["disturbance"] = {"bound": sc.disturbance.bound, "wind": winds}
    return out


def dumps(sc: Scenario) -> str:
    """Return the scenario as TOML text, every default filled in (the ``scenario.toml`` of a run).

    Parameters
    ----------
    sc : Scenario
        The scenario to write.

    Returns
    -------
    str
        TOML that :func:`loads` reads back to an equal scenario.
    """
    import tomli_w

    return tomli_w.dumps(to_dict(sc), indent=0).replace(",\n", ", ").replace("[\n", "[").replace(", ]", "]")


def save(sc: Scenario, path: str | Path) -> None:
    """Write the scenario as TOML (:func:`dumps`) to ``path``, UTF-8.

    Parameters
    ----------
    sc : Scenario
        The scenario to write.
    path : str or pathlib.Path
        The file to (over)write.
    """
    Path(path).write_text(dumps(sc), encoding="utf-8")


# ----------------------------------------------------------------------------- built-in

BUILTIN_TOML = """\
# barrierplan's built-in scenario: the paper's Section IV surveillance mission.
# Four obstacles and three targets in a 40 m x 40 m x 15 m workspace, placed so that the
# straight line between any two targets is blocked; Table I; D = {|d_i| <= 30 N}; a 30 N gust
# from the east between t = 60 s and 80 s on top of light turbulence; 300 s of flight.
name = "paper"
specification = "G !obstacle & GF t1 & GF t2 & GF t3"
duration = 300.0
seed = 0

[workspace]
lower = [0.0, 0.0, 0.0]
upper = [40.0, 40.0, 15.0]

[[regions]]
name = "o1"
kind = "box"
lower = [10.0, 10.0, 0.0]
upper = [14.0, 30.0, 15.0]
labels = ["obstacle"]

[[regions]]
name = "o2"
kind = "box"
lower = [20.0, 32.0, 0.0]
upper = [30.0, 40.0, 15.0]
labels = ["obstacle"]

[[regions]]
name = "o3"
kind = "box"
lower = [24.0, 16.0, 0.0]
upper = [40.0, 20.0, 15.0]
labels = ["obstacle"]

[[regions]]
name = "o4"
kind = "box"
lower = [18.0, 0.0, 0.0]
upper = [22.0, 10.0, 15.0]
labels = ["obstacle"]

[[regions]]
name = "t1"
kind = "box"
lower = [2.0, 32.0, 2.0]
upper = [8.0, 38.0, 8.0]

[[regions]]
name = "t2"
kind = "box"
lower = [32.0, 32.0, 2.0]
upper = [38.0, 38.0, 8.0]

[[regions]]
name = "t3"
kind = "box"
lower = [32.0, 2.0, 2.0]
upper = [38.0, 8.0, 8.0]

[start]
position = [2.0, 2.0, 5.0]

[barrier]
epsilon = 2.0
beta = 0.05
a1 = 0.25
a2 = 2.0
a3 = -2.0
gamma1 = 1.5
gamma2 = 4.5
norm_weights = [1.0, 1.0, 1.0]

[vehicle]
mass = 5.0
inertia = [0.01, 0.01, 0.01]
gravity = 9.81

[disturbance]
bound = 30.0

[[disturbance.wind]]
kind = "turbulence"
amplitude = 3.0
correlation_time = 2.0
seed = 0

[[disturbance.wind]]
kind = "gust"
start = 60.0
end = 80.0
direction = [-1.0, 0.0, 0.0]
amplitude = 30.0
rise = 2.0
"""


def builtin() -> Scenario:
    """The built-in scenario reproducing the paper's Section IV (see ``BUILTIN_TOML``).

    Returns
    -------
    Scenario
        Named ``paper``.
    """
    return from_dict(tomllib.loads(BUILTIN_TOML), source="paper")


__all__ = [
    "Scenario", "Workspace", "RegionConfig", "Start", "BarrierConfig", "VehicleConfig", "WindConfig",
    "DisturbanceConfig", "TrackerConfig", "FilterConfig", "ReferenceConfig", "PlannerSection",
    "SimulationConfig", "from_dict", "load", "loads", "dumps", "save", "to_dict", "builtin",
    "check_specification", "check_name", "safe_name", "static_warnings", "check_flyable",
    "targets", "json_schema",
]
