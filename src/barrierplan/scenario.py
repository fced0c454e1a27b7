"""Scenarios: TOML → frozen dataclasses, every key checked, every default written back.

A scenario is what a user writes (CONTRACTS.md, "Scenarios (TOML)"): the workspace, the
regions and their propositions, the LTL\\X mission, the vehicle (Table I), the barrier
(eqs. 13–14, Table I), the disturbance set D and the wind actually applied, and the knobs of
the tracker, the safety filter, the reference profile, the planner and the simulator.
Unknown keys are rejected with the list of known ones; every number is checked to be finite
and in range, and the message names the key and the fix.

``builtin()`` is the scenario that reproduces the paper's Section IV. The paper gives Table I,
ε, the 30 N disturbance bound and the 60–80 s gust, but not the environment's coordinates,
the weighted norm, λ_f, the tracker's gains or the wind profile: those are our choices,
written down here (DESIGN.md, "Where the paper is silent").
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from barrierplan.errors import ScenarioError, SpecError, SpecSyntaxError

# ----------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class Workspace:
    lower: tuple[float, float, float]
    upper: tuple[float, float, float]


@dataclass(frozen=True)
class RegionSpec:
    """A named region. ``kind = "box"`` uses lower/upper; ``kind = "polytope"`` uses A r <= b."""

    name: str
    kind: str
    labels: tuple[str, ...]
    lower: tuple[float, float, float] | None = None
    upper: tuple[float, float, float] | None = None
    A: tuple[tuple[float, float, float], ...] | None = None
    b: tuple[float, ...] | None = None

    def contains_points(self, points) -> np.ndarray:
        """Which of ``points`` (N, 3) lie in the closed region (boundary included): (N,) bool."""
        pts = np.asarray(points, float).reshape(-1, 3)
        match self.kind:
            case "box":
                return np.all((pts >= np.asarray(self.lower)) & (pts <= np.asarray(self.upper)), axis=1)
            case "polytope":
                return np.all(pts @ np.asarray(self.A).T <= np.asarray(self.b), axis=1)
            case _:
                raise ScenarioError(f"region '{self.name}': unknown kind {self.kind!r}")

    def contains(self, p) -> bool:
        return bool(self.contains_points(p)[0])

    def grown(self, margin: float) -> RegionSpec:
        """The region grown by ``margin`` m: a box per axis, a polytope's faces moved out.

        Both contain every point within ``margin`` of the region (the body of a vehicle of
        that arm radius touches the region only if its position is in the grown one).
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
    position: tuple[float, float, float]


@dataclass(frozen=True)
class BarrierSpec:
    epsilon: float
    beta: float
    a1: float
    a2: float
    a3: float
    gamma1: float
    gamma2: float
    norm_weights: tuple[float, float, float]


@dataclass(frozen=True)
class VehicleSpec:
    """The airframe (Table I) and its size.

    ``arm_radius`` (m) is how far the body reaches beyond its position: obstacles are grown
    by it in planning, in the tubes' labels and in every check of the flight (0: a point).
    """

    mass: float
    inertia: tuple[float, float, float]
    gravity: float
    arm_radius: float = 0.0


@dataclass(frozen=True)
class WindSpec:
    """One wind profile; the profiles add up and the sum is clipped to D."""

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
class DisturbanceSpec:
    bound: float
    wind: tuple[WindSpec, ...]


@dataclass(frozen=True)
class TrackerSpec:
    """Gains of the geometric SE(3) tracker (Lee, Leok & McClamroch 2010)."""

    kx: float
    kv: float
    kR: float
    kOmega: float


