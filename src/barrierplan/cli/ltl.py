r"""`barrierplan ltl`: check lasso words, translate and describe LTL\X formulas (docs/formats.md).

- ``barrierplan ltl check FORMULA --word WORD.json`` prints ``true`` or ``false`` (exit 0:
  both are answers; exit 2 only on bad input);
- ``barrierplan ltl check --batch FILE|-``: one ``{"formula", "prefix", "loop"}`` object per
  input line, one ``{"holds": bool}`` or ``{"error": "..."}`` per output line (exit 0 once
  every line was answered, as ``synth --batch``; a bad line is answered with its error);
- ``barrierplan ltl translate FORMULA [--deterministic] [--format hoa|dot|json]``;
- ``barrierplan ltl info FORMULA``: class, propositions, automaton sizes (JSON).

Only the spec layer is imported (no JAX), so the command starts fast.
"""

from __future__ import annotations

import json
import sys

from barrierplan.errors import Error, WordError, shown

from ._inputs import batch_lines, decode, formula_argument, load_json, read_bytes


def register(sub) -> None:
    """Add the ``ltl`` subcommand (actions check, translate, info) to the top-level parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`barrierplan.cli.build_parser`; the new parser's ``handler``
        default is what :func:`barrierplan.cli.main` calls.
    """
    p = sub.add_parser("ltl", help="LTL\\X formulas: check words, translate, describe")
    lsub = p.add_subparsers(dest="ltl_command", metavar="ACTION", parser_class=type(p))
    lsub.required = True

    c = lsub.add_parser("check", help="does a lasso word satisfy a formula? (true/false)")
    c.add_argument("formula", nargs="?", help="the formula, in Spot's syntax")
    c.add_argument(
        "--word", metavar="WORD.json", help='{"prefix": [[...], ...], "loop": [[...], ...]}'
    )
    c.add_argument(
        "--batch", metavar="FILE", help="JSON lines {formula, prefix, loop}; '-' for stdin"
    )
    c.set_defaults(handler=_check)

    t = lsub.add_parser("translate", help="print the automaton of a formula")
    t.add_argument("formula")
    t.add_argument("--deterministic", action="store_true", help="deterministic and complete")
    t.add_argument("--format", choices=("hoa", "dot", "json"), default="hoa")
    t.set_defaults(handler=_translate)

    i = lsub.add_parser("info", help="class, propositions and automaton sizes (JSON)")
    i.add_argument("formula")
    i.set_defaults(handler=_info)


def _load_word(path: str):
    where = f"word file {path!r}"
    data = load_json(
        decode(read_bytes(path, "word file", WordError), where, WordError), where, WordError
    )
    return _word_of(data, where)


def _word_of(data, where: str):
    if not isinstance(data, dict):
        raise WordError(
            f'{where}: expected an object {{"prefix": [...], "loop": [...]}}, got {_kind(data)}'
        )
    unknown = sorted(set(data) - {"prefix", "loop", "formula"})
    if unknown:
        raise WordError(f"{where}: unknown keys {shown(unknown)}; expected 'prefix' and 'loop'")
    if "loop" not in data:
        raise WordError(f"{where}: missing 'loop' (the word is prefix · loop^ω, loop non-empty)")
    from barrierplan.ltl.semantics import check_word

    try:
        return check_word(data.get("prefix", []), data["loop"])
    except WordError as exc:
        raise WordError(f"{where}: {exc}") from None


def _kind(value) -> str:
    """The JSON name of ``value``'s type, for messages."""
    match value:
        case dict():
            return "an object"
        case list():
            return "an array"
        case str():
            return "a string"
        case bool():
            return "a boolean"
        case int() | float():
            return "a number"
        case None:
            return "null"
        case _:
            return type(value).__name__


