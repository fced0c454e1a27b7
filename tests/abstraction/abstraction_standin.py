"""A small exact synthesizer for ``G !forbidden & GF g1 & ... & GF gk`` used as a stand-in.

Independent of barrierplan.discrete: on the abstraction of Section III-C every (state, input)
has one successor, so the only adversary is the labelling (the environment picks any
non-empty sequence of label sets of a state). The mission is realizable iff some strongly
connected set of safe states (no label set meets ``forbidden``), reachable from the initial
state through safe states, contains for every goal a state whose every label set has it and
has a cycle. The policy returned is that cycle, as a list of states; the states used are the cycle and
the path to it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from barrierplan.abstraction.planner import SynthesisOutcome


class Status(enum.Enum):
    REALIZABLE = "realizable"
    UNREALIZABLE = "unrealizable"


@dataclass(frozen=True)
class StandInResult:
    status: Status
    policy: object
    diagnosis: str | None


def _sccs(nodes, succ):
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def strong(v):  # iterative Tarjan
        work = [(v, iter(succ[v]))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        while work:
            u, it = work[-1]
            for x in it:
                if x not in index:
                    index[x] = low[x] = counter[0]
                    counter[0] += 1
                    stack.append(x)
                    on.add(x)
                    work.append((x, iter(succ[x])))
                    break
                if x in on:
                    low[u] = min(low[u], index[x])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[u])
                if low[u] == index[u]:
                    comp = set()
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.add(x)
                        if x == u:
                            break
                    out.append(comp)

    for v in nodes:
        if v not in index:
            strong(v)
    return out


def _path(src, targets, succ, allowed):
    """Shortest path (BFS) from src to a state in targets through allowed states."""
    parent, queue = {src: None}, [src]
    for u in queue:
        if u in targets and (u != src or len(queue) > 1 or src in targets):
            path = []
            while u is not None:
                path.append(u)
                u = parent[u]
            return path[::-1]
        for v in succ[u]:
            if v in allowed and v not in parent:
                parent[v] = u
                queue.append(v)
    raise AssertionError("no path inside a strongly connected set")


def _lasso(init, comp, succ, goals, labels):
    """States of one lasso: init into the cycle, then through a certain visit of every goal."""
    visit = {g: {s for s in comp if all(g in l for l in labels[s])} for g in sorted(goals)}
    reach_all = set(succ)
    first = visit[sorted(goals)[0]] if goals else set(comp)
    used = set(_path(init, first, succ, reach_all))
    here = [s for s in used if s in first][0] if goals else next(iter(first))
    for g in list(sorted(goals))[1:] + list(sorted(goals))[:1]:
        step = _path(here, visit[g] - {here} or visit[g], succ, comp)
        used |= set(step)
        here = step[-1]
    if not goals:  # a cycle through `here`
        nxt = [v for v in succ[here] if v in comp][0]
        used |= set(_path(nxt, {here}, succ, comp))
    return used


def make_standin(forbidden, goals):
    forbidden, goals = frozenset(forbidden), frozenset(goals)

    def synthesize(system: dict, formula) -> StandInResult:
        labels = {
            s: [frozenset(ls) for ls in system["labels"].get(s, [[]])] for s in system["states"]
        }
        safe = {s for s, ls in labels.items() if not any(l & forbidden for l in ls)}
        succ = {s: [] for s in safe}
        for s, _, t in system["transitions"]:
            if s in safe and t in safe:
                succ[s].append(t)
        init = system["initial"][0]
        if init not in safe:
            return SynthesisOutcome(False, StandInResult(Status.UNREALIZABLE, None, "unsafe"),
                                    diagnosis="the initial state is unsafe")
        seen, stack = {init}, [init]
        while stack:
            u = stack.pop()
            for v in succ[u]:
                if v not in seen:
                    seen.add(v)
                    stack.append(v)
        sub = {s: [t for t in succ[s] if t in seen] for s in seen}
        for comp in _sccs(sorted(seen), sub):
            cyclic = len(comp) > 1 or any(t in comp for t in sub[next(iter(comp))])
            if cyclic and all(any(all(g in l for l in labels[s]) for s in comp) for g in goals):
                used = _lasso(init, comp, sub, goals, labels)
                return SynthesisOutcome(True, StandInResult(Status.REALIZABLE, sorted(used), None),
                                        frozenset(used))
        return SynthesisOutcome(False, StandInResult(Status.UNREALIZABLE, None, "no safe cycle"),
                                diagnosis="no safe cycle visits every goal")

    return synthesize


# The built-in scenario's layout (scenario.py's BUILTIN_TOML), as abstraction values.
def paper_layout():
    """Return (workspace, regions, start) of the built-in scenario."""
    from barrierplan.abstraction.regions import Box, Region

    def box(name, lo, hi, labels):
        return Region(name, Box(lo, hi), frozenset(labels))

    regions = (
        box("o1", [10, 10, 0], [14, 30, 15], ["obstacle"]),
        box("o2", [20, 32, 0], [30, 40, 15], ["obstacle"]),
        box("o3", [24, 16, 0], [40, 20, 15], ["obstacle"]),
        box("o4", [18, 0, 0], [22, 10, 15], ["obstacle"]),
        box("t1", [2, 32, 2], [8, 38, 8], ["t1"]),
        box("t2", [32, 32, 2], [38, 38, 8], ["t2"]),
        box("t3", [32, 2, 2], [38, 8, 8], ["t3"]),
    )
    return Box([0, 0, 0], [40, 40, 15]), regions, (2.0, 2.0, 5.0)
