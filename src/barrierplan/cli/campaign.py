"""``barrierplan campaign``: Monte-Carlo and worst-case flights of the synthesized controller."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ._common import (
    EXTRAS,
    add_output_options,
    announce_report_fallback,
    check_duration,
    check_mission,
    installed,
    load_scenario,
    print_summary,
    require,
    stages,
    warn,
)


def register(sub) -> None:
    """Add the ``campaign`` subcommand to the top-level parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`barrierplan.cli.build_parser`; the new parser's ``handler``
        default is what :func:`barrierplan.cli.main` calls.
    """
    p = sub.add_parser(
        "campaign",
        help="fly N runs of the synthesized controller under drawn and worst-case winds (local or Dask)",
        description=(
            "Plan and synthesize the scenario's mission once, then fly N runs of the hybrid "
            "controller with winds drawn inside the disturbance set D (random: turbulence, gust, "
            "sinusoid, constant; worst-case: the adversary of the robust barrier condition) and "
            "initial states drawn inside the initial barrier set, plus a CMA-ES falsification "
            "whose worst case is replayed as a normal run. Results stream to DIR/runs.parquet "
            "per chunk (--resume continues an interrupted campaign); DIR/campaign.json and "
            "DIR/figures/campaign.png summarize. Exit 0: every run is safe and satisfies the "
            "mission on its observed trace; 2: otherwise, or the campaign is incomplete."
        ),
    )
    p.add_argument("scenario", nargs="?",
                   help="scenario TOML ('-': read it from stdin; default: the built-in paper scenario)")
    p.add_argument("--runs", type=int, required=True, metavar="N", help="number of Monte-Carlo runs")
    add_output_options(p, default="out/<name>-campaign", machine=True, summary="campaign",
                       quiet="nothing (the exit status is the verdict)")
    p.add_argument("--wind", choices=("random", "worst-case", "both"), default="both",
                   help="wind family (both: even runs random, odd runs worst case; default both)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local: chunks in worker processes on this machine (--workers); dask: "
                        f"chunks as tasks on a cluster (needs `{EXTRAS['campaign']}`)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: one per core; 1: all in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (with --executor dask; default: a LocalCluster, one worker per core)")
    p.add_argument("--resume", action="store_true", help="continue the interrupted campaign in DIR")
    p.add_argument("--duration", type=float, metavar="S", help="seconds per flight (default: the scenario's)")
    p.add_argument("--chunk", type=int, default=64, metavar="K",
                   help="runs per vmapped batch and per stored file (default 64)")
    p.add_argument("--seed", type=int, metavar="N", help="campaign seed (default: the scenario's)")
    p.add_argument("--falsify", type=int, metavar="FLIGHTS",
                   help="flights for the CMA-ES falsification (worst-case/both; default 16; 0: off)")
    p.add_argument("--falsify-horizon", type=float, metavar="S",
                   help="seconds each falsification candidate flies (default: min(duration, 60))")
    p.add_argument("--time-limit", type=float, metavar="S",
                   help="stop launching chunks after S seconds (partial, resumable; exit 2)")
    p.add_argument("--checks", choices=("all", "safety"), default="all",
                   help="safety: the mission's checks are reported but do not decide the exit code "
                   "(for short smoke-test campaigns); default all")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(handler=_handle)


def _handle(args) -> int:
    from barrierplan import outputs

    if args.runs < 1:
        print("barrierplan: error: --runs must be >= 1", file=sys.stderr)
        return 2
    if args.chunk < 1:
        print("barrierplan: error: --chunk must be >= 1", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print("barrierplan: error: --workers must be >= 1", file=sys.stderr)
        return 2
    if args.scheduler and args.executor != "dask":
        print("barrierplan: error: --scheduler needs --executor dask", file=sys.stderr)
        return 2
    if args.seed is not None and args.seed < 0:
        print("barrierplan: error: --seed must be >= 0", file=sys.stderr)
        return 2
    check_duration(args.duration)
    if args.executor == "dask":
        require(("dask", "distributed"), "campaign", "--executor dask")
    sc = load_scenario(args.scenario)
    from barrierplan.evidence import require_quadrotor

    require_quadrotor(sc, "campaign")
    out = Path(args.out) if args.out else outputs.default_out(sc.name, "-campaign")
    outputs.check(out, "campaign", force=args.force, resume=args.resume)
    # A chunk keeps no trace (its runs are reduced as they fly, whatever --chunk is); only the
    # falsification's worst case is replayed as a full `run`, with its trace.
    if args.wind in ("worst-case", "both") and args.falsify != 0:
        outputs.check_trace_size(sc, args.duration, what="the worst case's replayed trace",
                                 fix="pass --falsify 0, ")
    _check_campaign_extras(args, out)
    announce_report_fallback()
    check_mission(sc, flies_controller=True)
    out = outputs.prepare(out, "campaign", force=args.force, resume=args.resume)

    from barrierplan import evidence

    silent = args.quiet or args.json
    bar = None if args.no_progress or silent else evidence._progress_bar(sys.stderr)
    say = stages(silent=silent)
    say("planning: deciding, sampling, certifying legs, synthesizing")
    bar = _with_stages(say, bar, args, sc)
    from barrierplan.simulation.campaign import Execution

    config = evidence.CampaignConfig(
        runs=args.runs, wind=args.wind, duration=args.duration, chunk=args.chunk, seed=args.seed,
        falsify_budget=args.falsify, falsify_horizon=args.falsify_horizon, checks=args.checks)
    execution = Execution(executor=args.executor, scheduler=args.scheduler, resume=args.resume,
                          progress=bar, time_limit=args.time_limit,
                          workers=args.workers or os.cpu_count() or 1)
    res = evidence.campaign(sc, config, out, execution)
    for m in res.messages:
        print(f"barrierplan: {m}", file=sys.stderr)
    if args.json and (out / "campaign.json").is_file():
        print_summary(out, "campaign.json")
    elif not silent:
        _print_result(res.summary, out)
    return res.exit_code


def _print_result(s: dict, out: Path) -> None:
    """The campaign's human-readable lines on stdout."""
    t = s.get("timing", {})
    rate = t.get("closed_loop_steps_per_s")
    line = f"{s['runs']}/{s['runs_requested']} runs of {s['duration_s']:g} s"
    if "min_h0" in s:
        line += (f": min h0 {s['min_h0']['value']:.4g} (run {s['min_h0']['run']}), obstacle hits "
                 f"{s['obstacle_hits']['runs']}, mission violations {s['mission']['violations']}, "
                 f"QP infeasible samples {s['qp']['infeasible_samples']}")
    if rate:
        line += (f"; {t['flights_per_s']:.3g} flights/s, {rate:.3g} closed-loop steps/s "
                 f"(1000 x 300 s would take {t['projected_wall_s_1000_runs_300s'] / 60:.0f} min here)")
    print(line + f" -> {out / 'campaign.json'}")
    if "falsification" in s:
        f = s["falsification"]
        print(f"falsification ({f['method']}, {f['evaluations']} flights): worst min h0 {f['min_h0']:.4g}"
              + (f"; replayed -> {f['replay']['out']}" if "replay" in f else ""))