def _check(args) -> int:
    from barrierplan.ltl import evaluate, parse

    if args.batch is not None:
        if args.formula is not None or args.word is not None:
            raise Error("--batch reads formulas and words from FILE; drop FORMULA and --word")
        return _check_batch(args.batch)
    if args.formula is None or args.word is None:
        raise Error("ltl check needs FORMULA and --word WORD.json (or --batch FILE)")
    f = parse(formula_argument(args.formula))
    prefix, loop = _load_word(args.word)
    holds = evaluate(f, prefix, loop)
    print("true" if holds else "false")
    return 0


def _check_batch(path: str) -> int:
    from barrierplan.ltl import evaluate, parse

    failures = 0
    cache: dict = {}
    for lineno, data in batch_lines(path, "batch file"):
        try:
            if isinstance(data, Error):
                raise data
            if not isinstance(data, dict) or not isinstance(data.get("formula"), str):
                raise WordError(
                    f'line {lineno}: expected {{"formula": "...", "prefix": [...], "loop": [...]}}, '
                    f"got {_kind(data)} {shown(data)}"
                )
            text = data["formula"]
            f = cache.get(text)
            if f is None:
                try:
                    f = parse(text)
                except Error as exc:
                    raise Error(f"line {lineno}: {exc}") from None
                cache[text] = f
            prefix, loop = _word_of(data, f"line {lineno}")
            try:
                result = {"holds": evaluate(f, prefix, loop)}
            except Error as exc:
                raise Error(f"line {lineno}: {exc}") from None
        except Error as exc:
            failures += 1
            result = {"error": str(exc)}
        sys.stdout.write(json.dumps(result) + "\n")
        sys.stdout.flush()
    if failures:
        print(
            f"barrierplan: {failures} batch line(s) had errors (answered in place)", file=sys.stderr
        )
    return 0


def _translate(args) -> int:
    from barrierplan.ltl import determinize, parse, to_dot, to_hoa, to_json, translate
    from barrierplan.ltl.automata import explore_symbolic, prune
    from barrierplan.ltl.simulation import reduce_by_simulation

    f = parse(formula_argument(args.formula))
    if args.deterministic:
        aut = determinize(f)
    else:
        aut = reduce_by_simulation(prune(explore_symbolic(translate(f))))
    match args.format:
        case "hoa":
            sys.stdout.write(to_hoa(aut, name=args.formula))
        case "dot":
            sys.stdout.write(to_dot(aut, name=args.formula))
        case "json":
            sys.stdout.write(json.dumps(to_json(aut, name=args.formula)) + "\n")
        case _:
            raise Error(f"unknown format {args.format!r}; use hoa, dot or json")
    return 0


def _info(args) -> int:
    from barrierplan.ltl import determinize, parse, propositions, simplify, to_string, translate
    from barrierplan.ltl.automata import explore_symbolic, labels_disjoint, prune
    from barrierplan.ltl.simulation import reduce_by_simulation

    f = parse(formula_argument(args.formula))
    tgba = reduce_by_simulation(prune(explore_symbolic(translate(f))))
    det = determinize(f)
    info = {
        "formula": to_string(f),
        "simplified": to_string(simplify(f)),
        "class": f.manna_pnueli_class,
        "syntactic": {
            "safety": f.is_safety,
            "guarantee": f.is_guarantee,
            "obligation": f.is_obligation,
            "recurrence": f.is_recurrence,
            "persistence": f.is_persistence,
        },
        "x_free": True,
        "propositions": sorted(propositions(f)),
        "tgba": {
            "states": tgba.num_states,
            "edges": tgba.num_edges,
            "acceptance_sets": tgba.acceptance.count,
            "deterministic": len(tgba.initial) <= 1
            and all(labels_disjoint(row) for row in tgba.edges),
        },
        "deterministic": {
            "states": det.num_states,
            "edges": det.num_edges,
            "acceptance": det.acceptance.kind.value,
            "acceptance_sets": det.acceptance.count,
        },
    }
    print(json.dumps(info))
    return 0
