"""Output folders: where a command may write, what it leaves there, and what it will need.

Every command that writes a folder (``run``, ``fly``, ``campaign``) calls :func:`prepare`
before it plans or flies, so that a bad ``--out`` costs nothing:

* ``--out`` naming an existing file is an error;
* a folder barrierplan wrote is recognised by its marker file ``.barrierplan`` (JSON: the
  command, the version), or, for folders written before the marker existed, by its
  ``summary.json`` / ``campaign.json``; any other non-empty folder is refused unless
  ``force`` (then nothing in it is deleted: barrierplan's files are written beside the rest);
* when one of our folders is reused, the files an earlier command wrote there are removed
  first (``fly`` into a former ``run`` folder leaves no stale ``policy.json``), except the
  finished runs of a campaign that ``--resume`` continues; a campaign's finished runs are
  never deleted without ``force``.

Default folders are ``out/<name><suffix>`` with the name reduced to a safe character set
(:func:`default_out`), whatever the scenario says: the scenario loader already rejects
unsafe names, and this is the second line.

:func:`trace_bytes` and :func:`check_trace_size` estimate what a flight's ``trace.npz`` will
hold, so that a duration whose trace would not fit in memory is refused before planning.
"""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

from barrierplan import __version__
from barrierplan.errors import Error

#: The marker file of a barrierplan output folder.
MARKER = ".barrierplan"

#: What each command writes (top-level names; ``figures/`` is wholly ours).
WRITES = {
    "run": ("summary.json", "trace.npz", "scenario.toml", "abstraction.json", "policy.json",
            "report.html", "figures"),
    "fly": ("summary.json", "trace.npz", "scenario.toml", "report.html", "figures"),
    "campaign": ("campaign.json", "manifest.json", "runs.parquet", "runs.npz", "figures",
                 "worst_case"),
}
#: A campaign's finished runs (kept by ``--resume``, deleted only with ``--force``).
CAMPAIGN_RUNS = ("runs.parquet", "runs.npz", "manifest.json")

#: Above this, a flight's trace is refused before planning (bytes).
MAX_TRACE_BYTES = 2 * 1024**3

_SAFE = re.compile(r"[^A-Za-z0-9_.-]")


class OutputError(Error, ValueError):
    """An output folder cannot be used as asked (the message names the fix)."""


# ----------------------------------------------------------------------------- names


def safe_component(name: str) -> str:
    """``name`` as one safe path component: [A-Za-z0-9_.-] only, no leading '.' or '-'.

    Parameters
    ----------
    name : str
        A scenario name, or any text.

    Returns
    -------
    str
        At most 100 characters; ``"scenario"`` when nothing safe is left.
    """
    text = _SAFE.sub("_", str(name)).lstrip(".-")[:100]
    return text or "scenario"


def default_out(name: str, suffix: str = "", root: str | Path = "out") -> Path:
    """``root/<name><suffix>``, the name made a safe component; never outside ``root``.

    Parameters
    ----------
    name : str
        The scenario's name.
    suffix : str
        Appended to the name (e.g. ``"-campaign"``).
    root : str or pathlib.Path
        The folder of all default outputs.

    Returns
    -------
    pathlib.Path
        ``root/<safe name><suffix>``.
    """
    root = Path(root)
    folder = root / safe_component(f"{name}{suffix}")
    if folder.resolve().parent != root.resolve():  # defence in depth: cannot happen after safe_component
        raise OutputError(f"scenario name {name!r} would write outside {root}/; rename the scenario")
    return folder


# ----------------------------------------------------------------------------- folders


