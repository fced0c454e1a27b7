"""``barrierplan fly``: fly a given route under the scenario's wind, without planning."""

from __future__ import annotations

import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "fly",
        help="fly a route of waypoints (one reach barrier per leg, then hold the last one)",
        description=(
            "Start hovering at the first waypoint, follow one reach barrier per leg, then hold the "
            "invariance barrier at the last waypoint until --duration (default: the route's time "
            "plus 10 s). Writes summary.json, trace.npz, scenario.toml, figures/ and report.html."
        ),
    )
    p.add_argument("scenario", nargs="?", help="scenario TOML (default: the built-in paper scenario)")
    p.add_argument("--waypoints", required=True, metavar='"x,y,z;x,y,z;..."', help="the route, metres")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<name>-fly)")
    p.add_argument("--duration", type=float, metavar="S", help="simulated seconds")
    p.add_argument("--no-barrier", action="store_true", help="the nominal tracker alone (for comparison)")
    p.set_defaults(handler=_handle)


def _handle(args) -> int:
    from barrierplan import pipeline
    from barrierplan import scenario as scenario_mod

    sc = scenario_mod.load(args.scenario) if args.scenario else scenario_mod.builtin()
    waypoints = pipeline.parse_waypoints(args.waypoints)
    outcome = pipeline.fly(sc, waypoints, duration=args.duration, use_barrier=not args.no_barrier)
    out = Path(args.out or f"out/{sc.name}-fly")
    pipeline.write_outputs(out, sc, outcome)
    s = outcome.summary
    print(
        f"flew {s['simulated_time_s']:.1f} s: min h0 {s['min_h0']:.4f}, max |r - r0| "
        f"{s['max_deviation_m']:.3f} m (epsilon {s['epsilon']}), filter active "
        f"{100 * s['barrier_active_fraction']:.1f} % of samples -> {out}",
        file=sys.stdout,
    )
    return 0
