#!/usr/bin/env python3
r"""Re-check a ``barrierplan fly`` / ``run`` output folder from its raw arrays, independently.

    python tests/flight_check.py DIR [--mission] [--require-gust] [--paper] [--min-visits N]

This is barrierplan's own outside check of a flight (docs/formats.md describes the files it
reads). It imports nothing from ``barrierplan``: it reads ``trace.npz``, ``summary.json`` and
``scenario.toml`` with NumPy, ``json`` and ``tomllib`` and recomputes every claim it checks
from the raw arrays and the regions as written in the folder. Always:

* h0 by eq. (13) of the paper from ``position``, ``euler`` and ``reference``, with the weighted
  norm of ``[barrier] norm_weights`` and the thrust axis :math:`R e_3`, R = Rz(ψ) Ry(θ) Rx(φ)
  built as a matrix product (a plant without attitude, such as ``[vehicle] model =
  "double_integrator"``, logs ``euler`` = 0, so the axis is e3, exactly its barrier's); it must match the trace's ``h0`` and its minimum must match
  ``summary.json``'s ``min_h0`` and stay >= 0 (up to a small sampled-data tolerance);
* the deviation :math:`\|r - r_0\|_W \le \epsilon`, and ``max_deviation_m``;
* h1 >= 0 up to a tolerance, and ``min_h1``;
* every applied disturbance component :math:`|d_i| \le` ``[disturbance] bound``, and
  ``max_disturbance_n``;
* the samples inside an obstacle (grown by ``[vehicle] arm_radius``) against
  ``obstacle_samples``, the clearance per obstacle against ``obstacle_clearance_m`` and
  ``min_obstacle_clearance_m``, the entries into each ``GF`` target against
  ``target_visits``, and the simulated time against ``simulated_time_s``.

``--require-gust``: every gust of ``[[disturbance.wind]]`` lies inside the trace, the applied
wind pushes along the gust's direction at (nearly) its full strength while the gust is at its
plateau, and the safety filter changed the nominal input during the gust.

``--mission`` (a ``run`` folder): the planning outputs and the report exist, the run says it is
realizable, no sample lies inside an obstacle, every ``GF`` target is entered at least
``--min-visits`` times (default 1), the flight lasts the scenario's ``duration``, the hybrid
controller never faulted, the abstract states index ``abstraction.json``, and the summary says
the mission holds on the observed labels.

``--paper`` (with or without ``--mission``): the scenario has the paper's Section IV shape (at least four obstacles and three
``GF`` targets).

As a library: ``check(folder, require_gust=False, mission=False) -> list of problems`` (empty:
everything holds). As a script: the problems, one per line, then one summary line; exit 0 iff
there are none (1 otherwise, 2 on a usage error).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

#: Arrays the checker reads, with their trailing shapes (time is axis 0). ``u`` and
#: ``u_nominal`` have the plant's m input columns (None here): the same m for both, 4 for
#: ``[vehicle] model = "quadrotor"``, 3 for ``"double_integrator"``.
TRACE_ARRAYS = {
    "t": (), "position": (3,), "velocity": (3,), "euler": (3,), "omega": (3,),
    "reference": (3,), "h0": (), "h1": (), "u_nominal": (None,), "u": (None,),
    "disturbance": (3,), "abstract_state": (),
}
#: Input columns per ``[vehicle] model`` (a System of user code is not named in scenario.toml).
INPUT_COLUMNS = {"quadrotor": 4, "double_integrator": 3}
#: Files a ``run`` folder holds besides the three every flight has.
MISSION_FILES = ("abstraction.json", "policy.json", "report.html", "figures/trajectory.png",
                 "figures/barriers.png", "figures/inputs.png")

#: Recomputed h0 and the logged one may differ by rounding only (relative to epsilon^2).
H0_AGREEMENT = 1e-6
#: A min h0 (or deviation beyond epsilon) within this of the bound is the zero-order hold of a
#: sampled controller, not a violation (the README quantifies it: ~5e-4 at 1 ms, worst case).
H0_FLOOR = -1e-3
H1_FLOOR = -1e-2
DEVIATION_SLACK = 1e-3
#: Summary numbers are the same float64 reductions of the same arrays: they agree to rounding.
SUMMARY_AGREEMENT = 1e-9
#: During a gust's plateau the wind along its direction reaches this share of its strength.
GUST_SHARE = 0.9
#: |u - u_nominal| above this counts as the filter having changed the input.
FILTER_ACTED = 1e-9


# ----------------------------------------------------------------------------- geometry


def thrust_axis(euler: np.ndarray) -> np.ndarray:
    """Return R(ξ) e3 per sample, (N, 3), with R = Rz(ψ) Ry(θ) Rx(φ) multiplied out as matrices."""
    phi, theta, psi = euler[:, 0], euler[:, 1], euler[:, 2]
    one, zero = np.ones_like(phi), np.zeros_like(phi)

    def stack(rows):
        return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)  # (N, 3, 3)

    rx = stack([[one, zero, zero],
                [zero, np.cos(phi), -np.sin(phi)],
                [zero, np.sin(phi), np.cos(phi)]])
    ry = stack([[np.cos(theta), zero, np.sin(theta)],
                [zero, one, zero],
                [-np.sin(theta), zero, np.cos(theta)]])
    rz = stack([[np.cos(psi), -np.sin(psi), zero],
                [np.sin(psi), np.cos(psi), zero],
                [zero, zero, one]])
    rot = rz @ ry @ rx
    return rot[:, :, 2]


def h0_eq13(position, euler, reference, barrier: dict) -> np.ndarray:
    r"""Eq. (13): ε²(1−β) − ‖r − r0‖²_W − ε²β/(π/2) · a1 · arctan(a2 (r − r0)ᵀ R e3 + a3), (N,)."""
    eps, beta = float(barrier["epsilon"]), float(barrier["beta"])
    a1, a2, a3 = float(barrier["a1"]), float(barrier["a2"]), float(barrier["a3"])
    w = np.asarray(barrier.get("norm_weights", [1.0, 1.0, 1.0]), float)
    e = np.asarray(position, float) - np.asarray(reference, float)
    norm2 = np.einsum("i,ni,ni->n", w, e, e)
    along_thrust = np.einsum("ni,ni->n", e, thrust_axis(np.asarray(euler, float)))
    return eps**2 * (1.0 - beta) - norm2 - eps**2 * beta / (math.pi / 2.0) * a1 * np.arctan(
        a2 * along_thrust + a3)


def weighted_deviation(position, reference, barrier: dict) -> np.ndarray:
    """‖r − r0‖_W per sample, m."""
    w = np.asarray(barrier.get("norm_weights", [1.0, 1.0, 1.0]), float)
    e = np.asarray(position, float) - np.asarray(reference, float)
    return np.sqrt(np.einsum("i,ni,ni->n", w, e, e))


class Region:
    """A scenario region as written in scenario.toml: a closed box or polytope A r <= b."""

    def __init__(self, table: dict):
        self.name = str(table["name"])
        self.kind = table.get("kind", "box")
        self.labels = tuple(table.get("labels", [self.name]))
        if self.kind == "box":
            self.lower = np.asarray(table["lower"], float)
            self.upper = np.asarray(table["upper"], float)
        elif self.kind == "polytope":
            self.A = np.asarray(table["A"], float)
            self.b = np.asarray(table["b"], float)
        else:
            raise ValueError(f"region {self.name!r}: unknown kind {self.kind!r}")

    def contains(self, points: np.ndarray, grow: float = 0.0) -> np.ndarray:
        """Which points (N, 3) lie in the region grown by ``grow`` m (per axis for a box, per face for a polytope)."""
        if self.kind == "box":
            return np.all((points >= self.lower - grow) & (points <= self.upper + grow), axis=1)
        return np.all(points @ self.A.T <= self.b + grow * np.linalg.norm(self.A, axis=1), axis=1)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance to the region, 0 inside (a polytope: its largest face distance, a lower bound)."""
        if self.kind == "box":
            below = np.clip(self.lower - points, 0.0, None)
            above = np.clip(points - self.upper, 0.0, None)
            return np.linalg.norm(below + above, axis=1)  # one of the two is 0 per axis
        faces = (points @ self.A.T - self.b) / np.linalg.norm(self.A, axis=1)
        return np.clip(faces.max(axis=1), 0.0, None)


