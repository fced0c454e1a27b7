"""Planning benchmark: barrierplan's planner on a family of maps, against OMPL 2.0 in the same run.

Peer install: ``.venv/bin/pip install ompl`` (OMPL 2.0.1, a manylinux wheel, nothing to build;
without it the OMPL columns say "not installed" and the rest still runs).

Run (from the repository root)::

    JAX_ENABLE_X64=1 .venv/bin/python benchmarks/bench_planning.py [--quick | --seeds N]
        [--maps a,g,forest] [--ompl-time S] [--no-ompl] [--time-budget S]

(from a git worktree that shares another checkout's .venv, add ``PYTHONPATH=src`` so that
the worktree's barrierplan is the one measured; the header prints which one it is).

What it measures, per map of ``planning_maps.py`` (families a-g: two rooms and a doorway of
4.6-8 m, stations between pillars, a 4.5 m slot with clearance 0, a maze, a forest of 50
boxes, a 200 m workspace, and three blocked maps), per mission (surveillance
``G !obstacle & GF t1 & GF t2 (& GF t3)``, ordering ``G !obstacle & F(t1 & F(t2 & F t3))``)
and per seed (default 20; the seed drives the planner and, for seeded maps, the geometry):

1. an independent decision of whether the free space connects the start to every target's
   centre box (``planning_maps.free_space``: a flood fill of the arrangement grid of the
   inflated obstacle boxes, numpy/scipy only): "connected" or "blocked", both sound;
2. ``pipeline.plan(scenario.from_dict(raw))``, the stable entry point: realizable?, wall and
   CPU time (``time.process_time``, all threads of this process), certified legs, waypoints,
   the roadmap's own time (``stats.times['geometry'] + ['sampling']``: the free-space map and the
   sampled roadmap, when the planner reports them) and
   ``diagnosis_kind`` (when the planner has one). One plan of a small map first warms the
   JAX compilation cache (persistent, ``BARRIERPLAN_JAX_CACHE``) and the compiled kernels;
   the leg certifier's in-process verdict cache is cleared before every timed plan, since a
   user plans a mission in a fresh process (the two missions of a map share its roadmap);
3. the peer, OMPL 2.0 on the same geometry (``ompl_peer.py``): PRM* and RRT-Connect, with a
   state validity checker and motion validator that use barrierplan's exact tube-vs-box
   distance (``segment_box_distance`` > rho), timing a route from the start to every target's
   centre box. barrierplan's time also covers leg certification, the abstraction and the
   synthesis; its roadmap time (geometry + sampling) is the like-for-like figure next to OMPL's.

Prints a line per run, then a table per map and mission: free space (independent), success,
median and max planning time, CPU time, certified legs, waypoints, OMPL's success and time,
and the ratios. Targets, each miss printed as a ``TARGET MISSED`` line: every seed realizable
on maps whose free space connects what the mission needs, UNREALIZABLE on blocked ones, and
planning at most 10 s (surveillance) / 20 s (ordering) per run with a warm cache; the last
column names the targets a row missed. Always exits 0: it is a benchmark. On this machine
``--quick`` takes about 3 minutes and the default 20 seeds about 30 (with today's planner,
which gives up within seconds; a planner that spends its 60 s budget on a failing map takes
longer); ``--maps`` keeps a trial short.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ompl_peer  # noqa: E402
import planning_maps as maps  # noqa: E402
from timing import children_cpu  # noqa: E402

from barrierplan import errors, pipeline, scenario  # noqa: E402

TARGET_S = {"surveillance": 10.0, "ordering": 20.0}


def _roadmap_s(times):
    """barrierplan's geometric roadmap time: the free-space map and the sampling (no legs)."""
    if "sampling" not in times:
        return None
    return times["sampling"] + times.get("geometry", 0.0)


def _kind(kind):
    """The diagnosis kind as text (an enum's value, or whatever the planner gave)."""
    return getattr(kind, "value", kind)


