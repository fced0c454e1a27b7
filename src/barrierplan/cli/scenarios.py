"""``barrierplan scenario schema|check`` and ``barrierplan example``: the scenario format itself.

``scenario schema`` prints the JSON Schema (draft 2020-12) that the loader's own tables
generate, for editors to validate TOML against; ``scenario check`` loads a scenario and runs
every check that comes before planning; ``example NAME`` prints a bundled example, so that
``barrierplan example response | barrierplan run -`` works from an installed wheel.
"""

from __future__ import annotations

import difflib
import json
import sys

from barrierplan.errors import ScenarioError

from ._common import load_scenario, warn


def register(sub) -> None:
    """Add the ``scenario`` subcommand (actions schema, check, example) to the top-level parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`barrierplan.cli.build_parser`; the new parser's ``handler``
        default is what :func:`barrierplan.cli.main` calls.
    """
    p = sub.add_parser("scenario", help="the scenario format: its JSON Schema, or check a scenario file",
                       description="Print the JSON Schema of scenario files, or check one.")
    actions = p.add_subparsers(dest="action", metavar="ACTION", parser_class=type(p))
    actions.required = True
    s = actions.add_parser(
        "schema", help="print the JSON Schema (draft 2020-12) of the scenario format",
        description="Print the JSON Schema (draft 2020-12) of scenario TOML files, generated from the "
                    "loader's tables (keys, types, defaults, ranges). Editors validate TOML with it, "
                    "e.g. Taplo: `#:schema ./scenario.schema.json` on a scenario's first line.")
    s.set_defaults(handler=_schema)
    c = actions.add_parser(
        "check", help="load a scenario and run the checks that come before planning",
        description="Load a scenario (every key, type and range), check its mission's propositions "
                    "and report targets a flight cannot visit. Exit 0: usable; 2: an error.")
    c.add_argument("scenario", help="scenario TOML ('-': read it from stdin)")
    c.set_defaults(handler=_check)

    e = sub.add_parser("example", help="print a bundled example scenario (no NAME: list them)",
                       description="Print a bundled example scenario on stdout, e.g. "
                                   "`barrierplan example response | barrierplan run - --out out/response`.")
    e.add_argument("name", nargs="?", help="example name (no NAME: list the examples)")
    e.set_defaults(handler=_example)


def _schema(args) -> int:
    from barrierplan import scenario as scenario_mod

    sys.stdout.write(json.dumps(scenario_mod.json_schema(), indent=2) + "\n")
    return 0


def _check(args) -> int:
    from barrierplan import scenario as scenario_mod

    sc = load_scenario(args.scenario)
    scenario_mod.check_specification(sc)
    messages = scenario_mod.static_warnings(sc)
    try:
        scenario_mod.check_flyable(sc)
    except ScenarioError as exc:
        messages.append(f"`run` and `campaign` cannot fly it: {exc}")
    for m in messages:
        warn(m)
    print(f"{sc.name}: ok ({len(sc.regions)} regions, mission {sc.specification!r}"
          f"{f', {len(messages)} warning' + ('s' if len(messages) > 1 else '') if messages else ''})")
    return 0


def examples() -> dict:
    """The bundled examples: name -> importlib.resources Traversable.

    Returns
    -------
    dict of str to importlib.resources.abc.Traversable
        Each ``barrierplan/examples/<name>.toml`` scenario file, keyed by ``<name>``.
    """
    from importlib.resources import files

    folder = files("barrierplan").joinpath("examples")
    return {p.name.removesuffix(".toml"): p for p in folder.iterdir() if p.name.endswith(".toml")}


def _example(args) -> int:
    found = examples()
    if args.name is None:
        for name in sorted(found):
            first = found[name].read_text(encoding="utf-8").splitlines()[0].lstrip("# ")
            print(f"{name:14s} {first}")
        return 0
    if args.name not in found:
        close = difflib.get_close_matches(args.name, sorted(found), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(f"no example named {args.name!r}{hint}; the examples are "
                            f"{', '.join(sorted(found))} (`barrierplan example` lists them)")
    sys.stdout.write(found[args.name].read_text(encoding="utf-8"))
    return 0