@dataclass(frozen=True)
class FilterSpec:
    r"""The CBF-QP of Section IV; ``lambda_f`` weighs thrust against torque changes.

    ``sampled_data_margin`` is δ >= 0 in :math:`\gamma_2 h_1 + \min_{d\in D}\mathcal{L}h_1 \ge \delta`
    (0 is the paper's QP). The QP holds at the control updates only; between them u and the
    worst-case wind are held, and under the worst-case wind h0 then dips to about −5e-4 at a
    1 ms period with δ = 0 (the dip halves with the period). The default, 100/s times the
    control period (0.1 at 1 ms), keeps it positive (measured in tests and the README).
    """

    lambda_f: float
    thrust_min: float
    thrust_max: float
    torque_max: float
    sampled_data_margin: float = 0.0


@dataclass(frozen=True)
class ReferenceSpec:
    """Limits of the reference r0(t) along a leg, and the hold time in an invariance state."""

    max_speed: float
    max_acceleration: float
    dwell: float


@dataclass(frozen=True)
class PlannerSpec:
    """The sampling planner's budget and geometry (``"auto"`` in TOML is None here).

    ``samples`` (first round), ``max_samples`` and ``connection_radius`` (weighted m) default
    to values derived from the free volume, ε and the clearance (see
    ``barrierplan.abstraction.planner.PlannerConfig``); ``clearance`` (m) is kept from
    obstacles and the workspace boundary on top of ε; ``time_budget`` (s) is wall time.
    """

    samples: int | None
    max_samples: int | None
    connection_radius: float | None
    clearance: float
    max_rounds: int
    time_budget: float


@dataclass(frozen=True)
class SimulationSpec:
    dt: float
    control_every: int
    log_every: int


@dataclass(frozen=True)
class Scenario:
    name: str
    specification: str
    duration: float
    seed: int
    workspace: Workspace
    regions: tuple[RegionSpec, ...]
    start: Start
    barrier: BarrierSpec
    vehicle: VehicleSpec
    disturbance: DisturbanceSpec
    tracker: TrackerSpec
    filter: FilterSpec
    reference: ReferenceSpec
    planner: PlannerSpec
    simulation: SimulationSpec

    def region(self, name: str) -> RegionSpec:
        for r in self.regions:
            if r.name == name:
                return r
        raise ScenarioError(f"no region named {name!r}; regions are {[r.name for r in self.regions]}")

    def regions_with(self, proposition: str) -> tuple[RegionSpec, ...]:
        return tuple(r for r in self.regions if proposition in r.labels)

    @property
    def body_regions(self) -> tuple[RegionSpec, ...]:
        """The regions as the vehicle's body meets them (one rule for planning and checks).

        Obstacles (regions labelled ``obstacle``) and every region carrying a proposition the
        mission forbids (``G !p``) grow by ``[vehicle] arm_radius``; the others are as given.
        """
        a = self.vehicle.arm_radius
        if a == 0:
            return self.regions
        keep_out = {"obstacle"} | set(self.forbidden)
        return tuple(r.grown(a) if keep_out & set(r.labels) else r for r in self.regions)

    @property
    def forbidden(self) -> frozenset[str]:
        """Propositions the mission forbids everywhere (top-level ``G !p``); empty if unparsable."""
        from barrierplan import spec as ltl
        from barrierplan.abstraction.planner import forbidden_propositions

        try:
            return forbidden_propositions(ltl.parse(self.specification))
        except (SpecError, SpecSyntaxError):
            return frozenset()

    def labels_at(self, p) -> frozenset[str]:
        """The propositions true at position ``p`` (h_X of Section II-C)."""
        return frozenset(lab for r in self.regions if r.contains(p) for lab in r.labels)

    @property
    def propositions(self) -> frozenset[str]:
        return frozenset(lab for r in self.regions for lab in r.labels)


# ----------------------------------------------------------------------------- defaults

