r"""plan → synthesize → execute → report: the only place that chains the stages.

``fly`` follows a given route (one reach barrier per leg, then the invariance barrier at the
last waypoint). ``plan`` builds the barrier-certified abstraction over sampled waypoints and
synthesizes a policy on it (Sections III-C, II-E); ``execute`` refines the policy into the
hybrid controller of Theorem 1 and flies it on the 12-D model; ``run`` does all of it and
writes the outputs of docs/formats.md. Every claim in ``summary.json`` is re-derived here from the
raw trace and the scenario's regions, independently of the controller that produced it.
"""

from __future__ import annotations

import enum
import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from barrierplan import ltl
from barrierplan import scenario as scenario_mod
from barrierplan.abstraction.planner import forbidden_propositions
from barrierplan.errors import ScenarioError
from barrierplan.scenario import Scenario

# ----------------------------------------------------------------------------- verdicts


class MissionVerdict(enum.Enum):
    """The mission checked on the labels observed along one flight."""

    HOLDS = "holds"
    """The lasso closed at the policy's cycle satisfies the mission (exact LTL\\X semantics)."""
    VIOLATED = "violated"
    """The lasso, or already the finite prefix (monitor), violates it."""
    TOO_SHORT = "too_short"
    """The flight ended before the policy closed a cycle: undecided, not a violation."""
    FAULTED = "faulted"
    """The hybrid controller left the abstraction (a label set or memory it has no entry for)."""
    OVERFLOW = "overflow"
    """A campaign's observed-label word outgrew its buffer: undecided."""


#: h0 may be this far below 0 (the float64 rounding of eq. 13 near the tube's boundary); one
#: tolerance for `run` and for campaigns (which may excuse a credible integration error on top).
H0_TOLERANCE = 1e-9


# ----------------------------------------------------------------------------- mission shape


def _conjuncts(f):
    if isinstance(f, ltl.And):
        for g in f.operands:
            yield from _conjuncts(g)
    else:
        yield f


def recurrence_targets(formula) -> tuple[str, ...]:
    """Propositions p with a top-level conjunct ``G F p`` (the surveillance targets).

    Parameters
    ----------
    formula : barrierplan.ltl formula
        The mission, parsed.

    Returns
    -------
    tuple of str
        The targets, in the formula's order, without repeats.
    """
    out = []
    for c in _conjuncts(formula):
        if isinstance(c, ltl.Globally) and isinstance(c.operand, ltl.Finally):
            g = c.operand.operand
            if isinstance(g, ltl.Prop) and g.name not in out:
                out.append(g.name)
    return tuple(out)


def mission_targets(formula) -> tuple[str, ...]:
    """The propositions whose visits are counted: the GF targets, else every non-forbidden one.

    Parameters
    ----------
    formula : barrierplan.ltl formula
        The mission, parsed.

    Returns
    -------
    tuple of str
        The propositions.
    """
    gf = recurrence_targets(formula)
    if gf:
        return gf
    return tuple(sorted(ltl.propositions(formula) - forbidden_propositions(formula)))


# ----------------------------------------------------------------------------- conversions


