"""The ``barrierplan`` command line: the only place that parses arguments.

Each subcommand lives in its own module with ``register(subparsers)``; handlers return the
exit code (0 success / realizable, 1 unrealizable, 2 bad input, as ``ltlsynt``). Heavy
imports (JAX, matplotlib) happen inside handlers so that ``barrierplan ltl`` starts fast.
"""

from __future__ import annotations

import argparse
import io
import os
import sys

from barrierplan import __version__
from barrierplan.errors import Error

from . import campaign, fly, ltl, run, scenarios, synth

_COMMANDS = (ltl, synth, fly, run, campaign, scenarios)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        # argparse's own errors: the self-contained error line first, then the usage, exit 2
        sys.stderr.write(f"{self.prog}: error: {message}; see '{self.prog} --help'\n")
        self.print_usage(sys.stderr)
        self.exit(2)


def build_parser() -> argparse.ArgumentParser:
    """The ``barrierplan`` argument parser with every subcommand registered.

    Returns
    -------
    argparse.ArgumentParser
        Its parsed namespace carries ``handler``, the chosen subcommand's function.
    """
    parser = _Parser(
        prog="barrierplan",
        description="Turn an LTL\\X mission into a barrier-certified controller and fly it.",
    )
    parser.add_argument("--version", action="version", version=f"barrierplan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for module in _COMMANDS:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line: parse ``argv``, call the subcommand, turn errors into one line.

    Parameters
    ----------
    argv : list of str, optional
        The arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: the subcommand's own, 2 after a :class:`barrierplan.errors.Error`
        (or an internal error, re-raised instead when ``BARRIERPLAN_DEBUG`` is set), 130 after
        an interrupt, 0 when the output pipe closed early.
    """
    for stream in (sys.stdout, sys.stderr):
        # names from JSON may hold lone surrogates ("\udcff"): print them escaped, not crash
        if isinstance(stream, io.TextIOWrapper):
            stream.reconfigure(errors="backslashreplace")
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except Error as exc:
        print(f"barrierplan: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"barrierplan: interrupted{': ' + str(exc) if str(exc) else ''}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # a bug: one line for the user, the traceback on request
        if os.environ.get("BARRIERPLAN_DEBUG"):
            raise
        print(
            f"barrierplan: internal error: {type(exc).__name__}: {exc} "
            "(set BARRIERPLAN_DEBUG=1 for the traceback, and please report it)",
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
