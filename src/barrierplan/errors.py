"""One exception hierarchy for barrierplan.

Every message says what was expected, what arrived, and how to fix it. Legitimate outcomes
(an unrealizable mission, an infeasible QP) are statuses, never exceptions.
"""


class Error(Exception):
    """Base of every error barrierplan raises on purpose."""


class SpecSyntaxError(Error, ValueError):
    """A formula does not parse; the message shows the formula with a caret."""

    def __init__(self, message: str, formula: str = "", position: int | None = None):
        self.formula = formula
        self.position = position
        self.reason = message
        if formula and position is not None:
            caret = " " * position + "^"
            message = f"{message}\n  {formula}\n  {caret}"
        super().__init__(message)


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
