"""``barrierplan run``: plan, synthesize, verify and fly a mission; write the report."""

from __future__ import annotations

import sys
from pathlib import Path

from ._common import (
    EXTRAS,
    add_output_options,
    announce_report_fallback,
    check_duration,
    check_mission,
    load_scenario,
    print_summary,
    require,
    stages,
)


def register(sub) -> None:
    """Add the ``run`` subcommand to the top-level parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`barrierplan.cli.build_parser`; the new parser's ``handler``
        default is what :func:`barrierplan.cli.main` calls.
    """
    p = sub.add_parser(
        "run",
        help="plan + synthesize + fly a mission (default: the paper's Section IV scenario)",
        description=(
            "Sample waypoints, certify reach barriers between them, build the abstraction of "
            "Section III-C, synthesize a policy for the scenario's LTL\\X mission, model-check it, "
            "refine it into the hybrid controller of Theorem 1 and fly it on the 12-D quadrotor "
            "under the scenario's wind. Exit 0: realizable and every check passed; 1: unrealizable "
            "(with a diagnosis); 2: bad input, or a check on the flight failed."
        ),
    )
    p.add_argument("scenario", nargs="?",
                   help="scenario TOML ('-': read it from stdin; default: the built-in paper scenario)")
    add_output_options(p, default="out/<name>, or out/<name>-no-barrier with --no-barrier",
                       machine=True)
    p.add_argument("--duration", type=float, metavar="S", help="simulated seconds (default: the scenario's)")
    p.add_argument("--seed", type=int, metavar="N", help="planner seed (default: the scenario's)")
    p.add_argument("--no-barrier", action="store_true",
                   help="fly the nominal tracker alone (the comparison the paper motivates)")
    p.add_argument("--plant", choices=("jax", "rotorpy"), default="jax",
                   help="jax: barrierplan's jitted 12-D model (default); rotorpy: the same controller "
                   "flown on RotorPy's Multirotor, an independent simulator (needs "
                   f"`{EXTRAS['rotorpy']}`; about 5 ms per step, so a 300 s flight takes ~25 min)")
    p.set_defaults(handler=_handle)


def _handle(args) -> int:
    from barrierplan import outputs
    from barrierplan.errors import ScenarioError

    if args.seed is not None and args.seed < 0:
        print("barrierplan: error: --seed must be >= 0", file=sys.stderr)
        return 2
    check_duration(args.duration)
    if args.plant == "rotorpy":
        if args.no_barrier:
            raise ScenarioError("--no-barrier is not available with --plant rotorpy")
        require(("rotorpy",), "rotorpy", "--plant rotorpy")
    sc = load_scenario(args.scenario)
    if args.plant == "rotorpy":
        from barrierplan.evidence import require_quadrotor

        require_quadrotor(sc, "--plant rotorpy")
    out = Path(args.out) if args.out else outputs.default_out(sc.name, "-no-barrier" if args.no_barrier else "")
    outputs.check(out, "run", force=args.force)
    # the flight, and the nominal tracker's comparison flight beside it
    compare = args.plant == "jax" and not args.no_barrier
    outputs.check_trace_size(sc, args.duration, traces=2 if compare else 1,
                             what="traces (the flight and the no-barrier comparison)" if compare else "trace")
    announce_report_fallback()
    check_mission(sc, flies_controller=True)
    out = outputs.prepare(out, "run", force=args.force)

    from barrierplan import pipeline

    if args.plant == "rotorpy":
        return _run_rotorpy(sc, args, out)
    progress = stages(silent=args.quiet or args.json)
    outcome = pipeline.run(sc, duration=args.duration, seed=args.seed,
                           use_barrier=not args.no_barrier, progress=progress)
    progress("writing the outputs and the report")
    pipeline.write_outputs(out, sc, outcome)
    s = outcome.summary
    if not s["realizable"]:
        if args.json:
            print_summary(out)
            return 1
        print("UNREALIZABLE")
        if not args.quiet:
            print(f"{s['diagnosis']['kind']}: {s['diagnosis']['message']}"
                  if not s['diagnosis']['message'].startswith(s['diagnosis']['kind'])
                  else s['diagnosis']['message'])
            print(f"-> {out}")
        return 1
    if args.json:
        print_summary(out)
    else:
        print("REALIZABLE")
    if not (args.json or args.quiet):
        print(
            f"{s['abstract_states']} abstract states, {s['abstract_transitions']} transitions; flew "
            f"{s['simulated_time_s']:.0f} s: min h0 {s['min_h0']:.4g}, max |r - r0| "
            f"{s['max_deviation_m']:.4g} m, obstacle samples {s['obstacle_samples']}, visits "
            f"{s['target_visits']}, mission on observed labels: {s['spec_holds_on_trace']} -> {out}"
        )
    failed = [k for k, c in s.get("checks", {}).items() if c["ok"] is False]
    word = "expected without the barrier" if args.no_barrier else "check failed"
    for k in failed:
        print(f"barrierplan: {word}: {k}: {s['checks'][k]['detail']}", file=sys.stderr)
    for k, c in s.get("checks", {}).items():
        if c["ok"] is None:
            print(f"barrierplan: undecided: {k}: {c['detail']}", file=sys.stderr)
    return outcome.exit_code