def entries(mask: np.ndarray) -> int:
    """Separate entries into a set: being inside at the first sample counts as one."""
    m = np.asarray(mask, bool)
    if not len(m):
        return 0
    return int(m[0]) + int(np.count_nonzero(m[1:] & ~m[:-1]))


# ----------------------------------------------------------------------------- the mission's targets

_LOWER_THAN_AND = re.compile(r"\|\||\||\\/|<-->|<->|<=>|-->|->|=>|\^|\bxor\b")
_GF = re.compile(r'(?:G|\[\])\s*(?:F|<>)\s*(?:"((?:[^"\\]|\\.)+)"|([A-Za-z_][A-Za-z0-9_.]*))')


def _wrapped(text: str) -> bool:
    """True when the whole text is one parenthesized group."""
    if not (text.startswith("(") and text.endswith(")")):
        return False
    depth, quoted = 0, False
    for k, c in enumerate(text):
        if c == '"':
            quoted = not quoted
        elif not quoted and c == "(":
            depth += 1
        elif not quoted and c == ")":
            depth -= 1
            if depth == 0 and k < len(text) - 1:
                return False
    return True


def _top_level(text: str) -> tuple[list[str], str]:
    """Split at depth-0 ``&`` (``&&``, ``/\\``); also return the depth-0 text (quotes blanked)."""
    parts, buf, flat, depth, quoted, k = [], [], [], 0, False, 0
    while k < len(text):
        c = text[k]
        if c == '"':
            quoted = not quoted
        if not quoted and c in "()":
            depth += 1 if c == "(" else -1
        at_top = depth == 0 and not quoted
        if at_top and (text.startswith("&&", k) or text.startswith("/\\", k)):
            parts.append("".join(buf))
            buf = []
            flat.append(" & ")
            k += 2
            continue
        if at_top and c == "&":
            parts.append("".join(buf))
            buf = []
            flat.append(" & ")
            k += 1
            continue
        buf.append(c)
        flat.append(c if at_top and c != '"' else " ")
        k += 1
    parts.append("".join(buf))
    return parts, "".join(flat)