def _message(diagnosis):
    """The diagnosis as text (its ``message`` when it is a value, else itself)."""
    return getattr(diagnosis, "message", diagnosis)


@dataclass
class Run:
    key: str
    mission: str
    seed: int
    verdict: str
    realizable: bool | None
    wall: float
    cpu: float
    legs: int | None
    waypoints: int | None
    sampling: float | None
    kind: str | None
    error: str | None = None
    diagnosis: str | None = None


@dataclass
class Peer:
    ok: dict = field(default_factory=dict)  # planner -> list of bool per seed (all targets)
    seconds: dict = field(default_factory=dict)  # planner -> list of summed seconds per seed
    cpu: dict = field(default_factory=dict)  # planner -> list of summed CPU seconds per seed
    note: str | None = None


def _load() -> str:
    try:
        return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    except OSError:
        return "load average n/a"


def _fmt(x, spec=".2f", none="-"):
    return none if x is None else format(x, spec)


def _median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def _warm_up() -> None:
    """One plan of a small open map: compiles the certifier (persistent cache) before timing."""
    geom = maps.Geometry(((0, 0, 0), (24.0, 16.0, 10.0)),
                         (maps._box("o1", (11, 0, 0), (13, 4, 10)),),
                         (maps._box("t1", (16, 4, 2), (22, 10, 8)),
                          maps._box("t2", (2, 8, 2), (8, 14, 8))), (4.0, 4.0, 5.0))
    raw = maps.scenario_dict(geom, maps.missions(2)["surveillance"], 0, name="warm-up")
    t0, c0 = time.perf_counter(), time.process_time()
    out = pipeline.plan(scenario.from_dict(raw))
    print(f"warm-up (24 x 16 x 10 m, one obstacle, 2 targets; not counted): realizable="
          f"{out.result.realizable} {time.perf_counter() - t0:.2f} s wall, "
          f"{time.process_time() - c0:.2f} s CPU", flush=True)


def _certificate_cache() -> dict | None:
    """The leg certifier's in-process verdict cache (keyed by displacement and duration), if any."""
    try:
        from barrierplan.barriers import verify
    except ImportError:
        return None
    cache = getattr(verify, "_CACHE", None)
    return cache if isinstance(cache, dict) else None


def _plan(raw: dict, key: str, mission: str, seed: int, verdict: str) -> Run:
    sc = scenario.from_dict(raw)  # a ScenarioError here is a bug in planning_maps: not caught
    cache = _certificate_cache()
    if cache is not None:  # a user plans each mission in a fresh process: no verdicts carried
        cache.clear()      # over from the other mission on the same roadmap
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        out = pipeline.plan(sc)
    except (errors.SolverError, errors.VerificationError) as exc:
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return Run(key, mission, seed, verdict, None, wall, cpu, None, None, None, None,
                   error=f"{type(exc).__name__}: {exc}")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    res = out.result
    stats = getattr(res, "stats", None)
    times = getattr(stats, "times", None) or {}
    kind = getattr(res, "diagnosis_kind", None)  # a DiagnosisKind (an enum), or None
    diagnosis = None if res.realizable else getattr(res, "diagnosis", None)  # a Diagnosis
    return Run(key, mission, seed, verdict, bool(res.realizable), wall, cpu,
               getattr(stats, "certified_legs", None), getattr(stats, "waypoints", None),
               _roadmap_s(times), _kind(kind), diagnosis=_message(diagnosis))


def _peer_instance(geom: maps.Geometry, fs: maps.FreeSpace) -> dict:
    w = np.asarray(maps.WEIGHTS, float)
    radius = maps.EPSILON + geom.clearance  # weighted metres, as the roadmap grows its balls
    rho = radius / np.sqrt(w)
    eps = maps.EPSILON / np.sqrt(w)
    lo, hi = np.asarray(geom.workspace[0]), np.asarray(geom.workspace[1])
    targets = [[n, list(np.add(tlo, eps)), list(np.subtract(thi, eps)), list(fs.goal_points[n])]
               for n, tlo, thi in geom.targets if n in fs.needed]
    return {"weights": list(w), "radius": radius, "start": list(geom.start),
            "obstacles": [[list(a), list(b)] for _, a, b in geom.obstacles],
            "domain": [list(lo + rho), list(hi - rho)], "targets": targets}