_DEFAULTS: dict[str, dict[str, Any]] = {
    "barrier": dict(
        epsilon=2.0, beta=0.05, a1=0.25, a2=2.0, a3=-2.0, gamma1=1.5, gamma2=4.5,
        norm_weights=(1.0, 1.0, 1.0),
    ),
    "vehicle": dict(mass=5.0, inertia=(0.01, 0.01, 0.01), gravity=9.81, arm_radius=0.0),
    # Gains chosen so that the nominal tracker alone is adequate in calm air but a 30 N gust
    # pushes it ~3 m off, out of the 2 m ε-tube (the paper's Fig. 6 situation).
    "tracker": dict(kx=10.0, kv=14.0, kR=4.0, kOmega=0.36),
    # λ_f = 1 weighs a 1 N thrust change like a 1 N m torque change; thrust/torque limits are
    # infinite by default, as in the paper (its barrier conditions assume unbounded input).
    # sampled_data_margin None: 100/s times the control period (FilterSpec).
    "filter": dict(lambda_f=1.0, thrust_min=0.0, thrust_max=math.inf, torque_max=math.inf,
                   sampled_data_margin=None),
    "reference": dict(max_speed=4.0, max_acceleration=2.0, dwell=1.0),
    "planner": dict(
        samples="auto", max_samples="auto", connection_radius="auto", clearance=0.25,
        max_rounds=30, time_budget=60.0,
    ),
    "simulation": dict(dt=1e-3, control_every=1, log_every=10),
}

#: Default δ of the filter per second of control period (FilterSpec.sampled_data_margin).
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

_TOP_KEYS = {
    "name", "specification", "duration", "seed", "workspace", "regions", "start", "barrier",
    "vehicle", "disturbance", "tracker", "filter", "reference", "planner", "simulation",
}

# ----------------------------------------------------------------------------- checking