def _conjuncts(text: str) -> list[str]:
    text = text.strip()
    while _wrapped(text):
        text = text[1:-1].strip()
    parts, flat = _top_level(text)
    # An operator binding looser than & at depth 0 means the formula is not a conjunction.
    if len(parts) == 1 or _LOWER_THAN_AND.search(flat):
        return [text]
    return [c for p in parts for c in _conjuncts(p)]


def _unparenthesized(text: str) -> str:
    """The text with parentheses outside double quotes turned into blanks (``G(F t1)`` -> ``G F t1``).

    Blanks, not nothing: ``GF(a)U(b)`` must stay ``GF a U b`` (an until), not become ``GFaUb``.
    """
    out, quoted = [], False
    for c in text:
        if c == '"':
            quoted = not quoted
        out.append(" " if not quoted and c in "()" else c)
    return "".join(out)


def recurrence_targets(specification: str) -> list[str]:
    """Propositions p with a top-level conjunct ``G F p`` (in any of Spot's spellings), in order."""
    out = []
    for conjunct in _conjuncts(specification):
        m = _GF.fullmatch(_unparenthesized(conjunct).strip())
        if m and m.group(2) not in ("true", "false"):
            name = m.group(1).replace('\\"', '"') if m.group(1) is not None else m.group(2)
            if name not in out:
                out.append(name)
    return out


# ----------------------------------------------------------------------------- the checks


def _close(a, b, tol=SUMMARY_AGREEMENT) -> bool:
    return abs(float(a) - float(b)) <= tol * max(1.0, abs(float(a)), abs(float(b)))


