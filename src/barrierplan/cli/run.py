"""``barrierplan run``: plan, synthesize, verify and fly a mission; write the report."""

from __future__ import annotations

import sys
from pathlib import Path


def register(sub) -> None:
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
    p.add_argument("scenario", nargs="?", help="scenario TOML (default: the built-in paper scenario)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<name>)")
    p.add_argument("--duration", type=float, metavar="S", help="simulated seconds (default: the scenario's)")
    p.add_argument("--seed", type=int, metavar="N", help="planner seed (default: the scenario's)")
    p.add_argument("--no-barrier", action="store_true",
                   help="fly the nominal tracker alone (the comparison the paper motivates)")
    p.set_defaults(handler=_handle)


def _handle(args) -> int:
    from barrierplan import pipeline
    from barrierplan import scenario as scenario_mod

    sc = scenario_mod.load(args.scenario) if args.scenario else scenario_mod.builtin()
    if args.seed is not None and args.seed < 0:
        print("barrierplan: error: --seed must be >= 0", file=sys.stderr)
        return 2
    outcome = pipeline.run(sc, duration=args.duration, seed=args.seed, use_barrier=not args.no_barrier)
    out = Path(args.out or f"out/{sc.name}")
    pipeline.write_outputs(out, sc, outcome)
    s = outcome.summary
    if not s["realizable"]:
        print("UNREALIZABLE")
        print(s.get("diagnosis") or "no policy exists on the abstraction", file=sys.stdout)
        print(f"-> {out}")
        return 1
    print("REALIZABLE")
    print(
        f"{s['abstract_states']} abstract states, {s['abstract_transitions']} transitions; flew "
        f"{s['simulated_time_s']:.0f} s: min h0 {s['min_h0']:.4g}, max |r - r0| "
        f"{s['max_deviation_m']:.4g} m, obstacle samples {s['obstacle_samples']}, visits "
        f"{s['target_visits']}, mission on observed labels: {s['spec_holds_on_trace']} -> {out}"
    )
    failed = [k for k, c in s.get("checks", {}).items() if not c["ok"]]
    if failed:
        for k in failed:
            print(f"barrierplan: check failed: {k}: {s['checks'][k]['detail']}", file=sys.stderr)
    return outcome.exit_code