def _check_keys(table: dict, known: set[str], where: str) -> None:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - known)
    if unknown:
        raise ScenarioError(
            f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"known keys are {', '.join(sorted(known))}"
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


def _auto(value, key: str, parse, **checks):
    """``"auto"`` (the planner derives it) as None, else ``parse(value, key, **checks)``."""
    if value == "auto":
        return None
    if isinstance(value, str):
        raise ScenarioError(f'{key} must be "auto" or a number, got {value!r}')
    return parse(value, key, **checks)


def _vector(value, key: str, n: int = 3, *, positive=False) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ScenarioError(f"{key} must be a list of {n} numbers, got {value!r}")
    return tuple(_number(v, f"{key}[{i}]", positive=positive) for i, v in enumerate(value))


def _string(value, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError(f"{key} must be a non-empty string, got {value!r}")
    return value


def _section(raw: dict, name: str, defaults: dict) -> dict:
    table = raw.get(name, {})
    _check_keys(table, set(defaults), f"[{name}]")
    merged = dict(defaults)
    merged.update(table)
    return merged


def _parse_region(raw: dict, i: int) -> RegionSpec:
    where = f"regions[{i}]"
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a table ([[regions]]), got {raw!r}")
    name = _string(raw.get("name"), f"{where}.name")
    where = f"region '{name}'"
    kind = raw.get("kind", "box")
    labels = raw.get("labels", [name])
    if not isinstance(labels, list) or not all(isinstance(x, str) and x for x in labels):
        raise ScenarioError(f"{where}: labels must be a list of proposition names, got {labels!r}")
    for lab in labels:
        if not _is_prop_name(lab):
            raise ScenarioError(
                f"{where}: label {lab!r} is not a proposition name ([a-z_][a-zA-Z0-9_]*); rename it"
            )
    match kind:
        case "box":
            _check_keys(raw, {"name", "kind", "labels", "lower", "upper"}, where)
            if "lower" not in raw or "upper" not in raw:
                raise ScenarioError(f"{where}: a box needs 'lower' and 'upper' (3 numbers each)")
            lo = _vector(raw["lower"], f"{where}.lower")
            hi = _vector(raw["upper"], f"{where}.upper")
            if not all(a < b for a, b in zip(lo, hi)):
                raise ScenarioError(
                    f"{where}: lower {_fmt(lo)} must be below upper {_fmt(hi)} in every axis"
                )
            return RegionSpec(name=name, kind="box", labels=tuple(labels), lower=lo, upper=hi)
        case "polytope":
            _check_keys(raw, {"name", "kind", "labels", "A", "b"}, where)
            A = raw.get("A")
            b = raw.get("b")
            if not isinstance(A, list) or not isinstance(b, list) or len(A) != len(b) or len(A) < 4:
                raise ScenarioError(
                    f"{where}: a polytope needs 'A' (a list of at least 4 rows of 3 numbers) and "
                    f"'b' (one number per row) describing A r <= b"
                )
            rows = tuple(_vector(row, f"{where}.A[{k}]") for k, row in enumerate(A))
            bs = tuple(_number(x, f"{where}.b[{k}]") for k, x in enumerate(b))
            return RegionSpec(name=name, kind="polytope", labels=tuple(labels), A=rows, b=bs)
        case _:
            raise ScenarioError(f"{where}: kind must be 'box' or 'polytope', got {kind!r}")


def _parse_wind(raw: dict, i: int, bound: float, seed: int) -> WindSpec:
    where = f"disturbance.wind[{i}]"
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a table ([[disturbance.wind]]), got {raw!r}")
    kind = raw.get("kind")
    if kind not in _WIND_KEYS:
        raise ScenarioError(
            f"{where}.kind must be one of {', '.join(sorted(_WIND_KEYS))}, got {kind!r}"
        )
    _check_keys(raw, _WIND_KEYS[kind], f"{where} ({kind})")
    missing = sorted(_WIND_REQUIRED[kind] - set(raw))
    if missing:
        raise ScenarioError(f"{where} ({kind}) needs {', '.join(missing)}")
    values: dict[str, Any] = {"kind": kind}
    values["amplitude"] = _number(raw.get("amplitude", bound), f"{where}.amplitude", nonneg=True)
    if "direction" in raw:
        d = _vector(raw["direction"], f"{where}.direction")
        n = math.sqrt(sum(x * x for x in d))
        if n == 0:
            raise ScenarioError(f"{where}.direction must be a non-zero vector")
        values["direction"] = tuple(x / n for x in d)
    for k in ("start", "end"):
        if k in raw:
            values[k] = _number(raw[k], f"{where}.{k}", nonneg=True, allow_inf=(k == "end"))
    if values.get("start", 0.0) >= values.get("end", math.inf):
        raise ScenarioError(f"{where}: start must be before end")
    for k in ("rise", "period", "correlation_time"):
        if k in raw:
            values[k] = _number(raw[k], f"{where}.{k}", positive=True)
    if kind == "gust" and 2 * values.get("rise", 2.0) > values["end"] - values["start"]:
        raise ScenarioError(f"{where}: 2 * rise must fit between start and end")
    if "phase" in raw:
        values["phase"] = _number(raw["phase"], f"{where}.phase")
    values["seed"] = _integer(raw.get("seed", seed), f"{where}.seed", minimum=0)
    if values["amplitude"] > bound * math.sqrt(3) + 1e-12 and kind != "worst_case":
        raise ScenarioError(
            f"{where}.amplitude {values['amplitude']} exceeds what D = {{|d_i| <= {bound}}} can hold; "
            f"lower it or raise disturbance.bound"
        )
    return WindSpec(**values)


def _is_prop_name(s: str) -> bool:
    import re

    return re.fullmatch(r"[a-z_][a-zA-Z0-9_]*", s) is not None


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:g}" for x in v) + "]"