def _summary_number(summary: dict, key: str, value: float, problems: list, what: str) -> None:
    claimed = summary.get(key)
    if claimed is None:
        problems.append(f"summary.json lacks {key!r} ({what})")
    elif not _close(claimed, value):
        problems.append(f"summary {key} {float(claimed):.9g} != {value:.9g} recomputed ({what})")


def _load(folder: Path, mission: bool, problems: list):
    missing = [f for f in ("summary.json", "trace.npz", "scenario.toml") if not (folder / f).is_file()]
    if missing:
        problems.append(f"missing outputs in {folder}: {', '.join(missing)}")
        return None
    if mission:
        missing = [f for f in MISSION_FILES if not (folder / f).is_file()]
        if missing:
            problems.append(f"missing outputs of a run in {folder}: {', '.join(missing)}")
    try:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        scenario = tomllib.loads((folder / "scenario.toml").read_text(encoding="utf-8"))
        with np.load(folder / "trace.npz") as data:
            lacking = [k for k in TRACE_ARRAYS if k not in data.files]
            if lacking:
                problems.append(f"trace.npz lacks {', '.join(lacking)}")
                return None
            trace = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, tomllib.TOMLDecodeError) as exc:
        problems.append(f"cannot read the outputs in {folder}: {exc}")
        return None
    n = trace["t"].shape
    model = scenario.get("vehicle", {}).get("model", "quadrotor")
    width = trace["u"].shape[-1:] if trace["u"].ndim == 2 else (INPUT_COLUMNS.get(model, 4),)
    for key, tail in TRACE_ARRAYS.items():
        tail = width if tail == (None,) else tail
        if trace[key].shape != n + tail or len(n) != 1:
            problems.append(f"trace {key} has shape {trace[key].shape}, expected {n + tail} (time first)")
    if any(p.startswith("trace ") for p in problems):
        return None
    if n[0] < 2:
        problems.append(f"trace has {n[0]} samples; a flight needs at least 2")
        return None
    return summary, scenario, trace


def _check_barrier(summary, scenario, tr, problems, facts) -> None:
    barrier = scenario["barrier"]
    eps = float(barrier["epsilon"])
    h0 = h0_eq13(tr["position"], tr["euler"], tr["reference"], barrier)
    gap = np.abs(h0 - tr["h0"])
    k = int(np.argmax(gap))
    if gap[k] > H0_AGREEMENT * max(1.0, eps**2):
        problems.append(f"trace h0 differs from eq. (13) recomputed from position/euler/reference by "
                        f"{gap[k]:.3g} at t = {tr['t'][k]:.3f} s (trace {tr['h0'][k]:.6g}, eq. 13 {h0[k]:.6g})")
    k = int(np.argmin(h0))
    facts["min_h0"] = float(h0[k])
    if h0[k] < H0_FLOOR:
        problems.append(f"recomputed h0 goes negative: min {h0[k]:.4g} at t = {tr['t'][k]:.3f} s")
    claimed = summary.get("min_h0")
    if claimed is None:
        problems.append("summary.json lacks 'min_h0'")
    else:
        if not _close(claimed, float(tr["h0"].min())):
            problems.append(f"summary min_h0 {float(claimed):.9g} != the trace's min h0 {float(tr['h0'].min()):.9g}")
        if abs(float(claimed) - float(h0[k])) > H0_AGREEMENT * max(1.0, eps**2):
            problems.append(f"summary min_h0 {float(claimed):.9g} != min of eq. (13) recomputed {h0[k]:.9g}")

    dev = weighted_deviation(tr["position"], tr["reference"], barrier)
    k = int(np.argmax(dev))
    facts["max_deviation_m"] = float(dev[k])
    if dev[k] > eps * (1.0 + DEVIATION_SLACK):
        problems.append(f"deviation |r - r0|_W reaches {dev[k]:.4f} m > epsilon {eps:g} m at t = {tr['t'][k]:.3f} s")
    _summary_number(summary, "max_deviation_m", float(dev[k]), problems, "max |r - r0|_W")
    if "epsilon" in summary and not _close(summary["epsilon"], eps):
        problems.append(f"summary epsilon {summary['epsilon']} != scenario barrier.epsilon {eps}")

    h1_min = float(tr["h1"].min())
    if h1_min < H1_FLOOR:
        k = int(np.argmin(tr["h1"]))
        problems.append(f"h1 goes negative: min {h1_min:.4g} at t = {tr['t'][k]:.3f} s")
    _summary_number(summary, "min_h1", h1_min, problems, "the trace's min h1")