def _with_stages(say, bar, args, sc):
    """The run-count progress ``bar`` (or none), announcing the stages it separates: flying
    starts at its first call (planning is done), the checks at its last."""
    seen: dict = {}

    def progress(done: int, total: int) -> None:
        if not seen:
            seen["flying"] = True
            say(f"flying {total - done} of {total} runs of "
                f"{sc.duration if args.duration is None else args.duration:g} s, wind {args.wind} "
                "(compiling the loop first)")
        if bar is not None:
            bar(done, total)
        if done >= total and "checks" not in seen:
            seen["checks"] = True
            falsify = args.wind in ("worst-case", "both") and args.falsify != 0
            say(f"checking the runs{', falsifying' if falsify else ''}, writing campaign.json and "
                "the report")

    return progress


def _check_campaign_extras(args, out: Path) -> None:
    """Without the campaign extra: refuse what cannot work, and say which fallback is used."""
    hint = EXTRAS["campaign"]
    if not installed("pyarrow"):
        if args.resume and (out / "runs.parquet").is_dir():
            require(("pyarrow",), "campaign", f"--resume of the Parquet runs in {out / 'runs.parquet'}")
        if not (args.resume and (out / "runs.npz").is_dir()):
            warn(f"pyarrow is not installed: the runs are stored as .npz files in {out / 'runs.npz'} "
                 f"instead of Parquet ({hint} for Parquet)")
    falsify = args.wind in ("worst-case", "both") and args.falsify != 0
    if falsify and not installed("cma"):
        warn("cma is not installed: the falsification uses random search with local refinement "
             f"instead of CMA-ES ({hint} for CMA-ES)")
