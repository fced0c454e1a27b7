"""``barrierplan fly``: fly a given route under the scenario's wind, without planning."""

from __future__ import annotations

import sys
from pathlib import Path

from ._common import (
    add_output_options,
    announce_report_fallback,
    check_duration,
    load_scenario,
    print_summary,
    stages,
)


def register(sub) -> None:
    """Add the ``fly`` subcommand to the top-level parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`barrierplan.cli.build_parser`; the new parser's ``handler``
        default is what :func:`barrierplan.cli.main` calls.
    """
    p = sub.add_parser(
        "fly",
        help="fly a route of waypoints (one reach barrier per leg, then hold the last one)",
        description=(
            "Start hovering at the first waypoint, follow one reach barrier per leg, then hold the "
            "invariance barrier at the last waypoint until --duration (default: the route's time "
            "plus 10 s). Writes summary.json, trace.npz, scenario.toml, figures/ and report.html."
        ),
    )
    p.add_argument("scenario", nargs="?",
                   help="scenario TOML ('-': read it from stdin; default: the built-in paper scenario)")
    p.add_argument("--waypoints", required=True, metavar='"x,y,z;x,y,z;..."', help="the route, metres")
    add_output_options(p, default="out/<name>-fly, or out/<name>-fly-no-barrier with --no-barrier",
                       machine=True)
    p.add_argument("--duration", type=float, metavar="S", help="simulated seconds")
    p.add_argument("--no-barrier", action="store_true", help="the nominal tracker alone (for comparison)")
    p.set_defaults(handler=_handle)


def _handle(args) -> int:
    from barrierplan import outputs

    check_duration(args.duration)
    sc = load_scenario(args.scenario)
    suffix = "-fly-no-barrier" if args.no_barrier else "-fly"
    out = Path(args.out) if args.out else outputs.default_out(sc.name, suffix)
    outputs.check(out, "fly", force=args.force)
    if args.duration is not None:  # without it: the route's time plus 10 s, short by construction
        outputs.check_trace_size(sc, args.duration)

    from barrierplan import pipeline

    waypoints = pipeline.parse_waypoints(args.waypoints)
    pipeline.check_waypoints(sc, waypoints)
    announce_report_fallback()
    out = outputs.prepare(out, "fly", force=args.force)
    say = stages(silent=args.quiet or args.json)
    length = f"{args.duration:g} s" if args.duration is not None else "the route's time plus 10 s"
    say(f"flying {len(waypoints)} waypoints for {length}"
        f"{' without the barrier' if args.no_barrier else ''} (compiling the loop first), "
        "then checking the flight")
    outcome = pipeline.fly(sc, waypoints, duration=args.duration, use_barrier=not args.no_barrier)
    say("writing the outputs and the report")
    pipeline.write_outputs(out, sc, outcome)
    s = outcome.summary
    if args.json:
        print_summary(out)
    elif not args.quiet:
        print(
            f"flew {s['simulated_time_s']:.1f} s: min h0 {s['min_h0']:.4f}, max |r - r0| "
            f"{s['max_deviation_m']:.3f} m (epsilon {s['epsilon']}), filter active "
            f"{100 * s['barrier_active_fraction']:.1f} % of samples -> {out}",
            file=sys.stdout,
        )
    return 0