def from_dict(raw: dict, *, source: str = "scenario") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML table, checking every key.

    Raises
    ------
    ScenarioError
        Naming the key and the fix, for unknown keys, bad types, non-finite numbers,
        out-of-range parameters, regions outside the workspace, a start inside an obstacle,
        or a mission that names a proposition no region defines.
    """
    _check_keys(raw, _TOP_KEYS, source)
    name = _string(raw.get("name", Path(source).stem or "scenario"), "name")
    spec = _string(raw.get("specification", "G !obstacle"), "specification")
    duration = _number(raw.get("duration", 300.0), "duration", positive=True)
    seed = _integer(raw.get("seed", 0), "seed", minimum=0)

    ws = raw.get("workspace")
    if ws is None:
        raise ScenarioError("[workspace] is missing: give lower = [x, y, z] and upper = [x, y, z] in m")
    _check_keys(ws, {"lower", "upper"}, "[workspace]")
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

    st = raw.get("start")
    if st is None:
        raise ScenarioError("[start] is missing: give position = [x, y, z] (hovering at rest)")
    _check_keys(st, {"position"}, "[start]")
    if "position" not in st:
        raise ScenarioError("[start] needs position = [x, y, z]")
    start = Start(_vector(st["position"], "start.position"))

    b = _section(raw, "barrier", _DEFAULTS["barrier"])
    barrier = BarrierSpec(
        epsilon=_number(b["epsilon"], "barrier.epsilon", positive=True),
        beta=_number(b["beta"], "barrier.beta"),
        a1=_number(b["a1"], "barrier.a1"),
        a2=_number(b["a2"], "barrier.a2"),
        a3=_number(b["a3"], "barrier.a3"),
        gamma1=_number(b["gamma1"], "barrier.gamma1", positive=True),
        gamma2=_number(b["gamma2"], "barrier.gamma2", positive=True),
        norm_weights=_vector(b["norm_weights"], "barrier.norm_weights", positive=True),
    )
    if not 0.0 < barrier.beta < 1.0:
        raise ScenarioError(f"barrier.beta must be in (0, 1) (eq. 13), got {barrier.beta}")
    # The paper asks a1 < 1; with a1 < -1 the arctan term can outweigh the margin and
    # h0 >= 0 no longer implies ||r - r0|| <= epsilon (a property test found one), so -1 <= a1.
    if not -1.0 <= barrier.a1 < 1.0:
        raise ScenarioError(f"barrier.a1 must be in [-1, 1) (eq. 13: a1 < 1, and a1 >= -1 so that h0 >= 0 "
                            f"implies ||r - r0|| <= epsilon), got {barrier.a1}")

    v = _section(raw, "vehicle", _DEFAULTS["vehicle"])
    vehicle = VehicleSpec(
        mass=_number(v["mass"], "vehicle.mass", positive=True),
        inertia=_vector(v["inertia"], "vehicle.inertia", positive=True),
        gravity=_number(v["gravity"], "vehicle.gravity", nonneg=True),
        arm_radius=_number(v["arm_radius"], "vehicle.arm_radius", nonneg=True),
    )

    d = raw.get("disturbance", {"bound": 0.0})
    _check_keys(d, {"bound", "wind"}, "[disturbance]")
    bound = _number(d.get("bound", 0.0), "disturbance.bound", nonneg=True)
    raw_wind = d.get("wind", [])
    if not isinstance(raw_wind, list):
        raise ScenarioError("disturbance.wind must be an array of tables ([[disturbance.wind]])")
    disturbance = DisturbanceSpec(
        bound=bound, wind=tuple(_parse_wind(w, i, bound, seed) for i, w in enumerate(raw_wind))
    )

    t = _section(raw, "tracker", _DEFAULTS["tracker"])
    tracker = TrackerSpec(**{k: _number(t[k], f"tracker.{k}", positive=True) for k in _DEFAULTS["tracker"]})
    f = _section(raw, "filter", _DEFAULTS["filter"])
    filt = FilterSpec(
        lambda_f=_number(f["lambda_f"], "filter.lambda_f", positive=True),
        thrust_min=_number(f["thrust_min"], "filter.thrust_min", nonneg=True),
        thrust_max=_number(f["thrust_max"], "filter.thrust_max", positive=True, allow_inf=True),
        torque_max=_number(f["torque_max"], "filter.torque_max", positive=True, allow_inf=True),
    )
    if filt.thrust_max <= vehicle.mass * vehicle.gravity:
        raise ScenarioError(
            f"filter.thrust_max {filt.thrust_max} N cannot even hover the {vehicle.mass} kg vehicle "
            f"({vehicle.mass * vehicle.gravity:.2f} N); raise it"
        )
    r = _section(raw, "reference", _DEFAULTS["reference"])
    reference = ReferenceSpec(
        max_speed=_number(r["max_speed"], "reference.max_speed", positive=True),
        max_acceleration=_number(r["max_acceleration"], "reference.max_acceleration", positive=True),
        dwell=_number(r["dwell"], "reference.dwell", positive=True),
    )
    p = _section(raw, "planner", _DEFAULTS["planner"])
    planner = PlannerSpec(
        samples=_auto(p["samples"], "planner.samples", _integer, minimum=1),
        max_samples=_auto(p["max_samples"], "planner.max_samples", _integer, minimum=1),
        connection_radius=_auto(p["connection_radius"], "planner.connection_radius", _number,
                                positive=True),
        clearance=_number(p["clearance"], "planner.clearance", nonneg=True),
        max_rounds=_integer(p["max_rounds"], "planner.max_rounds", minimum=1),
        time_budget=_number(p["time_budget"], "planner.time_budget", positive=True),
    )
    s = _section(raw, "simulation", _DEFAULTS["simulation"])
    simulation = SimulationSpec(
        dt=_number(s["dt"], "simulation.dt", positive=True),
        control_every=_integer(s["control_every"], "simulation.control_every", minimum=1),
        log_every=_integer(s["log_every"], "simulation.log_every", minimum=1),
    )
    if simulation.dt > 0.02:
        raise ScenarioError(f"simulation.dt {simulation.dt} s is too coarse for the 12-D model; use <= 0.02 (default 0.001)")
    margin = f["sampled_data_margin"]
    margin = (SAMPLED_DATA_MARGIN_RATE * simulation.dt * simulation.control_every if margin is None
              else _number(margin, "filter.sampled_data_margin", nonneg=True))
    filt = dataclasses.replace(filt, sampled_data_margin=margin)

    scenario = Scenario(
        name=name, specification=spec, duration=duration, seed=seed, workspace=workspace,
        regions=regions, start=start, barrier=barrier, vehicle=vehicle, disturbance=disturbance,
        tracker=tracker, filter=filt, reference=reference, planner=planner, simulation=simulation,
    )
    _check_geometry(scenario)
    return scenario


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
    """
    from barrierplan import spec as ltl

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


