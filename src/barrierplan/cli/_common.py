"""What ``run``, ``fly`` and ``campaign`` share: reading the scenario, the checks before any
work, optional extras, and the --out / --force / --json / --quiet options."""

from __future__ import annotations

import importlib.util
import math
import sys

from barrierplan.errors import Error

#: Optional extras: what to install for each (the install hint every message gives).
EXTRAS = {
    "rotorpy": 'pip install "barrierplan[rotorpy]"',
    "campaign": 'pip install "barrierplan[campaign]"',
    "report": 'pip install "barrierplan[report]"',
}


class MissingExtraError(Error, RuntimeError):
    """An optional part a command needs is not installed (the message says what to install)."""


def installed(module: str) -> bool:
    """Whether ``module`` can be imported (found without importing it; False if blocked)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(modules: tuple[str, ...], extra: str, what: str) -> None:
    """Raise MissingExtraError unless every module is installed."""
    missing = [m for m in modules if not installed(m)]
    if missing:
        raise MissingExtraError(f"{what} needs {', '.join(missing)}, which is not installed: "
                                f"{EXTRAS[extra]}")


def warn(message: str) -> None:
    print(f"barrierplan: warning: {message}", file=sys.stderr)


def announce_report_fallback() -> None:
    """Say, before any work, that report.html will lack its interactive view (no Plotly)."""
    if not installed("plotly"):
        warn("plotly is not installed: report.html shows the static figures only, without the "
             f"interactive view ({EXTRAS['report']} for it)")


def add_output_options(p, *, default: str, machine: bool = False, summary: str = "summary",
                       quiet: str = "the REALIZABLE/UNREALIZABLE line") -> None:
    """--out and --force (and, with ``machine``, --json / --quiet).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    default : str
        The default output folder, as the help shows it.
    machine : bool
        Add --json and --quiet.
    summary : str
        What --json prints (the name of the summary file, without .json).
    quiet : str
        What --quiet still prints on stdout.
    """
    p.add_argument("--out", metavar="DIR", help=f"output folder (default: {default}; created if "
                   "missing; a non-empty folder barrierplan did not write is refused)")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty folder that barrierplan did not write (nothing in it "
                   "is deleted), or over a campaign's finished runs")
    if machine:
        g = p.add_mutually_exclusive_group()
        g.add_argument("--json", action="store_true",
                       help=f"print {summary}.json on stdout instead of the human-readable lines")
        g.add_argument("--quiet", "-q", action="store_true",
                       help=f"print nothing on stdout but {quiet} and no stage lines on stderr "
                       "(errors and warnings still go to stderr)")


def load_scenario(arg):
    """The scenario named on the command line: none: the built-in one; '-': TOML on stdin."""
    from barrierplan import scenario as scenario_mod

    if arg is None:
        return scenario_mod.builtin()
    if arg == "-":
        if sys.stdin is None or sys.stdin.isatty():
            raise scenario_mod.ScenarioError(
                "'-' reads the scenario from stdin, but nothing is piped in; e.g. "
                "`barrierplan example response | barrierplan run -`")
        data = sys.stdin.buffer.read()
        if not data.strip():
            raise scenario_mod.ScenarioError(
                "'-' reads the scenario from stdin, but stdin is empty; pipe a scenario in, e.g. "
                "`barrierplan example response | barrierplan run -`")
        return scenario_mod.loads(data, source="stdin")
    return scenario_mod.load(arg)


def check_duration(value) -> None:
    from barrierplan.errors import ScenarioError

    if value is not None and not (value > 0 and math.isfinite(value)):
        raise ScenarioError(f"--duration must be a positive number of seconds, got {value}")


def check_mission(sc, *, flies_controller: bool) -> None:
    """Before planning: the mission's propositions, the targets (warnings), and whether the
    hybrid controller can fly the map (``flies_controller``: run, campaign)."""
    from barrierplan import scenario as scenario_mod

    scenario_mod.check_specification(sc)
    for message in scenario_mod.static_warnings(sc):
        warn(message)
    if flies_controller:
        scenario_mod.check_flyable(sc)


def stages(*, silent: bool = False):
    """The stage lines of ``run``, ``fly`` and ``campaign``: ``say(stage)`` prints
    ``barrierplan: [  12.3 s] stage`` on stderr, the time elapsed since this call (nothing
    when ``silent``: --quiet, --json). stdout stays for the answer and the summary."""
    import time

    t0 = time.perf_counter()

    def say(stage: str) -> None:
        if not silent:
            print(f"barrierplan: [{time.perf_counter() - t0:6.1f} s] {stage}", file=sys.stderr,
                  flush=True)

    return say


def print_summary(out, name: str = "summary.json") -> None:
    """The summary a command has just written (``out/name``), on stdout (``--json``).

    Parameters
    ----------
    out : path-like
        The command's output folder.
    name : str
        The summary file's name in it.
    """
    from pathlib import Path

    sys.stdout.write(Path(out, name).read_text(encoding="utf-8"))