def _run_rotorpy(sc, args, out: Path) -> int:
    """Plan and synthesize as usual, then fly the hybrid controller on RotorPy."""
    from dataclasses import replace

    from barrierplan import evidence, pipeline

    if args.seed is not None:
        sc = replace(sc, seed=args.seed)
    if args.duration is not None:
        sc = replace(sc, duration=float(args.duration))
    say = stages(silent=args.quiet or args.json)
    say("planning: deciding, sampling, certifying legs, synthesizing")
    planned = pipeline.plan(sc)
    ab = planned.result.abstraction
    if not planned.result.realizable:
        outcome = pipeline.CommandResult(exit_code=1, summary={
            "command": "run", "plant": "rotorpy", "realizable": False,
            "specification": sc.specification,
            "diagnosis": {"kind": planned.result.diagnosis.kind.value,
                          "message": planned.result.diagnosis.message},
            "abstract_states": int(ab.n_states), "abstract_transitions": int(ab.n_transitions),
            "waypoints": ab.waypoints.tolist()}, abstraction=planned.system)
        pipeline.write_outputs(out, sc, outcome)
        if args.json:
            print_summary(out)
        else:
            print("UNREALIZABLE")
            if not args.quiet:
                print(planned.result.diagnosis.message)
        return 1
    say(f"flying {sc.duration:g} s on RotorPy's Multirotor, then checking the flight")
    res = evidence.run_on_rotorpy(sc, planned)
    summary = {"command": "run", "realizable": True, "specification": sc.specification,
               "waypoints": ab.waypoints.tolist(), "abstract_states": int(ab.n_states),
               "abstract_transitions": int(ab.n_transitions), **res["summary"]}
    outcome = pipeline.CommandResult(exit_code=0 if summary["safe"] and summary["spec_holds_on_trace"] else 2,
                               summary=summary, trace=res["trace"], abstraction=planned.system,
                               policy=planned.policy, waypoints=ab.waypoints)
    say("writing the outputs and the report")
    pipeline.write_outputs(out, sc, outcome)
    if args.json:
        print_summary(out)
    else:
        print("REALIZABLE")
    if not (args.json or args.quiet):
        print(f"RotorPy flight of {summary['simulated_time_s']:.0f} s: min h0 {summary['min_h0']:.4g}, "
              f"max |r - r0| {summary['max_deviation_m']:.4g} m, obstacle samples "
              f"{summary['obstacle_samples']}, visits {summary['target_visits']}, mission on observed "
              f"labels: {summary['spec_holds_on_trace']} -> {out}")
    if outcome.exit_code:
        print("barrierplan: check failed on RotorPy: see summary.json (safe, spec_on_trace)", file=sys.stderr)
    return outcome.exit_code
