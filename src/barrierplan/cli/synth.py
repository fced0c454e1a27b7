"""`barrierplan synth` (docs/formats.md): discrete synthesis on a transition system.

- ``barrierplan synth SYSTEM.json --formula F [--policy-out P.json] [--verify]``: the first
  line is ``REALIZABLE`` or ``UNREALIZABLE`` (exit 0 / 1); an unrealizable answer is followed
  by its diagnosis (losing initial states, failing part of the mission).
- ``barrierplan synth --batch FILE|-``: input lines ``{"system": {...}, "formula": F}``,
  output lines ``{"realizable": bool, "winning_initial": [...], "policy": {...} | null}`` or
  ``{"error": "..."}``; a bad line does not stop the batch (exit 0 once all lines are read).

Bad input (unreadable or malformed JSON, inconsistent systems, formula syntax errors) exits 2
with a one-line message. Never imports JAX.
"""

from __future__ import annotations

import json
import os
import sys
import warnings

from barrierplan.errors import Error, TransitionSystemError

from ._inputs import batch_lines, decode, formula_argument, load_json, read_bytes


def register(sub) -> None:
    """Add the ``synth`` subcommand to the top-level parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`barrierplan.cli.build_parser`; the new parser's ``handler``
        default is what :func:`barrierplan.cli.main` calls.
    """
    p = sub.add_parser(
        "synth",
        help="synthesize a policy for an LTL\\X mission on a transition system (JSON)",
        description="Synthesize a finite-memory policy enforcing an LTL\\X mission on a transition "
        "system with non-deterministic labels, stuttering and progress groups.",
    )
    p.add_argument("system", nargs="?", metavar="SYSTEM.json", help="transition system (JSON, docs/formats.md)")
    p.add_argument("--formula", "-f", metavar="F", help="LTL\\X mission in Spot's syntax")
    p.add_argument("--policy-out", metavar="P.json", help="write the policy as JSON here")
    p.add_argument("--verify", action="store_true", help="model-check the closed loop independently before answering")
    p.add_argument("--batch", metavar="FILE", help="JSON lines {\"system\": ..., \"formula\": ...}; '-' reads stdin")
    p.add_argument("--check-policy", metavar="P.json",
                   help="do not synthesize: model-check this policy's closed loop on SYSTEM.json against "
                   "--formula (first line VERIFIED, exit 0, or REJECTED with the counterexample, exit 1)")
    p.set_defaults(handler=_handle)


def _load(path: str, what: str):
    """The JSON value in ``path`` (``-``: standard input); bad bytes or JSON raise an Error."""
    where = f"{what} {path!r}"
    data = read_bytes(path, what, TransitionSystemError)
    return load_json(decode(data, where, TransitionSystemError), where, TransitionSystemError)


def _system(path: str):
    from barrierplan.discrete import TransitionSystem

    data = _load(path, "transition system file")
    try:
        return TransitionSystem.from_dict(data)
    except TransitionSystemError as exc:
        raise TransitionSystemError(f"transition system file {path!r}: {exc}") from None


def _check_policy_out(path: str) -> None:
    """Refuse, before solving, a --policy-out that cannot be written."""
    folder = os.path.dirname(path) or "."
    if os.path.isdir(path):
        raise Error(
            f"--policy-out {path!r} is a directory; give a file name, e.g. "
            f"{os.path.join(path, 'policy.json')!r}"
        )
    if not os.path.isdir(folder):
        raise Error(
            f"--policy-out {path!r}: the folder {folder!r} does not exist; create it first"
        )
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise Error(f"--policy-out {path!r} is not writable; choose another path")


def _handle(args) -> int:
    if args.batch is not None:
        if args.system is not None or args.formula is not None or args.policy_out or args.verify:
            raise Error("--batch takes its systems and formulas from the file; drop SYSTEM.json/--formula/--policy-out/--verify")
        return _batch(args.batch)
    if args.system is None or args.formula is None:
        raise Error("synth needs SYSTEM.json and --formula F (or --batch FILE); see 'barrierplan synth --help'")
    from barrierplan.discrete import synthesize, verify

    formula = formula_argument(args.formula)
    if args.check_policy:
        return _check_policy(args, formula)
    if args.policy_out:
        _check_policy_out(args.policy_out)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        system = _system(args.system)
        result = synthesize(system, formula)
    for w in caught:
        print(f"barrierplan: warning: {w.message}", file=sys.stderr)
    print(result.status.name)
    if result.diagnosis:
        print(result.diagnosis)
    if args.verify and result.policy is not None:
        win = tuple(system.state_index[s] for s in result.winning_initial)
        check = verify(system, formula, result.policy, initial=win)
        if not check.ok:
            raise Error(f"internal error: the policy failed the independent check: {check.reason}")
        print(f"verified: every fair run of the closed loop satisfies the mission ({check.closed_loop_nodes} product nodes)")
    if args.policy_out:
        if result.policy is None:
            print("no policy written: no initial state is winning", file=sys.stderr)
        else:
            try:
                with open(args.policy_out, "w", encoding="utf-8") as fh:
                    json.dump(result.policy.to_dict(), fh)
                    fh.write("\n")
            except OSError as exc:
                raise Error(f"cannot write {args.policy_out!r}: {exc.strerror}") from None
    return 0 if result.realizable else 1


def _check_policy(args, formula: str) -> int:
    """Model-check a given policy (e.g. a run's policy.json on its abstraction.json)."""
    from barrierplan.discrete import Policy, verify

    if args.policy_out or args.verify:
        raise Error("--check-policy checks a given policy; drop --policy-out/--verify")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = _system(args.system)
    data = _load(args.check_policy, "policy file")
    try:
        policy = Policy.from_dict(data, system)
    except TransitionSystemError as exc:
        raise TransitionSystemError(f"policy file {args.check_policy!r}: {exc}") from None
    check = verify(system, formula, policy)
    if check.ok:
        print("VERIFIED")
        print(f"every fair run of the closed loop from every initial state satisfies the mission "
              f"({check.closed_loop_nodes} product nodes)")
        return 0
    print("REJECTED")
    print(check.reason)
    if check.loop:
        show = lambda steps: " ".join(f"{st.state}/{st.memory}" for st in steps)  # noqa: E731
        print(f"counterexample: {show(check.prefix)} ({show(check.loop)})^w")
    return 1


def _batch_line(item) -> dict:
    from barrierplan.discrete import TransitionSystem, synthesize

    if not isinstance(item, dict) or set(item) != {"system", "formula"}:
        raise Error("each line must be an object with exactly the keys 'system' and 'formula'")
    if not isinstance(item["formula"], str):
        raise Error("'formula' must be a string")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = TransitionSystem.from_dict(item["system"])
        res = synthesize(system, item["formula"], diagnose=False)
    return {
        "realizable": res.realizable,
        "winning_initial": list(res.winning_initial),
        "policy": res.policy.to_dict() if res.policy is not None else None,
    }


def _batch(path: str) -> int:
    for lineno, item in batch_lines(path, "batch file"):
        if isinstance(item, Error):
            result = {"error": str(item)}
        else:
            try:
                result = _batch_line(item)
            except Error as exc:
                result = {"error": f"line {lineno}: {exc}"}
        print(json.dumps(result), flush=True)
    return 0
