"""One exception hierarchy for barrierplan.

Every message says what was expected, what arrived, and how to fix it. Legitimate outcomes
(an unrealizable mission, an infeasible QP) are statuses, never exceptions. Values quoted in
a message go through `shown`, which keeps them short and free of NumPy reprs.
"""

import reprlib


class Error(Exception):
    """Base of every error barrierplan raises on purpose."""


class SpecSyntaxError(Error, ValueError):
    """A formula does not parse.

    The first line of the message is self-contained (what is wrong, where, and the fix);
    the next two show the formula (around the error, if it is long) with a caret under the
    offending character.
    """

    def __init__(self, message: str, formula: str = "", position: int | None = None):
        self.formula = formula
        self.position = position
        self.reason = message
        if formula and position is not None:
            shown, offset = _excerpt(formula, position)
            message = f"{message}\n  {shown}\n  {' ' * offset}^"
        super().__init__(message)


_EXCERPT = 80  # characters of a long formula shown around a syntax error


def _excerpt(formula: str, position: int) -> tuple[str, int]:
    """The formula on one line (line breaks, tabs and control characters shown as one
    character each, so the caret stays aligned), cut around ``position`` if long."""
    text = "".join(" " if c.isspace() else c if c.isprintable() else "?" for c in formula)
    if len(text) <= _EXCERPT:
        return text, position
    start = max(0, min(position - _EXCERPT // 2, len(text) - _EXCERPT))
    end = start + _EXCERPT
    head = "..." if start > 0 else ""
    tail = "..." if end < len(text) else ""
    return head + text[start:end] + tail, position - start + len(head)


class SpecError(Error, ValueError):
    """A formula parses but cannot be used as asked (e.g. unknown propositions)."""


class WordError(Error, ValueError):
    """A lasso word is malformed."""


class TransitionSystemError(Error, ValueError):
    """A transition system or policy description is inconsistent."""


class ScenarioError(Error, ValueError):
    """A scenario file or scenario value is invalid; the message names the key and the fix."""


class SolverError(Error, RuntimeError):
    """A solver failed in a way that is not a legitimate outcome (a bug or a numerical breakdown)."""


class VerificationError(Error, RuntimeError):
    """An independent check rejected a result that a solver produced."""


class _ShortRepr(reprlib.Repr):
    """`reprlib.Repr` that shows NumPy values as the plain Python values they hold."""

    def repr1(self, x, level):
        if type(x).__module__ == "numpy" and hasattr(x, "tolist"):
            x = x.tolist()  # np.float64(-1.0) -> -1.0, arrays -> lists
        return super().repr1(x, level)


_SHORT = _ShortRepr()
_SHORT.maxlevel = 3
_SHORT.maxstring = _SHORT.maxother = 60
_SHORT.maxlong = 40
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = _SHORT.maxset = _SHORT.maxfrozenset = 6


def shown(value) -> str:
    """Render ``value`` for an error message: a short Python literal with plain numbers.

    NumPy scalars and arrays appear as the numbers they hold (``-1.0``, not
    ``np.float64(-1.0)``); long strings and long or deeply nested containers are cut with
    ``...``, so that a message stays one readable line whatever the input was.

    Parameters
    ----------
    value : object
        What arrived at a boundary (number, array, string, container).

    Returns
    -------
    str
        One line: strings and other reprs cut at 60 characters, containers at 6 items and
        3 levels.

    Examples
    --------
    >>> import numpy as np
    >>> shown(np.float64(-1.0)), shown([[[[["deep"]]]]]), shown("x" * 100)
    ('-1.0', '[[[[...]]]]', "'xxxxxxxxxxxxxxxxxxxxxxxxxxx...xxxxxxxxxxxxxxxxxxxxxxxxxxxx'")
    """
    return _SHORT.repr(value)