def _known_command(folder: Path) -> str | None:
    """The command that wrote ``folder``, if barrierplan did (marker, or a pre-marker folder)."""
    marker = folder / MARKER
    if marker.is_file():
        try:
            return str(json.loads(marker.read_text(encoding="utf-8")).get("command", "unknown"))
        except (OSError, ValueError, AttributeError):
            return "unknown"
    for name, default in (("summary.json", None), ("campaign.json", "campaign")):
        path = folder / name
        if path.is_file():
            try:
                command = json.loads(path.read_text(encoding="utf-8")).get("command", default)
            except (OSError, ValueError, AttributeError):
                continue
            if command in WRITES:
                return command
    if (folder / "manifest.json").is_file() and _has_finished_runs(folder):
        return "campaign"  # an interrupted campaign: campaign.json comes at its end
    return None


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def _has_finished_runs(folder: Path) -> bool:
    return any((folder / d).is_dir() and any((folder / d).iterdir()) for d in ("runs.parquet", "runs.npz"))


def check(out: str | Path, command: str, *, force: bool = False, resume: bool = False) -> list[Path]:
    """What :func:`prepare` would do, without doing it: the stale paths it would remove.

    Parameters
    ----------
    out : str or pathlib.Path
        The ``--out`` folder (need not exist).
    command : str
        The writing command: ``"run"``, ``"fly"`` or ``"campaign"``.
    force : bool
        Write into a folder barrierplan did not write, or over a campaign's finished runs.
    resume : bool
        A campaign continuing the finished runs in ``out`` (they are kept).

    Returns
    -------
    list of pathlib.Path
        Files and folders an earlier command wrote in ``out``; empty for a new folder.

    Raises
    ------
    OutputError
        ``out`` (or a folder above it) is a file; or ``out`` is a non-empty folder
        barrierplan did not write (without ``force``); or it holds a campaign's finished runs
        and the command neither resumes that campaign nor ``force``s.
    """
    if command not in WRITES:
        raise ValueError(f"unknown command {command!r}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {str(out)!r} is a file, not a folder; give a folder path "
                          "(it is created if missing) or move the file away")
    above = next((p for p in out.absolute().parents if p.exists()), None)
    if above is not None and not above.is_dir():
        raise OutputError(f"--out {str(out)!r} lies under {str(above)!r}, which is a file; "
                          "choose another --out")
    if not out.is_dir():
        return []
    entries = [p for p in out.iterdir() if p.name != MARKER]
    previous = _known_command(out)
    if entries and previous is None and not force:
        raise OutputError(
            f"--out {str(out)!r} is a non-empty folder that barrierplan did not write (it has no "
            f"{MARKER} marker); choose an empty or new folder, or pass --force to write into "
            "it anyway (nothing in it is deleted)"
        )
    if previous is None:
        return []
    keep_runs = command == "campaign" and resume
    if _has_finished_runs(out) and not keep_runs and not force:
        fix = ("pass --resume to continue that campaign, or --force to start a new one there "
               "(deletes them)" if command == "campaign" else
               "choose another --out, or pass --force to replace them")
        raise OutputError(f"{out} holds a campaign's finished runs; {fix}")
    if resume and command == "campaign" and previous not in ("campaign", "unknown"):
        raise OutputError(f"--resume: {out} was written by `barrierplan {previous}`, not "
                          "by a campaign; drop --resume or choose the campaign's folder")
    stale = {name for names in WRITES.values() for name in names}
    if keep_runs:
        stale -= set(CAMPAIGN_RUNS)
    return [out / name for name in sorted(stale) if (out / name).exists() or (out / name).is_symlink()]


def prepare(out: str | Path, command: str, *, force: bool = False, resume: bool = False) -> Path:
    """Make ``out`` ready for ``command`` before any work; return it as a Path.

    Checks it as :func:`check` does (raising the same OutputError), removes the files an
    earlier command wrote there, creates it and writes the marker.

    Parameters
    ----------
    out : str or pathlib.Path
        The ``--out`` folder (created if missing).
    command : str
        The writing command: ``"run"``, ``"fly"`` or ``"campaign"``.
    force : bool
        As for :func:`check`.
    resume : bool
        As for :func:`check`.

    Returns
    -------
    pathlib.Path
        ``out``, existing, with its marker written.

    Raises
    ------
    OutputError
        As :func:`check`, or the folder cannot be written.
    """
    out = Path(out)
    for path in check(out, command, force=force, resume=resume):
        _remove(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / MARKER).write_text(
            json.dumps({"tool": "barrierplan", "command": command, "version": __version__}) + "\n",
            encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"cannot write the output folder {str(out)!r}: {exc.strerror or exc}; "
                          "choose another --out") from None
    return out