def hover_state(position, plant=None) -> np.ndarray:
    """Return the state at rest at ``position``: the plant's ``initial_state`` (default: the quadrotor's).

    Parameters
    ----------
    position : array_like, shape (3,)
        m.
    plant : System, optional
        The plant (None: the 12-D quadrotor state, hovering at rest).

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    if plant is not None:
        return np.asarray(plant.initial_state(np.asarray(position, float)), float)
    x0 = np.zeros(12)
    x0[:3] = position
    return x0


def leg_duration(sc: Scenario, r_from, r_to) -> float:
    """Return the shortest leg duration from ``r_from`` to ``r_to`` within the scenario's reference limits.

    Parameters
    ----------
    sc : Scenario
        The scenario.
        Gives ``reference.max_speed`` (m/s) and ``reference.max_acceleration`` (m/s²).
    r_from, r_to : array_like, shape (3,)
        The leg's ends, m.

    Returns
    -------
    float
        T_ij, s (:func:`barrierplan.barriers.reference.leg_duration` of their distance).
    """
    from barrierplan.barriers.reference import leg_duration as _duration

    d = float(np.linalg.norm(np.asarray(r_to, float) - np.asarray(r_from, float)))
    return _duration(d, sc.reference.max_speed, sc.reference.max_acceleration)


# ----------------------------------------------------------------------------- flights


def _simulate(sc: Scenario, supervisor, duration: float, use_barrier: bool, winds=None):
    from barrierplan.simulation.simulate import simulate

    loop = sc.closed_loop()
    return simulate(loop, supervisor, sc.wind_model(winds),
                    hover_state(sc.start.position, loop.plant), duration, use_barrier=use_barrier)


def _pad_supervisor(sup):
    """``sup`` padded to the sizes the flight's loop is compiled for ahead (:meth:`HybridSupervisor.padded`).

    Tables small enough for the loop to read inside its update are left as they are:
    padding them would change how the update is compiled.
    """
    from barrierplan.simulation.simulate import reads_tables_apart

    return sup.padded() if reads_tables_apart(sup) else sup


class _FlightAhead:
    """``run``'s flight loop compiled in a thread of its own while the planner certifies legs.

    The loop's compilation needs only shapes (the scenario's, and the tables' padded sizes),
    so on two cores it overlaps the leg certifier's compilation and the planning instead of
    following them: wall time, not CPU time. It starts at the first leg certification (a
    mission refuted before any leg is certified compiles nothing); :meth:`wait` joins it
    before the flight, which then finds the loop compiled when the plan's tables fit the
    smallest sizes, and compiles it itself otherwise. The thread is not a daemon: an
    interpreter never exits while XLA is compiling in it.
    """

    def __init__(self, sc: Scenario):
        self._sc, self._thread = sc, None

    def start(self) -> None:
        import threading

        if self._thread is None:
            self._thread = threading.Thread(target=self._compile, name="barrierplan-compile-flight")
            self._thread.start()

    def _compile(self) -> None:
        from barrierplan.controllers.hybrid import HybridSupervisor
        from barrierplan.simulation.simulate import compile_ahead

        sc = self._sc
        loop = sc.closed_loop()
        try:
            compile_ahead(loop, HybridSupervisor.shapes(len(sc.body_regions)), sc.wind_model(None),
                          hover_state(sc.start.position, loop.plant), sc.duration)
        except Exception:  # noqa: BLE001 - the flight compiles (and reports) on its own then
            pass

    def wait(self, meanwhile=None) -> None:
        """Join the compiling thread; while it still runs, call ``meanwhile()`` first (if given)."""
        if self._thread is not None:
            if meanwhile is not None and self._thread.is_alive():
                meanwhile()
            self._thread.join()


def _load_report_modules() -> None:
    """Import what writing a run's outputs imports (matplotlib: ~0.4 s).

    Called only while the flight's loop is still compiling (an empty compilation cache), when
    the main thread would otherwise wait: writing the outputs after the flight then starts
    with them loaded. With the cache warm nothing waits and nothing is loaded early.
    """
    from barrierplan.report import html  # noqa: F401 - imports figures and matplotlib


def parse_waypoints(text: str) -> np.ndarray:
    """Parse ``"x,y,z;x,y,z;..."`` into an (K, 3) array, with a clear error on bad input.

    Parameters
    ----------
    text : str
        The ``--waypoints`` argument, metres.

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        The waypoints, m.

    Raises
    ------
    barrierplan.errors.ScenarioError
        The text is empty, a waypoint lacks 3 numbers, or one is not numeric or finite.
    """
    rows = [r for r in (text or "").split(";") if r.strip()]
    if not rows:
        raise ScenarioError('--waypoints is empty: give "x,y,z;x,y,z;..." (metres)')
    out = []
    for k, row in enumerate(rows):
        parts = [p.strip() for p in row.split(",")]
        if len(parts) != 3:
            raise ScenarioError(f"--waypoints: waypoint {k + 1} {row.strip()!r} needs 3 numbers x,y,z")
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise ScenarioError(f"--waypoints: waypoint {k + 1} {row.strip()!r} is not numeric") from None
        if not all(math.isfinite(v) for v in vals):
            raise ScenarioError(f"--waypoints: waypoint {k + 1} {row.strip()!r} is not finite")
        out.append(vals)
    return np.asarray(out, float)


def check_waypoints(sc: Scenario, waypoints: np.ndarray) -> None:
    """Refuse waypoints outside the scenario's workspace box.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    waypoints : numpy.ndarray, shape (K, 3)
        The route, m.

    Raises
    ------
    barrierplan.errors.ScenarioError
        A waypoint lies outside the workspace (the message names it and the box).
    """
    lo, hi = np.asarray(sc.workspace.lower), np.asarray(sc.workspace.upper)
    for k, w in enumerate(waypoints):
        if np.any(w < lo) or np.any(w > hi):
            raise ScenarioError(
                f"--waypoints: waypoint {k + 1} ({', '.join(f'{v:g}' for v in w)}) is outside the "
                f"workspace [{', '.join(f'{v:g}' for v in lo)}]–[{', '.join(f'{v:g}' for v in hi)}]; "
                "move it inside"
            )


@dataclass
class CommandResult:
    """What a command produced: the exit status, the summary and what to write.

    Attributes
    ----------
    exit_code : int
        The CLI's exit status (0 ok, 1 unrealizable, 2 a check failed).
    summary : dict
        The content of summary.json (docs/formats.md).
    trace : Trace or None
        The flight, written as trace.npz.
    nominal_trace : Trace or None
        The comparison flight of the nominal tracker alone.
    abstraction : dict or None
        The abstraction, written as abstraction.json.
    policy : dict or None
        The policy, written as policy.json.
    waypoints : numpy.ndarray or None
        The route's or the abstraction's waypoints, m, shape (K, 3).
    extra : dict
        Other inputs of the writers: ``scenario`` (as flown), ``plan_map``.
    """

    exit_code: int
    summary: dict
    trace: object = None
    nominal_trace: object = None
    abstraction: dict | None = None
    policy: dict | None = None
    waypoints: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


def fly(sc: Scenario, waypoints: np.ndarray, *, duration: float | None = None,
        use_barrier: bool = True) -> CommandResult:
    """Fly a given route without planning (``barrierplan fly``).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    waypoints : numpy.ndarray, shape (K, 3)
        The route, m; the flight starts at the first waypoint.
    duration : float, optional
        Flight time, s (default: the route's time + 10 s).
    use_barrier : bool, optional
        False: the nominal tracker alone (default True).

    Returns
    -------
    CommandResult
        Exit code 0, the summary of the flight and its trace.

    Raises
    ------
    barrierplan.errors.ScenarioError
        A waypoint is outside the workspace or the duration is not a positive number.
    """
    from barrierplan.simulation.simulate import ScheduleSupervisor

    timings: dict[str, float] = {}
    check_waypoints(sc, waypoints)
    t0 = time.perf_counter()
    supervisor = ScheduleSupervisor.from_waypoints(
        waypoints, max_speed=sc.reference.max_speed, max_acceleration=sc.reference.max_acceleration
    )
    route_time = supervisor.end_time
    duration = route_time + 10.0 if duration is None else float(duration)
    if not duration > 0 or not math.isfinite(duration):
        raise ScenarioError(f"--duration must be a positive number of seconds, got {duration}")
    start_sc = replace(sc, start=scenario_mod.Start(tuple(float(v) for v in waypoints[0])))
    timings["route"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    trace = _simulate(start_sc, supervisor, duration, use_barrier)
    timings["simulate"] = time.perf_counter() - t0
    formula = None
    try:
        formula = ltl.parse(sc.specification)
    except Exception:  # noqa: BLE001 - a fly scenario's mission is informational only
        formula = None
    summary = {
        "command": "fly",
        "scenario": sc.name,
        "specification": sc.specification,
        "waypoints": waypoints.tolist(),
        "route_time_s": route_time,
        "use_barrier": use_barrier,
    }
    summary.update(flight_metrics(start_sc, trace, formula))
    summary["timings_s"] = timings
    return CommandResult(exit_code=0, summary=summary, trace=trace, waypoints=waypoints,
                   extra={"scenario": start_sc})


# ----------------------------------------------------------------------------- metrics


def _entries(mask: np.ndarray) -> int:
    m = mask.astype(int)
    return int(m[0] + np.sum(np.diff(m) == 1)) if len(m) else 0


def observed_labels(sc: Scenario, position: np.ndarray) -> list[frozenset[str]]:
    """h_X(x(t)) at every trace sample, from the scenario's regions (not the controller's).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    position : numpy.ndarray, shape (N, 3)
        The trace's positions, m.

    Returns
    -------
    list of frozenset of str
        The propositions true at each sample.
    """
    masks = [(r.contains_points(position), r.labels) for r in sc.body_regions]
    out = []
    for k in range(len(position)):
        out.append(frozenset(lab for m, labels in masks if m[k] for lab in labels))
    return out


def _stutter_free(letters):
    out = []
    for a in letters:
        if not out or out[-1] != a:
            out.append(a)
    return out


def flight_metrics(sc: Scenario, trace, formula) -> dict:
    """Every number of summary.json that comes from the raw trace.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    trace : Trace
        The flight.
    formula : barrierplan.ltl formula or None
        The mission (None: no target visits are counted).

    Returns
    -------
    dict
        min h0 (m²), max deviation (m), obstacle samples and clearances (m), target visits,
        filter activity, max disturbance (N), ... (docs/formats.md).
    """
    pos = np.asarray(trace.position)
    ref = np.asarray(trace.reference)
    w = np.asarray(sc.barrier.norm_weights)
    e = pos - ref
    dev = np.sqrt((w * e * e).sum(axis=1))
    h0 = np.asarray(trace.h0)
    h1 = np.asarray(trace.h1)
    u, un = np.asarray(trace.u), np.asarray(trace.u_nominal)
    changed = np.abs(u - un).max(axis=1) > 1e-9
    obstacles = [r for r in sc.body_regions if "obstacle" in r.labels]
    hits = int(sum(int(r.contains_points(pos).sum()) for r in obstacles))
    # clearance of the body (position minus arm radius) to every obstacle as given
    clearance = {r.name: float(r.distance(pos).min()) - sc.vehicle.arm_radius
                 for r in sc.regions_with("obstacle")} if len(pos) else {}
    targets = mission_targets(formula) if formula is not None else ()
    visits = {}
    for name in targets:
        m = np.zeros(len(pos), bool)
        for r in sc.regions_with(name):
            m |= r.contains_points(pos)
        visits[name] = _entries(m)
    status = np.asarray(getattr(trace, "filter_status", np.zeros(len(pos), int)))
    finite = bool(all(np.isfinite(np.asarray(getattr(trace, k))).all()
                      for k in ("position", "velocity", "euler", "omega", "h0", "h1", "u")))
    d = np.asarray(trace.disturbance)
    out = {
        "simulated_time_s": float(trace.t[-1] - trace.t[0]) if len(trace.t) else 0.0,
        "samples": int(len(trace.t)),
        "min_h0": float(h0.min()),
        "min_h1": float(h1.min()),
        "max_deviation_m": float(dev.max()),
        "epsilon": sc.barrier.epsilon,
        "obstacle_samples": hits,
        "arm_radius_m": sc.vehicle.arm_radius,
        "obstacle_clearance_m": clearance,
        "min_obstacle_clearance_m": min(clearance.values()) if clearance else None,
        "target_visits": visits,
        "barrier_active_fraction": float(changed.mean()),
        "filter_status_counts": {str(k): int(v) for k, v in zip(*np.unique(status, return_counts=True))},
        "max_disturbance_n": float(np.abs(d).max()) if len(d) else 0.0,
        "all_finite": finite,
    }
    return out


# ----------------------------------------------------------------------------- writing


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (set, frozenset)):
        return sorted(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def write_json(path: Path, value) -> None:
    """Write ``value`` as indented JSON (NumPy values converted; NaN refused).

    Parameters
    ----------
    path : pathlib.Path
        The file to write.
    value : object
        JSON-able data; NumPy scalars and arrays and sets are converted.
    """
    path.write_text(json.dumps(value, indent=2, default=_json_default, allow_nan=False) + "\n", encoding="utf-8")


def write_outputs(out: Path, sc: Scenario, outcome: CommandResult) -> None:
    """Write summary.json, trace.npz, scenario.toml, figures and (for run) the rest.

    Parameters
    ----------
    out : pathlib.Path
        The output directory (created if missing).
    sc : Scenario
        The scenario as given (``outcome.extra["scenario"]`` wins when present).
    outcome : CommandResult
        What the command produced.
    """
    from barrierplan.report import figures, html

    out.mkdir(parents=True, exist_ok=True)
    sc_run = outcome.extra.get("scenario", sc)
    scenario_mod.save(sc_run, out / "scenario.toml")
    t0 = time.perf_counter()
    if outcome.trace is not None:
        outcome.trace.to_npz(out / "trace.npz")
        try:
            formula = ltl.parse(sc.specification)
            targets = mission_targets(formula)
        except Exception:  # noqa: BLE001
            targets = ()
        figures.write_figures(out, outcome.trace, sc_run, waypoints=outcome.waypoints,
                              targets=targets, nominal_trace=outcome.nominal_trace,
                              summary=outcome.summary)
    if "plan_map" in outcome.extra:
        (out / "figures").mkdir(exist_ok=True)
        formula = ltl.parse(sc.specification)
        diag = outcome.summary.get("diagnosis") or {}
        figures.plot_plan_map(out / "figures" / "plan.png", sc_run, outcome.extra["plan_map"],
                              targets=mission_targets(formula), highlight=diag.get("regions", ()))
    if outcome.abstraction is not None:
        write_json(out / "abstraction.json", outcome.abstraction)
    if outcome.policy is not None:
        write_json(out / "policy.json", outcome.policy)
    outcome.summary.setdefault("timings_s", {})["report"] = time.perf_counter() - t0
    html.write_report(out, sc_run, outcome)
    write_json(out / "summary.json", outcome.summary)


# ----------------------------------------------------------------------------- planning


def leg_certifier(sc: Scenario, before=None):
    """The reach-barrier certificate of a leg (conditions 9a–9c), checked numerically.

    The barrier of eq. (13) is translation invariant, so the verdict depends only on the leg's
    length and duration; the control layer caches it on that key.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    before : callable, optional
        Called with no argument before each certification (``run`` starts compiling the
        flight at the first).

    Returns
    -------
    callable
        ``certify(r_from, r_to, duration) -> bool``: ends in m, duration in s.
    """
    from barrierplan.barriers.verify import certify_leg

    loop = sc.closed_loop()

    def certify(r_from, r_to, duration) -> bool:
        if before is not None:
            before()
        return bool(certify_leg(loop, np.asarray(r_from, float), np.asarray(r_to, float),
                                float(duration)).ok)

    return certify


@dataclass
class PlanningResult:
    """What :func:`plan` produced.

    Attributes
    ----------
    formula : barrierplan.ltl formula
        The parsed mission.
    result : barrierplan.abstraction.planner.PlanResult
        The planner's result: abstraction, synthesis result, stats, diagnosis.
    policy : dict or None
        The policy (``Policy.to_dict``), None when unrealizable.
    system : dict
        The abstraction as a transition-system dict.
    timings : dict
        Seconds per stage.
    """
    formula: object
    result: object  # abstraction.planner.PlanResult
    policy: dict | None
    system: dict
    timings: dict


def plan(sc: Scenario, *, before_certifying=None) -> PlanningResult:
    """Decide, sample, certify lazily, abstract (Section III-C) and synthesize (Section II-E).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    before_certifying : callable, optional
        Called with no argument before each leg certification (see :func:`leg_certifier`).

    Returns
    -------
    PlanningResult
        The abstraction and, when realizable, the policy.
    """
    from barrierplan.abstraction.planner import LegModel, PlannerConfig, planning_problem
    from barrierplan.abstraction.planner import plan as plan_abstraction
    from barrierplan.abstraction.regions import Box

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    formula = scenario_mod.check_specification(sc)
    timings["parse"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    p = sc.planner
    problem = planning_problem(
        sc.start.position, Box(np.asarray(sc.workspace.lower), np.asarray(sc.workspace.upper)),
        sc.planning_regions(), formula, epsilon=sc.barrier.epsilon,
        weights=sc.barrier.norm_weights, dwell=sc.reference.dwell)
    config = PlannerConfig(samples=p.samples, max_samples=p.max_samples, max_rounds=p.max_rounds,
                           time_budget=p.time_budget, connection_radius=p.connection_radius,
                           clearance=p.clearance, seed=sc.seed)
    legs = LegModel(duration=lambda a, b: leg_duration(sc, a, b), certify=leg_certifier(sc, before_certifying))
    result = plan_abstraction(problem, legs, config)
    timings["plan_and_synthesize"] = time.perf_counter() - t0
    policy = None
    if result.realizable:
        policy = result.result.policy.to_dict()
    return PlanningResult(formula=formula, result=result, policy=policy,
                       system=result.abstraction.system_dict, timings=timings)


def planner_summary(result) -> dict:
    """The planner's sizes, budgets and timings for summary.json.

    Parameters
    ----------
    result : barrierplan.abstraction.planner.PlanResult
        The planner's result (``PlanningResult.result``).

    Returns
    -------
    dict
        Counts (rounds, waypoints, edges, states, ...), connection radius (m), voxel size (m),
        times (s) and the needed propositions.
    """
    st = result.stats
    out = {k: getattr(st, k) for k in (
        "rounds", "waypoints", "edges", "states", "inputs", "transitions", "rejected_legs",
        "certified_legs", "synthesis_calls", "samples", "max_samples", "connection_radius",
        "voxel_m", "free_space_components")}
    out["times_s"] = dict(st.times)
    out["needed"] = list(result.needed)
    return out


def plan_map(result) -> dict:
    """What the report draws to show why a plan failed: roadmap, components, free space.

    Parameters
    ----------
    result : barrierplan.abstraction.planner.PlanResult
        The planner's result (``PlanningResult.result``).

    Returns
    -------
    dict
        Waypoints (m), edges, components, voxel grid origin and size (m), and top-view masks
        of reachable, blocked and free columns.
    """
    rm = result.roadmap
    space = rm.space
    start_comp = int(space.component_at(rm.waypoints[:1])[0])
    reach = (space.component == start_comp) if start_comp else np.zeros(space.component.shape, bool)
    return {
        "waypoints": rm.waypoints, "edges": rm.edges, "components": rm.components(),
        "voxel_lower": space.lower, "voxel_m": space.cell,
        # top view: a column is reachable if any voxel in it is, blocked if all are
        "reachable_xy": reach.any(axis=2), "blocked_xy": (space.component == 0).all(axis=2),
        "free_xy": (space.component > 0).any(axis=2),
    }


def verify_policy(system: dict, formula, policy: dict):
    """Model-check the closed loop of the policy on the abstraction, independently of the solver.

    Parameters
    ----------
    system : dict
        The abstraction as a transition-system dict.
    formula : barrierplan.ltl formula
        The mission.
    policy : dict
        The policy (``Policy.to_dict``).

    Returns
    -------
    barrierplan.discrete.verify.VerificationResult
        ``ok`` and, when not, the reason.
    """
    from barrierplan.discrete.policy import Policy
    from barrierplan.discrete.transition_system import TransitionSystem
    from barrierplan.discrete.verify import verify

    ts = TransitionSystem.from_dict(system)
    return verify(ts, formula, Policy.from_dict(policy, ts))


def hybrid_supervisor(sc: Scenario, planned: PlanningResult):
    """Build the hybrid controller's supervisor from a realizable plan (Theorem 1).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    planned : PlanningResult
        The output of :func:`plan` (realizable: it has a policy).

    Returns
    -------
    supervisor : HybridSupervisor
        The tables the jitted loop reads.
    index : dict
        ``states``, ``memory``, ``label_sets``, ``propositions``: the names behind the indices.
    """
    from barrierplan.controllers.hybrid import build_supervisor

    ab = planned.result.abstraction
    legs = {"r_from": ab.r_from, "r_to": ab.r_to, "duration": ab.T}
    return build_supervisor(planned.system, legs, planned.policy, sc.body_regions)


# ----------------------------------------------------------------------------- trace checks


def _decision_points(abstract_state, t, durations, dt: float) -> np.ndarray:
    """Sample indices of the policy's decision points (Theorem 1's t_k).

    A decision happens on entering a state: where the logged abstract state changes, and also
    where it stays the same because the policy chose the self-loop ξ_jj →(μ_j) ξ_jj — that
    re-entry is invisible in the mode, so it is found from the state's duration (the
    controller enters again at the first control tick at or after entry + T).
    """
    s = np.asarray(abstract_state)
    t = np.asarray(t)
    points = []
    entry = None
    for k in range(len(s)):
        if k == 0 or s[k] != s[k - 1]:
            points.append(k)
            entry = t[k]
            continue
        T = float(durations[int(s[k])])
        due = entry + T
        if T > 0 and t[k] >= due - 1e-9:
            points.append(k)
            entry = math.ceil((due - 1e-9) / dt) * dt
    return np.asarray(points, int)


def replay_memory(policy: dict, states: list[str], abstract_state, letters, points) -> list[tuple[int, str]]:
    """Re-run the policy's memory on the observed label sets: (sample index, memory) per decision.

    The trace's abstract states say when decisions happened; the memory is recomputed from
    the labels observed from the raw positions, so a controller bug that fed the policy other
    labels would show up as a mismatch (a missing table entry raises).

    Parameters
    ----------
    policy : dict
        The policy (``Policy.to_dict``).
    states : list of str
        The abstract states' names, by index.
    abstract_state : array_like of int, shape (N,)
        The trace's logged abstract state per sample.
    letters : list of frozenset of str
        The label set observed at each sample (:func:`observed_labels`).
    points : array_like of int
        Sample indices of the decision points.

    Returns
    -------
    list of (int, str)
        Sample index and the memory after each decision.

    Raises
    ------
    barrierplan.errors.ScenarioError
        The policy has no entry for a decision or an observation.
    """
    decide = {(m, s): (u, m2) for m, s, u, m2 in policy["decide"]}
    observe = {(m, frozenset(ls)): m2 for m, ls, m2 in policy["observe"]}
    m = policy["initial_memory"]
    points = set(np.asarray(points).tolist())
    out = []
    last = None
    for k, letter in enumerate(letters):
        if k in points:
            s = states[int(abstract_state[k])]
            if (m, s) not in decide:
                raise ScenarioError(f"replay: the policy has no decision for memory {m!r} in state {s!r}")
            m = decide[(m, s)][1]
            out.append((k, m))
            last = None  # the first label set of a step is read even if it repeats
        if letter != last:
            key = (m, letter)
            if key not in observe:
                raise ScenarioError(f"replay: the policy cannot observe {sorted(letter)} in memory {m!r}")
            m = observe[key]
            last = letter
    return out


def spec_on_trace(formula, letters, abstract_state, policy, states, *, t, durations, dt) -> dict:
    r"""Check the mission on the labels observed along the flight (Section II-C).

    The finite trace is closed into a lasso at the policy's cycle: the last decision point whose
    (abstract state, memory) repeats an earlier one; the loop is the labels observed between
    the two. The verdict is the exact lasso semantics of LTL\X, and the finite prefix must not
    already violate the mission (monitor).

    Parameters
    ----------
    formula : barrierplan.ltl formula
        The mission.
    letters : list of frozenset of str
        The label set observed at each sample.
    abstract_state : array_like of int, shape (N,)
        The logged abstract state per sample.
    policy : dict
        The policy (``Policy.to_dict``).
    states : list of str
        The abstract states' names, by index.
    t : array_like, shape (N,)
        The samples' times, s.
    durations : array_like
        T of each abstract state, s.
    dt : float
        The control period, s.

    Returns
    -------
    dict
        ``holds``, ``monitor``, ``verdict`` (a :class:`MissionVerdict` value), ``detail``, and
        when a cycle closed ``cycle_samples`` and ``cycle_states``.
    """
    pts = replay_memory(policy, states, abstract_state, letters,
                        _decision_points(abstract_state, t, durations, dt))
    key = [(int(abstract_state[k]), m) for k, m in pts]
    first: dict = {}
    cycle = None
    for idx, kk in enumerate(key):
        if kk in first:
            cycle = (first[kk], idx)
        else:
            first[kk] = idx
    monitor = ltl.Monitor(formula)
    for a in _stutter_free(letters):
        monitor.step(a)
    verdict = monitor.verdict.name
    if cycle is None:
        kind = MissionVerdict.VIOLATED if verdict == "VIOLATED" else MissionVerdict.TOO_SHORT
        return {"holds": False, "monitor": verdict, "verdict": kind.value,
                "detail": "the flight is too short for the policy to close a cycle"}
    a_idx, b_idx = cycle
    ka, kb = pts[a_idx][0], pts[b_idx][0]
    prefix = _stutter_free(letters[:ka])
    loop = _stutter_free(letters[ka:kb]) or [letters[ka]]
    holds = bool(ltl.evaluate(formula, prefix, loop)) and verdict != "VIOLATED"
    cyc_states = [states[int(abstract_state[pts[i][0]])] for i in range(a_idx, b_idx)]
    kind = MissionVerdict.HOLDS if holds else MissionVerdict.VIOLATED
    return {"holds": holds, "monitor": verdict, "verdict": kind.value,
            "cycle_samples": [int(ka), int(kb)],
            "cycle_states": cyc_states,
            "detail": f"lasso closed at t-samples {ka}..{kb}, {len(prefix)} + {len(loop)} letters"}


def cycle_time(planned: PlanningResult) -> float:
    """Seconds the policy's closed loop needs to return to a (state, memory) it was in (s).

    Follows the policy on the abstraction, taking each state's first label set and first
    successor, until a decision point repeats; the durations of the states passed add up to
    the estimate. An estimate for the message of a too-short flight, not a bound.

    Parameters
    ----------
    planned : PlanningResult
        The output of :func:`plan` (realizable: it has a policy).

    Returns
    -------
    float
        The estimated cycle time, s.
    """
    policy, system = planned.policy, planned.system
    decide = {(m, s): (u, m2) for m, s, u, m2 in policy["decide"]}
    observe = {(m, frozenset(ls)): m2 for m, ls, m2 in policy["observe"]}
    succ = {(s, u): t for s, u, t in system["transitions"]}
    labels = {s: [frozenset(ls) for ls in system["labels"].get(s, [[]])] for s in system["states"]}
    T = planned.result.abstraction.T
    index = {name: k for k, name in enumerate(system["states"])}
    s, m, t, seen = system["initial"][0], policy["initial_memory"], 0.0, {}
    while (s, m) not in seen and len(seen) < 10_000:
        seen[(s, m)] = t
        if (m, s) not in decide:
            break
        u, m = decide[(m, s)]
        m = observe.get((m, labels[s][0]), m)
        t += float(T[index[s]])
        s = succ.get((s, u), s)
    return t


def mission_on_trace(sc: Scenario, planned: PlanningResult, trace, states) -> tuple[dict, int]:
    """The mission checked on the labels observed along a flight, and the controller's faults.

    A flight on which the hybrid controller faulted has no meaningful policy cycle: the
    verdict is then False with the fault count as its reason.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    planned : PlanningResult
        The output of :func:`plan` (realizable: it has a policy).
    trace : Trace
        The flight.
    states : list of str
        The abstract states' names, by index (``index["states"]`` of :func:`hybrid_supervisor`).

    Returns
    -------
    spec : dict
        As :func:`spec_on_trace` returns it.
    faults : int
        Samples where the controller faulted.
    """
    faults = int(np.sum(np.asarray(trace.abstract_state) < 0))
    if faults:
        return {"holds": False, "monitor": "n/a", "verdict": MissionVerdict.FAULTED.value,
                "detail": f"{faults} samples where the hybrid controller faulted"}, faults
    letters = observed_labels(sc, np.asarray(trace.position))
    spec = spec_on_trace(planned.formula, letters, np.asarray(trace.abstract_state), planned.policy,
                         states, t=np.asarray(trace.t), durations=planned.result.abstraction.T,
                         dt=sc.simulation.dt * sc.simulation.control_every)
    return spec, faults


def _quiet(stage: str) -> None:
    """The default progress callback: says nothing."""


def run(sc: Scenario, *, duration: float | None = None, seed: int | None = None,
        use_barrier: bool = True, compare: bool = True, progress=_quiet,
        system=None) -> CommandResult:
    """Plan, synthesize, verify and fly the mission (``barrierplan run``).

    Parameters
    ----------
    sc : Scenario
    duration : float, optional
        Flight time, s (default: the scenario's).
    seed : int, optional
        Replaces the scenario's seed.
    use_barrier : bool
        False: the nominal tracker alone.
    compare : bool
        Also fly the nominal tracker alone under the same wind (``summary["no_barrier"]``).
    progress : callable
        ``progress(stage)`` is called as each stage starts (the CLI prints it on stderr).
    system : System, optional
        A :class:`~barrierplan.systems.protocol.System` (e.g. of user code) that is
        certified and flown instead of ``[vehicle] model`` (:meth:`Scenario.with_plant`).

    Returns
    -------
    CommandResult
        Write it with :func:`write_outputs`.
    """
    if system is not None:
        sc = sc.with_plant(system)
    if seed is not None:
        sc = replace(sc, seed=int(seed))
    if duration is not None:
        if not (duration > 0 and math.isfinite(duration)):
            raise ScenarioError(f"--duration must be a positive number of seconds, got {duration}")
        sc = replace(sc, duration=float(duration))
    progress("planning: deciding, sampling, certifying legs, synthesizing")
    ahead = _FlightAhead(sc)
    planned = plan(sc, before_certifying=ahead.start)
    timings = dict(planned.timings)
    ab = planned.result.abstraction
    summary: dict = {
        "command": "run",
        "scenario": sc.name,
        "realizable": bool(planned.result.realizable),
        "specification": sc.specification,
        "waypoints": ab.waypoints.tolist(),
        "abstract_states": int(ab.n_states),
        "abstract_transitions": int(ab.n_transitions),
        "use_barrier": bool(use_barrier),
        "planner": planner_summary(planned.result),
    }
    if not planned.result.realizable:
        diagnosis = planned.result.diagnosis
        summary["diagnosis"] = {"kind": diagnosis.kind.value, "message": diagnosis.message,
                                "regions": list(diagnosis.regions),
                                "blockers": list(diagnosis.blockers)}
        summary["timings_s"] = timings
        ahead.wait()  # nothing to fly; run leaves no compiling thread behind
        return CommandResult(exit_code=1, summary=summary, abstraction=planned.system,
                       waypoints=ab.waypoints,
                       extra={"plan_map": plan_map(planned.result), "scenario": sc})

    progress("model-checking the policy")
    t0 = time.perf_counter()
    check = verify_policy(planned.system, planned.formula, planned.policy)
    timings["verify_policy"] = time.perf_counter() - t0
    checks: dict = {"policy_model_checked": {
        "ok": bool(check.ok),
        "detail": (f"closed loop x TGBA of the negation: {check.closed_loop_nodes} nodes, no fair "
                   "accepting cycle") if check.ok else check.reason,
    }}

    progress(f"flying {sc.duration:g} s{'' if use_barrier else ' without the barrier'} "
             "(compiling the loop first)")
    t0 = time.perf_counter()
    supervisor, index = hybrid_supervisor(sc, planned)
    supervisor = _pad_supervisor(supervisor)  # the sizes the loop was compiled for ahead
    ahead.wait(meanwhile=_load_report_modules)
    trace = _simulate(sc, supervisor, sc.duration, use_barrier)
    timings["simulate"] = time.perf_counter() - t0
    nominal = None
    if compare and use_barrier:
        progress("flying the nominal tracker alone under the same wind (the comparison)")
        t0 = time.perf_counter()
        nominal = _simulate(sc, supervisor, sc.duration, False)
        timings["simulate_nominal"] = time.perf_counter() - t0

    progress("checking the flight from the raw trace")
    t0 = time.perf_counter()
    metrics = flight_metrics(sc, trace, planned.formula)
    summary.update(metrics)
    spec, faults = mission_on_trace(sc, planned, trace, index["states"])
    summary["spec_holds_on_trace"] = bool(spec["holds"])
    summary["spec_on_trace"] = spec
    summary["controller_faults"] = faults
    summary["policy_cycle"] = spec.get("cycle_states")
    eps = sc.barrier.epsilon
    checks["min_h0_nonnegative"] = {"ok": metrics["min_h0"] >= -H0_TOLERANCE,
                                    "detail": f"min h0 = {metrics['min_h0']:.4g}"}
    checks["deviation_within_epsilon"] = {"ok": metrics["max_deviation_m"] <= eps * (1 + 1e-3),
                                          "detail": f"max |r - r0| = {metrics['max_deviation_m']:.4g} m, epsilon = {eps}"}
    checks["no_obstacle_samples"] = {"ok": metrics["obstacle_samples"] == 0,
                                     "detail": f"{metrics['obstacle_samples']} samples inside obstacles"}
    checks["targets_visited"] = {"ok": all(v >= 1 for v in metrics["target_visits"].values()),
                                 "detail": json.dumps(metrics["target_visits"])}
    checks["mission_on_observed_labels"] = {"ok": bool(spec["holds"]), "detail": spec["detail"]}
    if spec.get("verdict") == MissionVerdict.TOO_SHORT.value:
        # Undecided, not violated: the flight ended before the policy closed its cycle.
        need = cycle_time(planned)
        detail = (f"too short to close the policy's cycle (needs about {need:.0f} s; flew "
                  f"{metrics['simulated_time_s']:.0f} s): raise --duration")
        for name in ("mission_on_observed_labels", "targets_visited"):
            if not checks[name]["ok"]:
                checks[name] = {"ok": None, "undecided": True, "detail": detail}
    checks["disturbance_within_bound"] = {"ok": metrics["max_disturbance_n"] <= sc.disturbance.bound + 1e-9,
                                          "detail": f"max |d_i| = {metrics['max_disturbance_n']:.2f} N, bound {sc.disturbance.bound}"}
    summary["checks"] = checks
    summary["policy_verified"] = bool(check.ok)
    if nominal is not None:
        nm = flight_metrics(sc, nominal, planned.formula)
        summary["no_barrier"] = {k: nm[k] for k in ("min_h0", "max_deviation_m", "obstacle_samples", "target_visits")}
        summary["comparison"] = {
            "min h0": (metrics["min_h0"], nm["min_h0"]),
            "max |r - r0| [m]": (metrics["max_deviation_m"], nm["max_deviation_m"]),
            "samples inside obstacles": (metrics["obstacle_samples"], nm["obstacle_samples"]),
            "left the epsilon-tube": (metrics["max_deviation_m"] > eps, nm["max_deviation_m"] > eps),
        }
    timings["checks"] = time.perf_counter() - t0
    summary["timings_s"] = timings
    ok = all(c["ok"] is not False for c in checks.values())
    # --no-barrier is the comparison the paper motivates: its failed checks are the answer
    # (reported in summary.json, marked expected, and on stderr), not an error of the run.
    if not use_barrier:
        for c in checks.values():
            if c["ok"] is False:
                c["expected_without_barrier"] = True
    # scenario.toml is the scenario as run: --duration and --seed included
    return CommandResult(exit_code=0 if ok or not use_barrier else 2, summary=summary, trace=trace, nominal_trace=nominal,
                   abstraction=planned.system, policy=planned.policy, waypoints=ab.waypoints,
                   extra={"scenario": sc})