def load(path: str | Path) -> Scenario:
    """Read a scenario TOML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"scenario file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read scenario file {str(path)!r}: {exc}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return from_dict(raw, source=str(path))


def loads(text: str) -> Scenario:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}") from None
    return from_dict(raw)


# ----------------------------------------------------------------------------- writing


def to_dict(sc: Scenario) -> dict:
    """The scenario as a TOML-ready table with every default filled in (TOML writes ``inf``)."""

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
    out["planner"] = {k: "auto" if v is None else v for k, v in asdict(sc.planner).items()}
    winds = []
    for w in sc.disturbance.wind:
        keys = _WIND_KEYS[w.kind]
        winds.append(clean({f.name: getattr(w, f.name) for f in fields(w) if f.name in keys}))
    out["disturbance"] = {"bound": sc.disturbance.bound, "wind": winds}
    return out


def dumps(sc: Scenario) -> str:
    import tomli_w

    return tomli_w.dumps(to_dict(sc), indent=0).replace(",\n", ", ").replace("[\n", "[").replace(", ]", "]")


def save(sc: Scenario, path: str | Path) -> None:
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
    """The built-in scenario reproducing the paper's Section IV (see ``BUILTIN_TOML``)."""
    return from_dict(tomllib.loads(BUILTIN_TOML), source="paper")


__all__ = [
    "Scenario", "Workspace", "RegionSpec", "Start", "BarrierSpec", "VehicleSpec", "WindSpec",
    "DisturbanceSpec", "TrackerSpec", "FilterSpec", "ReferenceSpec", "PlannerSpec",
    "SimulationSpec", "from_dict", "load", "loads", "dumps", "save", "to_dict", "builtin",
    "check_specification",
]