# ----------------------------------------------------------------------------- sizes


def trace_fields() -> int:
    """Numbers per logged sample of a trace (``simulation.trace.FIELDS``).

    Returns
    -------
    int
        Sum over the trace's fields of their per-sample sizes.
    """
    from barrierplan.simulation.trace import FIELDS

    return sum(math.prod(shape) for shape in FIELDS.values())


def trace_samples(duration: float, dt: float, log_every: int) -> int:
    """Logged samples of a flight of ``duration`` s (t = 0, Δ, …, with Δ = dt log_every).

    Parameters
    ----------
    duration : float
        Flight duration, s.
    dt : float
        Integration step, s.
    log_every : int
        Integration steps per logged sample.

    Returns
    -------
    int
        ⌊duration / (dt · log_every)⌋ + 1.
    """
    from barrierplan.controllers.closed_loop import Timing

    # one rule for the sample count: the loop's own clock (what the simulator will log)
    return Timing(dt=dt, log_every=log_every).samples(duration)


def trace_bytes(duration: float, dt: float, log_every: int) -> int:
    """Bytes of one flight's trace: samples x fields x 8.

    Parameters
    ----------
    duration : float
        Flight duration, s.
    dt : float
        Integration step, s.
    log_every : int
        Integration steps per logged sample.

    Returns
    -------
    int
        Bytes (float64 entries).
    """
    return trace_samples(duration, dt, log_every) * trace_fields() * 8


def _gib(n: float) -> str:
    return f"{n / 1024**3:.3g} GiB"


def check_trace_size(sc, duration: float | None = None, *, traces: int = 1,
                     limit: int = MAX_TRACE_BYTES, what: str = "trace", fix: str = "") -> int:
    """Refuse a flight whose ``traces`` traces together would exceed ``limit`` bytes.

    Parameters
    ----------
    sc : Scenario
        Gives ``simulation.dt`` (s), ``log_every`` and, by default, ``duration`` (s).
    duration : float, optional
        Flight duration, s; default the scenario's.
    traces : int
        Flights held at once (e.g. a campaign chunk).
    limit : int
        Largest total size, bytes.
    what : str
        What the traces are, for the message.
    fix : str
        A further remedy put before the usual ones (e.g. ``"lower --chunk, "``).

    Returns
    -------
    int
        The estimate, bytes (0 for a non-positive or infinite duration).

    Raises
    ------
    OutputError
        The estimate exceeds ``limit``; the message gives the longest duration and the smallest
        ``log_every`` that fit.
    """
    duration = float(sc.duration if duration is None else duration)
    s = sc.simulation
    if not (math.isfinite(duration) and duration > 0):
        return 0
    samples = trace_samples(duration, s.dt, s.log_every)
    fields = trace_fields()
    total = traces * samples * fields * 8
    if total > limit:
        per_second = traces * fields * 8 / (s.dt * s.log_every)
        longest = limit / per_second
        step = s.control_every  # log_every stays a multiple of control_every
        log_every = step * math.ceil(total / limit * s.log_every / step)
        times = f"{traces} x " if traces > 1 else ""
        raise OutputError(
            f"a {duration:g} s flight at simulation.dt = {s.dt:g} s, log_every = {s.log_every} logs "
            f"{times}{samples:,} samples x {fields} fields x 8 B = {_gib(total)} of {what}, above the "
            f"{_gib(limit)} limit; {fix}shorten the duration (at most {longest:,.0f} s) or raise "
            f"[simulation] log_every to {log_every} or more"
        )
    return total


__all__ = ["MARKER", "WRITES", "MAX_TRACE_BYTES", "OutputError", "safe_component", "default_out",
           "check", "prepare", "trace_fields", "trace_samples", "trace_bytes", "check_trace_size"]
