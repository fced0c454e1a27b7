r"""Evidence at scale: Monte-Carlo and worst-case campaigns, falsification, a second simulator.

``campaign`` plans the scenario's mission once (:func:`barrierplan.pipeline.plan`), refines the
policy into the hybrid controller of Theorem 1 and flies N runs of it
(:mod:`barrierplan.simulation.campaign`) under winds drawn inside the disturbance set D and
initial states drawn inside the initial barrier set :math:`\{h_0 \ge 0, h_1 \ge 0\}`, locally
or on Dask. Every verdict is re-derived from what was observed, independently of the
controller: obstacle samples from the positions and the scenario's regions, the mission from
the observed-label word with the pipeline's lasso check (:func:`barrierplan.pipeline.spec_on_trace`,
exact LTL\X semantics on the policy's cycle plus the three-valued monitor on the prefix).

The min h0 of a sampled, discretized flight can dip below 0 by an integration and
sample-and-hold error although the continuous-time condition holds; the campaign quantifies it
by re-flying the worst run with dt/2 and dt/4 (same sampling grid) and reports the
first-order (Richardson) error bound :math:`2\,|h(\Delta t) - h(\Delta t/2)|`.

``falsify`` searches winds inside D for the lowest min h0 (CMA-ES) and replays the worst case
as a normal ``run``. ``run_on_rotorpy`` flies the same controller on RotorPy's ``Multirotor``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from barrierplan import pipeline
from barrierplan import scenario as scenario_mod
from barrierplan.errors import ScenarioError
from barrierplan.pipeline import MissionVerdict
from barrierplan.scenario import Scenario
from barrierplan.simulation.simulate import release_compiled

#: The checks about the mission (not safety), which ``--checks safety`` leaves out of the verdict.
_MISSION_CHECKS = frozenset({"mission_on_observed_labels", "falsification_replay_mission"})
#: Verdicts that decide nothing about the mission (the flight was too short, or not recorded).
_UNDECIDED = frozenset({MissionVerdict.TOO_SHORT, MissionVerdict.OVERFLOW})
STATUS_NAMES = ("inactive", "active", "infeasible", "degenerate")


# ----------------------------------------------------------------------------- flight set-up


def require_quadrotor(sc: Scenario, what: str) -> None:
    """Refuse a scenario whose plant is not the quadrotor for ``what`` (campaigns, RotorPy).

    Parameters
    ----------
    sc : Scenario
    what : str
        The command or option, for the message (e.g. ``"campaign"``).

    Raises
    ------
    ScenarioError
        One line naming the model: campaigns draw 12-D initial states (tilts) and RotorPy
        flies a multirotor, so both need ``[vehicle] model = "quadrotor"``.
    """
    model = "a System of user code" if sc.plant is not None else f'"{sc.vehicle.model}"'
    if sc.plant is not None or sc.vehicle.model != "quadrotor":
        raise ScenarioError(f'{what} flies the quadrotor only, and this scenario\'s plant is '
                            f'{model} ([vehicle] model); use barrierplan run')


def flight_for(sc: Scenario, planned, *, duration: float | None = None, dt: float | None = None,
               log_every: int | None = None, max_events: int = 4096):
    """The campaign :class:`~barrierplan.simulation.campaign.CampaignSetup` of a planned scenario.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    planned : barrierplan.pipeline.PlanningResult
        The realizable plan (:func:`barrierplan.pipeline.plan`).
    duration : float, optional
        Flight time, s (default: the scenario's).
    dt : float, optional
        Integration step, s (default: the scenario's); the control and log periods are kept
        in seconds by scaling their step counts.
    log_every : int, optional
        Integration steps per logged sample (default: the scenario's, scaled with dt).
    max_events : int, optional
        Capacity of each run's observed-label word (default 4096 changes).

    Returns
    -------
    flight : CampaignSetup
        The loop, supervisor, regions and duration every run of the campaign shares.
    index : dict
        As from :func:`barrierplan.pipeline.hybrid_supervisor`.
    """
    from barrierplan.controllers.closed_loop import Timing
    from barrierplan.simulation.campaign import CampaignSetup, RegionTable

    require_quadrotor(sc, "a campaign")
    supervisor, index = pipeline.hybrid_supervisor(sc, planned)
    s = sc.simulation
    dt = s.dt if dt is None else dt
    scale = max(1, int(round(s.dt / dt)))
    loop = sc.closed_loop()
    loop = replace(loop, timing=Timing(dt=float(dt), control_every=s.control_every * scale,
                                       log_every=(s.log_every * scale) if log_every is None
                                       else log_every))
    flight = CampaignSetup(
        supervisor=supervisor, loop=loop,
        duration=float(sc.duration if duration is None else duration),
        regions=RegionTable.from_regions(sc.body_regions),
        obstacles=tuple("obstacle" in r.labels for r in sc.body_regions), max_events=max_events,
    )
    return flight, index


def wind_specs(profiles: list[dict]) -> tuple:
    """Scenario :class:`~barrierplan.scenario.WindConfig` values from campaign profile tables.

    Parameters
    ----------
    profiles : list of dict
        The campaign's wind-profile tables (keys as in a scenario's ``[[disturbance.wind]]``;
        forces in N, times in s).

    Returns
    -------
    tuple of WindConfig
        One per table, in order.
    """
    out = []
    for p in profiles:
        kw = dict(p)
        if "direction" in kw:
            kw["direction"] = tuple(float(v) for v in kw["direction"])
        out.append(scenario_mod.WindConfig(**kw))
    return tuple(out)


def with_wind(sc: Scenario, profiles: list[dict]) -> Scenario:
    """The scenario with its applied wind replaced by ``profiles`` (D unchanged).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    profiles : list of dict
        The campaign's wind-profile tables (keys as in a scenario's ``[[disturbance.wind]]``;
        forces in N, times in s).

    Returns
    -------
    Scenario
        A copy; ``disturbance.bound`` (N) is kept.
    """
    return replace(sc, disturbance=replace(sc.disturbance, wind=wind_specs(profiles)))


# ----------------------------------------------------------------------------- verdicts


def mission_verdicts(columns: dict, flight, planned, index) -> list[dict]:
    """Per run: the mission on its observed-label word (``holds``, ``monitor``, ``detail``).

    Parameters
    ----------
    columns : dict
        The campaign's per-run columns (``run``, ``n_events``, ``ev_sample``, ``faults``, the
        observed-label word, ...), arrays with one row per run.
    flight : CampaignSetup
        The campaign's shared setup (timing and regions).
    planned : barrierplan.pipeline.PlanningResult
        The plan flown (formula, policy, state durations in s).
    index : dict
        As from :func:`barrierplan.pipeline.hybrid_supervisor` (``states`` is read).

    Returns
    -------
    list of dict
        One verdict per run, as :func:`barrierplan.pipeline.spec_on_trace` returns it, or
        ``overflow``/``faulted`` with the reason.
    """
    from barrierplan.simulation.campaign import expanded_word

    out = []
    states = index["states"]
    durations = np.asarray(planned.result.abstraction.T, float)
    tick = flight.loop.timing.control_period
    for i in range(len(columns["run"])):
        n_ev, cap = int(columns["n_events"][i]), columns["ev_sample"].shape[1]
        if n_ev > cap:
            out.append({"holds": False, "monitor": "n/a", "verdict": MissionVerdict.OVERFLOW.value,
                        "detail": f"observed-label word overflowed ({n_ev} > {cap} changes)"})
            continue
        if int(columns["faults"][i]):
            out.append({"holds": False, "monitor": "n/a", "verdict": MissionVerdict.FAULTED.value,
                        "detail": f"{int(columns['faults'][i])} samples where the controller faulted"})
            continue
        letters, modes = expanded_word(columns, i, flight.regions)
        # Sample times exactly as the loop computes them (t = i dt with i the step count).
        t = (np.arange(len(modes)) * flight.loop.timing.log_every).astype(float) * flight.loop.timing.dt
        try:
            v = pipeline.spec_on_trace(planned.formula, letters, modes, planned.policy, states,
                                       t=t, durations=durations, dt=tick)
        except ScenarioError as exc:  # the replayed memory left the policy's tables
            v = {"holds": False, "monitor": "n/a", "verdict": MissionVerdict.FAULTED.value,
                 "detail": str(exc)}
        out.append(v)
    return out


def integration_error(flight, run_spec, t_min: float, min_h0_dt: float | None = None) -> dict:
    r"""Re-fly a run up to shortly after its min h0 to separate numerical error from real dips.

    Two refinements on the same sampling grid:

    * dt/2 with the same control period: only the RK4 integration is refined. For a
      convergent integrator the change bounds the integration error at dt by
      :math:`2\,|h(\Delta t) - h(\Delta t/2)|` (first-order Richardson, conservative for RK4).
    * dt/2 with the control period halved as well: the controller is a sampled-data (zero-order
      hold) implementation of the continuous-time QP, and the worst-case adversary switches at
      the control rate. A dip that shrinks here but not above is the sampled-data gap of the
      controller, not a numerical error: a finding about the controller, never excused.

    ``min_h0_dt`` reuses the campaign's value at dt (the same flight; saves a compilation).

    Parameters
    ----------
    flight : CampaignSetup
        The campaign's shared setup.
    run_spec : RunDraw
        The run to re-fly (its wind draw and index).
    t_min : float
        Time of the run's min h0, s; the re-flights end 5 s after it.
    min_h0_dt : float, optional
        The run's min h0 at dt, m² (None: flown again).

    Returns
    -------
    dict
        ``min_h0_dt``, ``min_h0_dt_half``, ``min_h0_control_period_half`` (m²), ``error_bound``
        and ``richardson_limit`` (m²), ``sampled_data_effect`` (m²), the horizon, dt and control
        period (s).
    """
    from barrierplan.simulation.campaign import fly_chunk

    horizon = min(float(flight.duration), float(t_min) + 5.0)

    from barrierplan.controllers.closed_loop import Timing

    timing = flight.loop.timing

    def fly(dt_div, ctrl_div):
        finer = Timing(dt=timing.dt / dt_div,
                       control_every=max(1, timing.control_every * dt_div // ctrl_div),
                       log_every=timing.log_every * dt_div)
        f = replace(flight, duration=horizon, loop=replace(flight.loop, timing=finer))
        h = float(fly_chunk(f, [run_spec])["min_h0"][0])
        release_compiled()  # each re-flight's loop is flown once (see release_compiled)
        return h

    h_dt = float(min_h0_dt) if min_h0_dt is not None else fly(1, 1)
    h_half = fly(2, 1)
    h_fast = fly(2, 2)
    bound = 2.0 * abs(h_dt - h_half)
    return {"run": int(run_spec.index), "horizon_s": horizon, "dt_s": timing.dt,
            "control_period_s": timing.control_period,
            "min_h0_dt": h_dt, "min_h0_dt_half": h_half, "error_bound": bound,
            "richardson_limit": 2.0 * h_half - h_dt,
            "min_h0_control_period_half": h_fast,
            "sampled_data_effect": h_fast - h_half}


# ----------------------------------------------------------------------------- the campaign


@dataclass(frozen=True)
class CampaignResult:
    """What :func:`campaign` produced.

    Attributes
    ----------
    exit_code : int
        0 when every counted check held and every run finished, else 2.
    summary : dict
        The content of campaign.json.
    out : pathlib.Path
        The output directory.
    messages : tuple of str
        Lines for stderr: an incomplete campaign, failed checks.
    """
    exit_code: int
    summary: dict
    out: Path
    messages: tuple


def _progress_bar(stream=None):
    """Campaign progress: a tqdm bar on a terminal; on a log, a line per tenth of the runs.

    A ``\\r`` bar written into a log file is unreadable, so the bar is drawn only when
    ``stream`` is a terminal (and tqdm, of the campaign extra, is installed).
    """
    stream = sys.stderr if stream is None else stream
    t0 = time.perf_counter()
    tty = hasattr(stream, "isatty") and stream.isatty()
    state: dict = {"bar": None, "next": 0.0}

    def show(done: int, total: int) -> None:
        if tty:
            try:
                from tqdm import tqdm
            except ImportError:
                tqdm = None
            if tqdm is not None:
                if state["bar"] is None:
                    state["bar"] = tqdm(total=total, initial=done, unit="run", desc="campaign",
                                        file=stream)
                else:
                    state["bar"].update(done - state["bar"].n)
                if done >= total:
                    state["bar"].close()
                return
        if done >= state["next"] or done >= total:
            stream.write(f"barrierplan: [{time.perf_counter() - t0:6.1f} s] campaign: "
                         f"{done}/{total} runs flown\n")
            stream.flush()
            state["next"] = done + max(1, total // 10)

    return show


@dataclass(frozen=True)
class CampaignConfig:
    """What one ``barrierplan campaign`` flies and checks.

    Attributes
    ----------
    runs : int
        Monte-Carlo runs N (``wind = "both"``: even runs random, odd runs worst case).
    wind : {"random", "worst-case", "both"}
    duration : float, optional
        Seconds per flight (default: the scenario's).
    chunk : int
        Runs per batch.
    seed : int, optional
        Campaign seed (default: the scenario's).
    falsify_budget : int, optional
        Flights for the CMA-ES search (with ``wind`` worst-case / both); 0 disables it.
        Default: 16.
    falsify_horizon : float, optional
        Seconds of flight each falsification candidate flies (default: min(duration, 60 s));
        the worst case is then replayed over the whole duration.
    replay : bool
        Replay the falsification's worst case as a normal ``run`` into ``out/worst_case``.
    checks : {"all", "safety"}
        ``safety``: the mission's checks (on the observed labels, of the replay) are reported
        but do not decide the exit code — for short smoke-test campaigns.
    """

    runs: int
    wind: str = "both"
    checks: str = "all"
    duration: float | None = None
    chunk: int = 64
    seed: int | None = None
    falsify_budget: int | None = None
    falsify_horizon: float | None = None
    replay: bool = True


def campaign(sc: Scenario, config: CampaignConfig, out, execution=None,
             planned=None) -> CampaignResult:
    """Plan once, fly ``config.runs`` flights, falsify, and write ``out/campaign.json``.

    Parameters
    ----------
    sc : Scenario
    config : CampaignConfig
    out : path
        Campaign folder (``runs.parquet/`` or ``runs.npz/``, ``manifest.json``, ``campaign.json``,
        ``figures/campaign.png``; ``worst_case/`` holds the replayed falsification).
    execution : barrierplan.simulation.campaign.Execution, optional
        Executor, workers, resume, progress, ``time_limit`` (stop launching chunks after that
        many seconds: an honest partial campaign that ``resume`` continues; the exit code
        says it is incomplete). Default: local, one worker.
    planned : PlanningResult, optional
        Reuse a plan (tests).

    Returns
    -------
    CampaignResult
        ``exit_code`` 0 when every run is safe and satisfies the mission on its observed trace,
        2 otherwise (``messages`` say why).
    """
    from barrierplan.simulation import campaign as camp

    execution = camp.Execution() if execution is None else execution
    runs, wind, duration, chunk = config.runs, config.wind, config.duration, config.chunk
    seed, falsify_budget, falsify_horizon = config.seed, config.falsify_budget, config.falsify_horizon
    replay, time_limit, executor = config.replay, execution.time_limit, execution.executor
    workers = execution.workers
    t_wall = time.perf_counter()
    out = Path(out)
    seed = sc.seed if seed is None else int(seed)
    if duration is not None and not (duration > 0 and math.isfinite(duration)):
        raise ScenarioError(f"--duration must be a positive number of seconds, got {duration}")
    if time_limit is not None and not time_limit > 0:
        raise ScenarioError(f"--time-limit must be > 0 s, got {time_limit}")
    spec = camp.DrawPlan(runs=int(runs), seed=seed, wind=wind, chunk=int(chunk))
    t0 = time.perf_counter()
    if planned is None:
        planned = pipeline.plan(sc)
    plan_s = time.perf_counter() - t0
    if not planned.result.realizable:
        raise ScenarioError(f"the mission is unrealizable on the abstraction; nothing to fly "
                            f"({planned.result.diagnosis.message})")
    flight, index = flight_for(sc, planned, duration=duration)

    result = camp.run_campaign(flight, spec, out, replace(
        execution, workers=workers if executor == "local" else 1))
    # The checks below fly runs of other shapes (one run, dt/2, the falsification's batches):
    # the chunks' loop is not flown again in this process (see release_compiled).
    release_compiled()
    limit_stop = time_limit is not None and not result.complete
    cols = result.columns
    n = len(cols.get("run", []))
    summary: dict = {
        "command": "campaign", "scenario": sc.name, "specification": sc.specification,
        "runs_requested": spec.runs, "runs": n, "complete": bool(result.complete),
        "wind": wind, "seed": seed, "chunk": spec.chunk, "executor": executor,
        "workers": workers if executor == "local" else None,
        "duration_s": flight.duration, "dt_s": flight.loop.timing.dt,
        "log_every": flight.loop.timing.log_every,
        "disturbance_bound_n": flight.bound, "abstract_states": int(planned.result.abstraction.n_states),
    }
    messages: list[str] = []
    checks: dict = {}
    if n:
        summary.update(_statistics(cols, flight, planned, index, spec))
        verdicts = mission_verdicts(cols, flight, planned, index)
        holds = np.array([v["holds"] for v in verdicts])
        undecided = np.array([MissionVerdict(v["verdict"]) in _UNDECIDED for v in verdicts])
        summary["mission"] = {
            "holds": int(holds.sum()), "violations": int((~holds & ~undecided).sum()),
            "undecided_too_short": int(undecided.sum()),
            "violating_runs": [int(cols["run"][i]) for i in np.nonzero(~holds & ~undecided)[0][:20]],
            "example_detail": next((v["detail"] for v in verdicts if not v["holds"]), None),
        }
        worst_i = int(np.argmin(cols["min_h0"]))
        run_spec = camp.RunDraw.from_columns(cols, worst_i)
        ie = integration_error(flight, run_spec, float(cols["t_min_h0"][worst_i]),
                               min_h0_dt=float(cols["min_h0"][worst_i]))
        summary["integration_error"] = ie
        checks = _checks(summary, flight)
    fams = ("worst-case", "both")
    budget = 16 if falsify_budget is None else int(falsify_budget)
    if wind in fams and budget > 0:
        horizon = min(flight.duration, 60.0) if falsify_horizon is None else float(falsify_horizon)
        if not (horizon > 0 and math.isfinite(horizon)):
            raise ScenarioError(f"--falsify-horizon must be a positive number of seconds, got {horizon}")
        summary["falsification"] = _falsify(sc, flight, planned, budget, seed, out, replay,
                                            min(horizon, flight.duration))
        f = summary["falsification"]
        fe = f["integration_error"]
        f_tol = fe["error_bound"] if (fe["error_bound"] <= 0.01 * float(flight.loop.barrier.epsilon) ** 2
                                      and fe["min_h0_dt_half"] >= fe["min_h0_dt"] - 1e-12) else 0.0
        checks["falsification_worst_case_safe"] = {
            "ok": f["min_h0"] >= -(f_tol + pipeline.H0_TOLERANCE)
            and f.get("replay", {}).get("obstacle_samples", 0) == 0,
            "detail": f"worst min h0 found {f['min_h0']:.4g} after {f['evaluations']} flights ({f['method']})",
        }
        if "replay" in f:
            checks["falsification_replay_mission"] = {
                "ok": bool(f["replay"]["spec_holds_on_trace"]),
                "detail": f"replayed as `barrierplan run` -> {f['replay']['out']}",
            }
    fly_s = result.fly_s
    steps = n * flight.steps_per_run
    flown_runs = sum(r for _, r in result.finished_at)
    overall = flown_runs / result.wall_s if flown_runs > 0 and result.wall_s > 0 else None
    rate_runs = result.steady_runs_per_s or overall
    summary["timing"] = {
        "plan_s": plan_s, "wall_s": time.perf_counter() - t_wall, "campaign_wall_s": result.wall_s,
        "chunk_compute_s": fly_s, "chunks_flown_now": result.chunks_flown,
        "chunks_resumed": result.chunks_resumed,
        # Over the campaign's wall time (compilation included), and in steady state (each
        # process's later chunks; None when no process flew two chunks).
        "flights_per_s_with_compile": overall,
        "closed_loop_steps_per_s_with_compile": overall * flight.steps_per_run if overall else None,
        "flights_per_s_steady": result.steady_runs_per_s,
        "flights_per_s": rate_runs,
        "closed_loop_steps_per_s": rate_runs * flight.steps_per_run if rate_runs else None,
        "rate_basis": "steady state" if result.steady_runs_per_s else "including compilation",
        "steps_per_run": flight.steps_per_run, "steps_total": steps,
        "cpu_count": os.cpu_count(),
    }
    rate = summary["timing"]["closed_loop_steps_per_s"]
    if rate:
        full = 1000 * 300_000
        summary["timing"]["projected_wall_s_1000_runs_300s"] = full / rate
    if config.checks == "safety":
        # safety only: the mission's checks are reported but do not decide the exit code
        for name in _MISSION_CHECKS & set(checks):
            checks[name] = dict(checks[name], counted=False)
    summary["checks"] = checks
    summary["checks_asked"] = config.checks
    if limit_stop or not result.complete:
        messages.append(f"campaign incomplete: {n} of {spec.runs} runs finished"
                        + (f" within --time-limit {time_limit:g} s" if limit_stop else "")
                        + "; rerun with --resume to continue")
    for name, c in checks.items():
        if not c["ok"] and c.get("counted", True):
            messages.append(f"check failed: {name}: {c['detail']}")
    ok = n == spec.runs and bool(result.complete) and all(
        c["ok"] for c in checks.values() if c.get("counted", True))
    summary["ok"] = ok
    if n:
        from barrierplan.report.campaign import plot_campaign

        plot_campaign(out / "figures" / "campaign.png", cols["min_h0"], cols["clearance"],
                      cols["family"], title=f"{sc.name}: {n} runs, wind {wind}")
        summary["figure"] = str(out / "figures" / "campaign.png")
    pipeline.write_json(out / "campaign.json", _finite(summary))
    if n:
        from barrierplan.report.campaign import write_campaign_report

        write_campaign_report(out)
    return CampaignResult(exit_code=0 if ok else 2, summary=summary, out=out, messages=tuple(messages))


def _finite(o):
    """JSON has no inf/NaN: write them as strings (campaign.json stays strict JSON)."""
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, (float, np.floating)) and not math.isfinite(float(o)):
        return str(float(o))
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.bool_):
        return bool(o)
    return o


def _statistics(cols: dict, flight, planned, index, spec) -> dict:
    from barrierplan.simulation.campaign import N_STATUS

    k = int(np.argmin(cols["min_h0"]))
    obst = np.asarray(cols["obstacle_samples"])
    counts = np.asarray(cols["status_counts"]).reshape(len(cols["run"]), N_STATUS)
    total = counts.sum(axis=0)
    samples = int(np.asarray(cols["samples"]).sum())
    fams = {f: int(np.sum(cols["family"] == f)) for f in sorted(set(cols["family"].tolist()))}
    per_family = {}
    for f in fams:
        m = cols["family"] == f
        per_family[f] = {"runs": fams[f], "min_h0": float(np.min(cols["min_h0"][m])),
                         "min_clearance_m": float(np.min(cols["clearance"][m])),
                         "max_deviation_m": float(np.max(cols["max_deviation"][m]))}
    props = flight.regions.propositions
    targets = pipeline.mission_targets(planned.formula)
    entries = np.asarray(cols["entries"]).reshape(len(cols["run"]), len(props))
    return {
        "families": fams,
        "per_family": per_family,
        "min_h0": {"value": float(cols["min_h0"][k]), "run": int(cols["run"][k]),
                   "family": str(cols["family"][k]), "t_s": float(cols["t_min_h0"][k])},
        "min_h1": float(np.min(cols["min_h1"])),
        "max_deviation_m": float(np.max(cols["max_deviation"])),
        "epsilon": float(flight.loop.barrier.epsilon),
        "min_clearance_m": float(np.min(cols["clearance"])),
        "obstacle_hits": {"runs": int(np.sum(obst > 0)), "samples": int(obst.sum()),
                          "runs_list": [int(r) for r in cols["run"][obst > 0][:20]]},
        "min_target_entries": {p: int(entries[:, props.index(p)].min()) for p in targets if p in props},
        "qp": {
            "samples": samples,
            "status_counts": {name: int(total[i]) for i, name in enumerate(STATUS_NAMES)},
            "status_other": int(np.asarray(cols["status_other"]).sum()),
            "accounted": bool(int(total.sum()) == samples and int(np.asarray(cols["status_other"]).sum()) == 0),
            "infeasible_samples": int(total[2] + total[3]),
            "runs_with_infeasible": int(np.sum((counts[:, 2] + counts[:, 3]) > 0)),
            "max_slack": float(np.max(cols["max_slack"])),
            "note": "statuses of the logged filter calls (one every log_every integration steps)",
        },
        "nonfinite_runs": int(np.sum(~np.asarray(cols["all_finite"], bool))),
        "diverged_runs": int(np.sum(~(np.asarray(cols["max_deviation"]) <= 10 * flight.loop.barrier.epsilon))),
        "diverged_runs_list": [int(r) for r in
                               cols["run"][~(np.asarray(cols["max_deviation"]) <= 10 * flight.loop.barrier.epsilon)][:20]],
        "controller_faults": int(np.asarray(cols["faults"]).sum()),
        "max_disturbance_n": float(np.max(cols["max_disturbance"])),
        "max_drawn_peak_n": float(np.max(cols["wind_peak"])),
        "event_overflows": int(np.sum(np.asarray(cols["n_events"]) > cols["ev_sample"].shape[1])),
        "barrier_active_fraction_mean": float(np.mean(cols["barrier_active_fraction"])),
    }


def _checks(s: dict, flight) -> dict:
    ie = s["integration_error"]
    eps2 = float(flight.loop.barrier.epsilon) ** 2
    # The error bound excuses a dip below 0 only when it is a credible numerical error: small
    # (at most 1 % of h0's range eps^2) and the dip not deeper at dt/2 than at dt.
    credible = (ie["error_bound"] <= 0.01 * eps2
                and ie["min_h0_dt_half"] >= ie["min_h0_dt"] - 1e-12)
    tol = (ie["error_bound"] if credible else 0.0) + pipeline.H0_TOLERANCE
    m = s["mission"]
    eps = float(flight.loop.barrier.epsilon)
    return {
        "deviation_within_epsilon": {
            "ok": s["max_deviation_m"] <= eps * (1 + 1e-3),
            "detail": (f"max |r - r0| = {s['max_deviation_m']:.4g} m, epsilon = {eps:g}; "
                       f"{s['diverged_runs']} runs diverged (|r - r0| > 10 epsilon)")},
        "no_obstacle_hits": {"ok": s["obstacle_hits"]["samples"] == 0,
                             "detail": f"{s['obstacle_hits']['runs']} runs, {s['obstacle_hits']['samples']} samples inside obstacles"},
        "min_h0_nonnegative": {
            "ok": s["min_h0"]["value"] >= -tol,
            "detail": (f"min h0 {s['min_h0']['value']:.3g} (run {s['min_h0']['run']}, "
                       f"{s['min_h0']['family']}, t = {s['min_h0']['t_s']:.2f} s); integration error "
                       f"bound {ie['error_bound']:.2g} (min h0 at dt/2: {ie['min_h0_dt_half']:.3g})"
                       + ("" if credible else "; not a credible numerical error, not excused")
                       + (f"; with the control period halved min h0 is {ie['min_h0_control_period_half']:.3g} "
                          "(a dip that shrinks there is the sampled-data gap of the controller)"
                          if s["min_h0"]["value"] < -tol else ""))},
        "no_nan": {"ok": s["nonfinite_runs"] == 0, "detail": f"{s['nonfinite_runs']} runs with non-finite values"},
        "qp_status_accounted": {"ok": s["qp"]["accounted"],
                                "detail": f"{s['qp']['status_counts']}, other {s['qp']['status_other']}"},
        "no_controller_faults": {"ok": s["controller_faults"] == 0,
                                 "detail": f"{s['controller_faults']} faulted samples"},
        "disturbance_within_bound": {"ok": s["max_disturbance_n"] <= flight.bound + 1e-9
                                     and s["max_drawn_peak_n"] <= flight.bound + 1e-9,
                                     "detail": f"max |d_i| {s['max_disturbance_n']:.2f} N, bound {flight.bound:g} N"},
        "mission_on_observed_labels": {
            "ok": m["violations"] == 0 and m["undecided_too_short"] == 0,
            "detail": (f"{m['holds']} hold, {m['violations']} violated, {m['undecided_too_short']} "
                       f"too short to close the policy's cycle (raise --duration)")},
    }


def _falsify(sc, flight, planned, budget, seed, out: Path, replay: bool, horizon: float) -> dict:
    from barrierplan.simulation import campaign as camp
    from barrierplan.simulation.falsify import falsify

    try:
        import cma  # noqa: F401
        method = "cma"
    except ImportError:
        method = "random"
    popsize = 8 if budget >= 16 else max(2, budget // 2)
    search = replace(flight, duration=horizon)
    res = falsify(search, budget=budget, popsize=popsize, seed=seed, method=method)
    release_compiled()  # the search's batches are not flown again (see release_compiled)
    d = res.to_dict()
    d["horizon_s"] = horizon
    leg = flight.initial_leg()
    from barrierplan.barriers.reference import reference

    x0 = np.zeros(12)
    x0[:3] = np.asarray(reference(leg, 0.0))
    spec = camp.RunDraw(index=-1, family="falsify", x0=tuple(x0), wind=res.wind)
    d["integration_error"] = integration_error(search, spec, res.t_min_h0, min_h0_dt=res.min_h0)
    if replay:
        sc_w = replace(with_wind(sc, res.wind.profiles()), duration=float(flight.duration),
                       name=f"{sc.name}-worst-case")
        outcome = pipeline.run(sc_w, compare=False)
        folder = out / "worst_case"
        pipeline.write_outputs(folder, sc_w, outcome)
        s = outcome.summary
        d["replay"] = {"out": str(folder), "exit_code": outcome.exit_code,
                       "min_h0": s.get("min_h0"), "obstacle_samples": s.get("obstacle_samples"),
                       "spec_holds_on_trace": bool(s.get("spec_holds_on_trace")),
                       "failed_checks": [k for k, c in s.get("checks", {}).items() if not c["ok"]]}
    return d


# ----------------------------------------------------------------------------- RotorPy


def run_on_rotorpy(sc: Scenario, planned, duration: float | None = None, *,
                   motor_time_constant: float = 0.005, aero: bool = False) -> dict:
    """Fly the planned hybrid controller on RotorPy's ``Multirotor`` and check it like ``run``.

    Returns a dict with ``summary`` (the fields of summary.json that apply, plus ``plant`` and
    ``model_differences``) and ``trace`` (a :class:`~barrierplan.simulation.trace.Trace`).
    For ``barrierplan run --plant rotorpy``.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    planned : barrierplan.pipeline.PlanningResult
        The realizable plan (:func:`barrierplan.pipeline.plan`).
    duration : float, optional
        Flight time, s (default: the scenario's).
    motor_time_constant : float, optional
        RotorPy's first-order motor lag, s (default 0.005).
    aero : bool, optional
        True adds RotorPy's parasitic and rotor drag (default False, as in eq. (12)).

    Returns
    -------
    dict
        ``summary`` and ``trace``, as above.

    Raises
    ------
    barrierplan.errors.Error
        RotorPy is not installed (with the pip command), or the plan is unrealizable.
    """
    from barrierplan.simulation.rotorpy_plant import MODEL_DIFFERENCES, fly_rotorpy

    require_quadrotor(sc, "--plant rotorpy")
    if not planned.result.realizable:
        raise ScenarioError("the mission is unrealizable on the abstraction; nothing to fly")
    duration = float(sc.duration if duration is None else duration)
    supervisor, index = pipeline.hybrid_supervisor(sc, planned)
    t0 = time.perf_counter()
    trace, info = fly_rotorpy(
        sc.closed_loop(), supervisor, sc.wind_model(),
        pipeline.hover_state(sc.start.position), duration,
        motor_time_constant=motor_time_constant, aero=aero)
    wall = time.perf_counter() - t0
    metrics = pipeline.flight_metrics(sc, trace, planned.formula)
    spec, faults = pipeline.mission_on_trace(sc, planned, trace, index["states"])
    summary = dict(metrics)
    summary.update({
        "plant": "rotorpy", "rotorpy": info, "wall_s": wall,
        "spec_holds_on_trace": bool(spec["holds"]), "spec_on_trace": spec,
        "controller_faults": faults, "model_differences": MODEL_DIFFERENCES,
        "safe": bool(metrics["obstacle_samples"] == 0 and metrics["min_h0"] >= -1e-3
                     and metrics["all_finite"]),
    })
    return {"summary": summary, "trace": trace}