def _check_disturbance(summary, scenario, tr, problems, facts) -> None:
    bound = float(scenario.get("disturbance", {}).get("bound", 0.0))
    d = np.abs(tr["disturbance"])
    peak = float(d.max())
    facts["peak_wind_n"] = peak
    if peak > bound + 1e-9:
        k, i = np.unravel_index(int(np.argmax(d)), d.shape)
        problems.append(f"applied disturbance |d_{'xyz'[i]}| = {peak:.3f} N at t = {tr['t'][k]:.3f} s "
                        f"exceeds the bound {bound:g} N of D")
    _summary_number(summary, "max_disturbance_n", peak, problems, "max |d_i|")


def _obstacles(scenario) -> list[Region]:
    return [r for r in (Region(t) for t in scenario.get("regions", [])) if "obstacle" in r.labels]


def _check_obstacles(summary, scenario, tr, problems, facts, mission: bool) -> None:
    arm = float(scenario.get("vehicle", {}).get("arm_radius", 0.0))
    pos = tr["position"]
    obstacles = _obstacles(scenario)
    inside = {r.name: int(np.count_nonzero(r.contains(pos, grow=arm))) for r in obstacles}
    hits = sum(inside.values())
    facts["obstacle_samples"] = hits
    if mission and hits:
        where = ", ".join(f"{n}: {c}" for n, c in inside.items() if c)
        problems.append(f"{hits} trace samples inside obstacles grown by arm_radius {arm:g} m ({where})")
    if summary.get("obstacle_samples") != hits:
        problems.append(f"summary obstacle_samples {summary.get('obstacle_samples')!r} != {hits} recomputed "
                        f"(obstacles grown by arm_radius {arm:g} m)")
    if "arm_radius_m" in summary and not _close(summary["arm_radius_m"], arm):
        problems.append(f"summary arm_radius_m {summary['arm_radius_m']} != scenario vehicle.arm_radius {arm}")
    clearance = {r.name: float(r.distance(pos).min()) - arm for r in obstacles}
    claimed = summary.get("obstacle_clearance_m")
    if not isinstance(claimed, dict):
        problems.append("summary.json lacks 'obstacle_clearance_m' (per obstacle, m)")
    else:
        if set(claimed) != set(clearance):
            problems.append(f"summary obstacle_clearance_m names {sorted(claimed)}, the scenario's obstacles "
                            f"are {sorted(clearance)}")
        for name, value in clearance.items():
            if name in claimed and not _close(claimed[name], value):
                problems.append(f"summary obstacle_clearance_m[{name!r}] {float(claimed[name]):.9g} != "
                                f"{value:.9g} recomputed")
    lowest = min(clearance.values()) if clearance else None
    facts["min_clearance_m"] = lowest
    claimed_min = summary.get("min_obstacle_clearance_m")
    if (claimed_min is None) != (lowest is None) or (lowest is not None and not _close(claimed_min, lowest)):
        problems.append(f"summary min_obstacle_clearance_m {claimed_min!r} != {lowest!r} recomputed")


def _check_targets(summary, scenario, tr, problems, facts, mission: bool, min_visits: int) -> None:
    regions = [Region(t) for t in scenario.get("regions", [])]
    targets = recurrence_targets(str(scenario.get("specification", "")))
    pos = tr["position"]
    visits = {}
    for name in targets:
        mask = np.zeros(len(pos), bool)
        for r in regions:
            if name in r.labels:
                mask |= r.contains(pos)
        visits[name] = entries(mask)
    facts["visits"] = visits
    claimed = summary.get("target_visits")
    if not isinstance(claimed, dict):
        problems.append("summary.json lacks 'target_visits'")
        claimed = {}
    for name, count in visits.items():
        if claimed.get(name) != count:
            problems.append(f"summary target_visits[{name!r}] {claimed.get(name)!r} != {count} entries recomputed")
        if mission and count < min_visits:
            problems.append(f"GF target {name} entered {count} times in {tr['t'][-1] - tr['t'][0]:.1f} s "
                            f"(at least {min_visits} required)")