def _run_peer(instances: list[dict], seed: int, time_limit: float) -> list[dict] | str:
    """OMPL in a child process (see ompl_peer: a guard against a PRM deadlock); or a reason."""
    n_queries = sum(len(i["targets"]) for i in instances)
    timeout = 2 * n_queries * time_limit + 60.0
    with tempfile.TemporaryDirectory(prefix="bench_planning_ompl_") as tmp:
        job, res = os.path.join(tmp, "job.json"), os.path.join(tmp, "out.json")
        with open(job, "w", encoding="utf-8") as f:
            json.dump({"seed": seed, "time_limit": time_limit, "instances": instances}, f)
        script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "ompl_peer.py")
        try:
            proc = subprocess.run([sys.executable, script, job, res], capture_output=True,
                                  text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return f"OMPL child timed out after {timeout:.0f} s (deadlock?)"
        if proc.returncode != 0 or not os.path.exists(res):
            return f"OMPL child exited {proc.returncode}: {proc.stderr.strip()[-300:]}"
        with open(res, encoding="utf-8") as f:
            return json.load(f)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 per map (default 20)")
    ap.add_argument("--quick", action="store_true", help="2 seeds")
    ap.add_argument("--maps", default=None,
                    help="comma list of families (a-g) and/or map keys (default: all)")
    ap.add_argument("--ompl-time", type=float, default=5.0,
                    help="OMPL time limit per query, s (default 5)")
    ap.add_argument("--no-ompl", action="store_true", help="skip the OMPL peer")
    ap.add_argument("--time-budget", type=float, default=None,
                    help="write [planner] time_budget = S into every map (default: the "
                         "planner's own); changes what is measured, for short trial runs")
    args = ap.parse_args()
    seeds = list(range(2 if args.quick else args.seeds))
    selected = maps.select(args.maps)
    ompl_version = None if args.no_ompl else ompl_peer.available()

    print(f"bench_planning: {_load()} (before); {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}, barrierplan from "
          f"{os.path.dirname(os.path.dirname(pipeline.__file__))}")
    print(f"maps: {', '.join(m.key for m in selected)}; seeds {seeds[0]}..{seeds[-1]}; "
          f"peer: {'skipped' if args.no_ompl else ('OMPL ' + ompl_version) if ompl_version else 'OMPL not installed (pip install ompl)'}"
          + (f"; [planner] time_budget = {args.time_budget:g} s written into every map"
             if args.time_budget is not None else ""), flush=True)
    t_all, c_all, k_all = time.perf_counter(), time.process_time(), children_cpu()
    _warm_up()
    print("leg certificates: " + ("the in-process verdict cache is cleared before each timed "
                                  "plan (the compiled kernels stay)" if _certificate_cache()
                                  is not None else "no in-process verdict cache found"))

    runs: list[Run] = []
    peers: dict[str, Peer] = {}
    verdicts: dict[str, dict[int, str]] = {}
    notes: list[str] = []
    for spec in selected:
        instances, peer_seeds = [], []
        verdicts[spec.key] = {}
        for seed in seeds:
            geom = spec.build(seed)
            problems = maps.check_map(spec, geom)
            if problems:
                raise SystemExit(f"planning_maps bug, {spec.key} seed {seed}: {problems}")
            ms = maps.missions(len(geom.targets))
            fs = maps.free_space(maps.scenario_dict(geom, ms["surveillance"], seed,
                                                    name=spec.key))
            verdicts[spec.key][seed] = fs.verdict
            if fs.verdict != spec.intent:
                notes.append(f"NOTE: {spec.key} seed {seed}: generator intent {spec.intent}, "
                             f"independent check says {fs.verdict} "
                             f"(outer {fs.outer_reached}, inner {fs.inner_reached})")
            for mission, formula in ms.items():
                raw = maps.scenario_dict(geom, formula, seed, name=f"{spec.key}-{seed}",
                                         time_budget=args.time_budget)
                r = _plan(raw, spec.key, mission, seed, fs.verdict)
                runs.append(r)
                extra = (f" error={r.error}" if r.error else
                         "" if r.realizable else f" diagnosis: {(r.diagnosis or '')[:160]}")
                print(f"  {spec.key} seed {seed} {mission}: free space {fs.verdict}; "
                      f"realizable={r.realizable} {r.wall:.2f} s wall {r.cpu:.2f} s CPU "
                      f"legs={r.legs} waypoints={r.waypoints} sampling={_fmt(r.sampling)} s "
                      f"kind={r.kind}{extra}", flush=True)
            if ompl_version:
                instances.append(_peer_instance(geom, fs))
                peer_seeds.append(seed)
        if ompl_version:
            peer = peers[spec.key] = Peer()
            res = _run_peer(instances, peer_seeds[0], args.ompl_time)
            if isinstance(res, str):
                peer.note = res
                print(f"  {spec.key} OMPL: {res}", flush=True)
                continue
            for seed, out in zip(peer_seeds, res):
                for planner in ("prm", "rrtc"):
                    q = out[planner]
                    ok = bool(q) and all(v["ok"] for v in q.values())
                    peer.ok.setdefault(planner, []).append(ok)
                    peer.seconds.setdefault(planner, []).append(
                        sum(v["seconds"] for v in q.values()))
                    peer.cpu.setdefault(planner, []).append(
                        sum(v.get("cpu", 0.0) for v in q.values()))
                print(f"  {spec.key} seed {seed} OMPL: PRM* "
                      + " ".join(f"{n}={'ok' if v['ok'] else 'FAIL'}/{v['seconds']:.3f}s"
                                 f"(CPU {v.get('cpu', 0.0):.3f}s)"
                                 for n, v in out["prm"].items())
                      + "; RRT-Connect "
                      + " ".join(f"{n}={'ok' if v['ok'] else 'FAIL'}/{v['seconds']:.3f}s"
                                 f"(CPU {v.get('cpu', 0.0):.3f}s)"
                                 for n, v in out["rrtc"].items())
                      + f"; {out['motion_checks']} motion checks, "
                        f"{out['exact_tube_box_tests']} exact tube-box tests", flush=True)

    _report(selected, seeds, runs, peers, verdicts, ompl_version, args)
    for n in notes:
        print(n)
    print(f"total {time.perf_counter() - t_all:.0f} s; {_load()} (after)")
    print(f"  total CPU: {time.process_time() - c_all:.0f} s this process, "
          f"{children_cpu() - k_all:.0f} s OMPL child processes")
    return 0


def _report(selected, seeds, runs, peers, verdicts, ompl_version, args) -> None:
    print()
    print(f"Planning per map and mission, {len(seeds)} seeds (free space: the independent "
          f"flood fill; time: pipeline.plan wall s, which includes leg certification, "
          f"abstraction and synthesis; 'roadmap' is its stats.times['geometry'] + ['sampling']; OMPL: "
          f"time to routes from the start to all targets, summed, medians over the seeds where "
          f"all were found, {args.ompl_time:g} s limit per query):")
    print("| map | mission | free space | realizable | median s | max s | median CPU s "
          "| legs | waypoints | roadmap s | PRM* ok | PRM* s | RRT-C ok | RRT-C s "
          "| plan / PRM* | roadmap / PRM* | targets | PRM* CPU s | RRT-C CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    misses = []
    for spec in selected:
        vs = verdicts[spec.key]
        counts = {v: sum(1 for x in vs.values() if x == v) for v in sorted(set(vs.values()))}
        free = ", ".join(f"{v} {c}" if len(counts) > 1 else v for v, c in counts.items())
        peer = peers.get(spec.key)
        for mission in ("surveillance", "ordering"):
            rs = [r for r in runs if r.key == spec.key and r.mission == mission]
            n_ok = sum(1 for r in rs if r.realizable)
            walls = [r.wall for r in rs]
            med, mx = _median(walls), max(walls)
            med_samp = _median([r.sampling for r in rs])
            cols = []
            cpu_cols = []
            ratio_plan = ratio_samp = "-"
            for planner in ("prm", "rrtc"):
                if not ompl_version:
                    cols += ["n/a", "n/a"]
                    cpu_cols.append("n/a")
                    continue
                if peer is None or peer.note:
                    cols += ["error", "-"]
                    cpu_cols.append("-")
                    continue
                oks, secs = peer.ok[planner], peer.seconds[planner]
                good = [s for s, o in zip(secs, oks) if o]
                cols += [f"{sum(oks)}/{len(oks)}", _fmt(_median(good), ".3f")]
                cpu_cols.append(_fmt(_median([c for c, o in zip(peer.cpu[planner], oks) if o]),
                                     ".3f"))
                won = [r for r in rs if r.realizable]  # ratios only where both found routes
                if planner == "prm" and good and won and _median(good) > 0:
                    m = _median(good)
                    ratio_plan = f"{_median([r.wall for r in won]) / m:.0f}x"
                    samp = _median([r.sampling for r in won])
                    if samp is not None:
                        ratio_samp = f"{samp / m:.1f}x"
            row: list[str] = []
            for r in rs:
                run = f"TARGET MISSED: {spec.key} {mission} seed {r.seed}"
                if r.verdict == "connected" and not r.realizable:
                    why = r.error or f"UNREALIZABLE ({r.kind or (r.diagnosis or '')[:120]})"
                    misses.append((run, "free space connects every target, planner says " + why))
                    row.append("success")
                if r.verdict == "blocked" and r.realizable:
                    misses.append((run, "REALIZABLE although the free space is blocked (unsound!)"))
                    row.append("UNSOUND")
                if r.verdict == "blocked" and r.error:
                    misses.append((run, f"{r.error} instead of UNREALIZABLE"))
                    row.append("error")
                if r.wall > TARGET_S[mission]:
                    misses.append((run, f"planning took {r.wall:.1f} s > {TARGET_S[mission]:g} s"))
                    row.append("time")
            flag = ("MISSED: " + ", ".join(sorted(set(row)))) if row else "met"
            print(f"| {spec.key} | {mission} | {free} | {n_ok}/{len(rs)} | {med:.2f} | {mx:.2f} "
                  f"| {_median([r.cpu for r in rs]):.2f} | {_fmt(_median([r.legs for r in rs]), 'g')} "
                  f"| {_fmt(_median([r.waypoints for r in rs]), 'g')} | {_fmt(med_samp)} "
                  f"| {' | '.join(cols)} | {ratio_plan} | {ratio_samp} | {flag} "
                  f"| {' | '.join(cpu_cols)} |")
    print("(plan / PRM*: barrierplan's median planning time over its realizable seeds, "
          "certification and synthesis included, over PRM*'s median route time over the seeds "
          "it routed; roadmap / PRM*: the same with barrierplan's roadmap time alone, the "
          "like-for-like ratio. On blocked maps OMPL can only time out: it cannot prove that no "
          "route exists. PRM* / RRT-C CPU s: the same medians in CPU time of the OMPL child, "
          "all its threads.)")
    print()
    missed_runs = {run for run, _ in misses}
    print(f"targets: {len(runs) - len(missed_runs)} of {len(runs)} runs met every target; "
          f"{len(misses)} misses in {len(missed_runs)} runs")
    for run, why in misses:
        print(f"{run}: {why}")


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.exit(code)
