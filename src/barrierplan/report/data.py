"""Plain-data helpers the report shares: status names, decimation, the policy's cycle, flags.

Nothing here imports the rest of barrierplan: the report reads what it is handed (summary
dicts, trace arrays). ``FILTER_STATUS_NAMES`` mirrors
``barrierplan.controllers.safety_filter.FilterStatus`` (a test keeps the two equal).
"""

from __future__ import annotations

import math

import numpy as np

#: Logged ``filter_status`` code -> name (docs/formats.md, trace.npz).
FILTER_STATUS_NAMES = {0: "inactive", 1: "active", 2: "infeasible", 3: "degenerate"}


def status_name(code) -> str:
    """Return the safety filter's name for a QP status code (``"unknown (c)"`` if not one).

    Parameters
    ----------
    code : int or str
        A status code as logged.

    Returns
    -------
    str
        E.g. ``"active"``.
    """
    try:
        return FILTER_STATUS_NAMES.get(int(code), f"unknown ({code})")
    except (TypeError, ValueError):
        return f"unknown ({code})"


def named_status_counts(counts: dict | None) -> dict[str, int]:
    """``{"0": 5, "1": 3}`` -> ``{"inactive": 5, "active": 3}`` (codes in order).

    Parameters
    ----------
    counts : dict or None
        QP status code (int or str) to number of control updates.

    Returns
    -------
    dict of str to int
        Status name to count, by code.
    """
    out: dict[str, int] = {}
    if not counts:
        return out
    for k in sorted(counts, key=_code_key):
        out[status_name(k)] = int(counts[k])
    return out


def _code_key(k):
    try:
        return (0, int(k), str(k))
    except (TypeError, ValueError):
        return (1, 0, str(k))


def is_no_barrier(summary: dict | None) -> bool:
    """True when the flight is the nominal tracker alone (``--no-barrier``).

    ``summary["use_barrier"] is False`` (``fly``) or ``summary["no_barrier_run"] is True``.

    Parameters
    ----------
    summary : dict or None
        A ``summary.json`` object.

    Returns
    -------
    bool
        False when ``summary`` is None or says nothing.
    """
    s = summary or {}
    return s.get("use_barrier") is False or s.get("no_barrier_run") is True


NO_BARRIER_TAG = "no barrier: nominal tracker alone"
NO_BARRIER_TITLE = "NO BARRIER — the nominal tracker alone (--no-barrier)"


def cycle_period(cycle) -> tuple[list, int]:
    """The shortest block that the cycle repeats, and how many times it does.

    ``[a, b, c, a, b, c]`` -> ``([a, b, c], 2)``; a cycle that is no exact repetition is
    returned whole, once.

    Parameters
    ----------
    cycle : sequence or None
        The policy's cycle, e.g. a list of state names.

    Returns
    -------
    tuple of (list, int)
        The block and the repetition count.
    """
    seq = list(cycle or [])
    n = len(seq)
    for p in range(1, n + 1):
        if n % p == 0 and all(seq[i] == seq[i % p] for i in range(n)):
            return seq[:p], n // p
    return seq, 1


def decimate(n: int, max_points: int = 3000, *, keep_min=None, keep=()) -> np.ndarray:
    """At most ``max_points`` sorted sample indices out of ``n`` for an interactive plot.

    The samples are cut into buckets; each bucket keeps its first sample and, for every array in
    ``keep_min`` (e.g. h0), the sample where that array is lowest in the bucket, so every dip
    survives and the global minimum of each is kept exactly. ``keep`` adds indices that must
    be kept (the last sample is always kept).

    Parameters
    ----------
    n : int
        Number of samples.
    max_points : int
        Largest number of indices returned (plus the ``keep`` indices).
    keep_min : sequence of array_like, shape (n,), optional
        Arrays whose dips every bucket keeps.
    keep : iterable of int
        Indices always kept.

    Returns
    -------
    numpy.ndarray of int
        Sorted, distinct sample indices.
    """
    if n <= 0:
        return np.zeros(0, int)
    if n <= max_points:
        return np.arange(n)
    arrays = [np.asarray(a, float) for a in (keep_min or ())]
    extra = {int(k) for k in keep if 0 <= int(k) < n} | {n - 1}
    for a in arrays:
        if len(a) == n and np.isfinite(a).any():
            extra.add(int(np.nanargmin(a)))
    per_bucket = 1 + len(arrays)
    buckets = max(1, (max_points - len(extra)) // per_bucket)
    size = math.ceil(n / buckets)
    starts = np.arange(0, n, size)
    chosen = [starts]
    for a in arrays:
        if len(a) != n:
            continue
        padded = np.full(len(starts) * size, np.inf)
        vals = np.where(np.isfinite(a), a, np.inf)
        padded[:n] = vals
        chosen.append(starts + np.argmin(padded.reshape(len(starts), size), axis=1))
    idx = np.unique(np.concatenate([*chosen, np.fromiter(extra, int)]))
    idx = idx[idx < n]
    if len(idx) > max_points:  # only if keep was huge: thin the non-mandatory ones
        mandatory = np.fromiter(extra, int)
        rest = np.setdiff1d(idx, mandatory)
        room = max(0, max_points - len(mandatory))
        rest = rest[np.linspace(0, len(rest) - 1, room).astype(int)] if room and len(rest) else rest[:0]
        idx = np.unique(np.concatenate([rest, mandatory]))[:max_points]
    return idx


def interval_max(values, idx: np.ndarray) -> np.ndarray:
    """For kept indices ``idx`` (sorted), the max of ``values`` over [idx[k], idx[k+1]).

    Parameters
    ----------
    values : array_like, shape (n,)
        One value per sample.
    idx : numpy.ndarray of int
        Kept sample indices, sorted (:func:`decimate`).

    Returns
    -------
    numpy.ndarray, shape (len(idx),)
        The last interval runs to the end.
    """
    v = np.asarray(values)
    if not len(idx):
        return v[:0]
    return np.maximum.reduceat(v, idx) if len(v) else v[:0]


def interval_mean(values, idx: np.ndarray) -> np.ndarray:
    """Return, for kept indices ``idx`` (sorted), the mean of ``values`` over [idx[k], idx[k+1]).

    Parameters
    ----------
    values : array_like, shape (n,)
        One value per sample.
    idx : numpy.ndarray of int
        Kept sample indices, sorted (:func:`decimate`).

    Returns
    -------
    numpy.ndarray, shape (len(idx),)
        The last interval runs to the end.
    """
    v = np.asarray(values, float)
    if not len(idx):
        return v[:0]
    sums = np.add.reduceat(v, idx)
    lengths = np.diff(np.append(idx, len(v)))
    return sums / np.maximum(lengths, 1)