def _check_time(summary, scenario, tr, problems, facts, mission: bool) -> None:
    t = tr["t"]
    if not np.all(np.diff(t) > 0):
        problems.append("trace t is not strictly increasing")
    span = float(t[-1] - t[0])
    facts["span_s"] = span
    _summary_number(summary, "simulated_time_s", span, problems, "t[-1] - t[0]")
    if mission:
        duration = float(scenario.get("duration", 300.0))
        sim = scenario.get("simulation", {})
        interval = float(sim.get("dt", 1e-3)) * int(sim.get("log_every", 10))
        if abs(span - duration) > interval + 1e-6:
            problems.append(f"the trace spans {span:.3f} s, the scenario's duration is {duration:g} s")


def _check_gusts(scenario, tr, problems) -> None:
    bound = float(scenario.get("disturbance", {}).get("bound", 0.0))
    gusts = [w for w in scenario.get("disturbance", {}).get("wind", []) if w.get("kind") == "gust"]
    if not gusts:
        problems.append("--require-gust: the scenario has no [[disturbance.wind]] of kind 'gust'")
        return
    t, d = tr["t"], tr["disturbance"]
    changed = np.abs(tr["u"] - tr["u_nominal"]).max(axis=1) > FILTER_ACTED
    for g in gusts:
        start, end = float(g["start"]), float(g["end"])
        rise = float(g.get("rise", 2.0))
        where = f"gust {start:g}-{end:g} s"
        if t[0] > start or t[-1] < end:
            problems.append(f"the trace ({t[0]:.1f}-{t[-1]:.1f} s) does not cover the {where}")
            continue
        plateau = (t >= start + rise) & (t <= end - rise)
        if not plateau.any():
            plateau = (t >= start) & (t <= end)
        direction = np.asarray(g["direction"], float)
        direction = direction / np.linalg.norm(direction)
        # The clipped gust alone pushes along its direction by at least min(amplitude, bound).
        expected = min(float(g["amplitude"]), bound)
        push = float((d[plateau] @ direction).max()) if plateau.any() else 0.0
        if push < GUST_SHARE * expected:
            problems.append(f"{where}: the applied wind pushes along {direction.round(3).tolist()} by at most "
                            f"{push:.2f} N, expected about {expected:g} N")
        if not changed[(t >= start) & (t <= end)].any():
            problems.append(f"{where}: the safety filter never changed the nominal input")


def _check_mission(folder: Path, summary, scenario, tr, problems) -> None:
    if summary.get("realizable") is not True:
        problems.append(f"summary realizable is {summary.get('realizable')!r}, not true")
    if summary.get("spec_holds_on_trace") is not True:
        problems.append(f"summary spec_holds_on_trace is {summary.get('spec_holds_on_trace')!r}: the mission "
                        "does not hold on the observed labels")
    modes = tr["abstract_state"].astype(np.int64)
    faults = int(np.count_nonzero(modes < 0))
    if faults:
        problems.append(f"the hybrid controller faulted in {faults} samples (abstract_state < 0)")
    if "controller_faults" in summary and summary["controller_faults"] != faults:
        problems.append(f"summary controller_faults {summary['controller_faults']!r} != {faults} recomputed")
    try:
        states = json.loads((folder / "abstraction.json").read_text(encoding="utf-8"))["states"]
    except FileNotFoundError:
        pass  # reported with the missing outputs
    except (OSError, ValueError, KeyError, TypeError) as exc:
        problems.append(f"abstraction.json has no readable 'states': {exc}")
    else:
        if int(modes.max()) >= len(states):
            problems.append(f"abstract_state reaches {int(modes.max())}, abstraction.json has {len(states)} states")
        if summary.get("abstract_states") != len(states):
            problems.append(f"summary abstract_states {summary.get('abstract_states')!r} != {len(states)} "
                            "states in abstraction.json")


