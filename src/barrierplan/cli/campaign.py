"""`barrierplan campaign` (CONTRACTS.md). Under construction: registered so the CLI assembles."""

from __future__ import annotations

from barrierplan.errors import Error


def register(sub) -> None:
    p = sub.add_parser("campaign", help="(not implemented yet)")
    p.set_defaults(handler=_handle)


def _handle(args) -> int:
    raise Error("'barrierplan campaign' is not implemented yet")