def _check_paper_shape(scenario, problems) -> None:
    n_obstacles = len(_obstacles(scenario))
    n_targets = len(recurrence_targets(str(scenario.get("specification", ""))))
    if n_obstacles < 4 or n_targets < 3:
        problems.append(f"scenario has {n_obstacles} obstacles and {n_targets} GF targets "
                        "(the paper's Section IV: 4 and 3)")


def examine(folder, *, require_gust: bool = False, mission: bool = False, paper: bool = False,
            min_visits: int = 1) -> tuple[list[str], dict]:
    """Check a folder; return ``(problems, facts)`` (facts: the recomputed numbers, for the summary line)."""
    folder = Path(folder)
    problems: list[str] = []
    facts: dict = {}
    loaded = _load(folder, mission, problems)
    if loaded is None:
        return problems, facts
    summary, scenario, tr = loaded
    finite = [k for k in TRACE_ARRAYS if not np.all(np.isfinite(tr[k]))]
    if finite:
        problems.append(f"trace arrays with NaN or inf: {', '.join(finite)}")
        return problems, facts
    try:
        _check_barrier(summary, scenario, tr, problems, facts)
        _check_disturbance(summary, scenario, tr, problems, facts)
        _check_obstacles(summary, scenario, tr, problems, facts, mission)
        _check_targets(summary, scenario, tr, problems, facts, mission, min_visits)
        _check_time(summary, scenario, tr, problems, facts, mission)
        if require_gust:
            _check_gusts(scenario, tr, problems)
        if mission:
            _check_mission(folder, summary, scenario, tr, problems)
        if paper:
            _check_paper_shape(scenario, problems)
    except (KeyError, TypeError, ValueError) as exc:
        problems.append(f"scenario.toml or summary.json is malformed: {type(exc).__name__}: {exc}")
    return problems, facts


def check(folder, require_gust: bool = False, mission: bool = False, *, paper: bool = False,
          min_visits: int = 1) -> list[str]:
    """Return the problems found in a flight's output folder (empty: every check holds)."""
    return examine(folder, require_gust=require_gust, mission=mission, paper=paper,
                   min_visits=min_visits)[0]


def _summary_line(problems: list[str], facts: dict) -> str:
    parts = []
    if "min_h0" in facts:
        parts.append(f"min h0 {facts['min_h0']:.4f}")
    if "max_deviation_m" in facts:
        parts.append(f"max |r - r0|_W {facts['max_deviation_m']:.3f} m")
    if "peak_wind_n" in facts:
        parts.append(f"peak |d_i| {facts['peak_wind_n']:.1f} N")
    if "obstacle_samples" in facts:
        parts.append(f"obstacle samples {facts['obstacle_samples']}")
    if facts.get("visits"):
        parts.append(f"visits {json.dumps(facts['visits'])}")
    if "span_s" in facts:
        parts.append(f"{facts['span_s']:.1f} s")
    head = f"FAIL ({len(problems)} problem{'s' if len(problems) != 1 else ''})" if problems else "ok"
    return f"{head}: " + (", ".join(parts) or "nothing could be checked")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", metavar="DIR", help="a `barrierplan fly` or `run` output folder")
    ap.add_argument("--require-gust", action="store_true",
                    help="the scenario's gusts are in the trace and the filter acted during them")
    ap.add_argument("--mission", action="store_true",
                    help="a `run` folder: no obstacle samples, every GF target entered, full duration")
    ap.add_argument("--paper", action="store_true",
                    help="the scenario has the paper's Section IV shape (4 obstacles, 3 GF targets)")
    ap.add_argument("--min-visits", type=int, default=1, metavar="N",
                    help="with --mission: entries each GF target needs (default 1)")
    args = ap.parse_args(argv)
    problems, facts = examine(args.folder, require_gust=args.require_gust, mission=args.mission,
                              paper=args.paper, min_visits=args.min_visits)
    for p in problems:
        print(p)
    print(_summary_line(problems, facts))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
