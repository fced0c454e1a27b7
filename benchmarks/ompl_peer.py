"""The OMPL 2.0 peer of ``bench_planning.py``: PRM* and RRT-Connect routes on the same geometry.

Install: ``.venv/bin/pip install ompl`` (OMPL 2.0.1, a manylinux wheel with nanobind bindings:
``from ompl import base as ob, geometric as og, util as ou``).

The geometry is barrierplan's: a state is a tube centre r in R^3, the state space's bounds are
the workspace shrunk by rho = (epsilon + clearance) / sqrt(w) (so a ball of radius rho keeps
inside the workspace), a state is valid iff its ball keeps more than rho (weighted metric)
from every obstacle box, and a motion a -> b is valid iff
``barrierplan.abstraction.regions.segment_box_distance`` (the planner's exact tube-vs-box
test, in the weighted coordinates sqrt(w) * r) exceeds rho for every obstacle. A query is a
route from the start to one target's centre box (the target shrunk by epsilon):

* PRM* (``og.PRMstar``), one roadmap per map instance reused across its targets (PRM is a
  multi-query planner: ``clearQuery`` and a new problem definition per target). The goal is
  the centre of the target's centre box (``ob.GoalState``); the generators keep that whole
  box more than rho from every obstacle, so any route into the box extends to its centre.
  The optimisation objective's cost threshold is infinite: solve stops at the first route.
* RRT-Connect (``og.RRTConnect``), a fresh planner per target, whose goal is the centre box
  itself (``ob.GoalSpace`` over a RealVectorStateSpace bounded to it).

Why GoalState for PRM*: ``PRM::solve`` checks for solutions in a second C++ thread that takes
the roadmap's mutex and, with a sampleable goal region, draws more goal states there, calling
the Python validity checker; the bindings do not release the GIL during ``solve``, so that
thread and the main one (holding the GIL, waiting for the mutex) deadlock. A single goal state
is added before the thread starts. As a guard, the benchmark runs this module in a child
process with a timeout (``python ompl_peer.py IN.json OUT.json``).

OMPL cannot prove that no route exists: on a blocked map a query runs to its time limit.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np


def available() -> str | None:
    """OMPL's version if ``ompl`` imports, else None."""
    try:
        from importlib.metadata import version

        import ompl  # noqa: F401

        return version("ompl")
    except ImportError:
        return None


class _Geometry:
    def __init__(self, inst: dict):
        from barrierplan.abstraction.regions import segment_box_distance

        self._sbd = segment_box_distance
        self.sw = np.sqrt(np.asarray(inst["weights"], float))
        self.radius = float(inst["radius"])  # epsilon + clearance, weighted metres
        obst = np.asarray(inst["obstacles"], float).reshape(-1, 2, 3)
        self.lo = obst[:, 0] * self.sw
        self.hi = obst[:, 1] * self.sw
        self.state_checks = 0
        self.motion_checks = 0
        self.exact_tests = 0

    def point_ok(self, y: np.ndarray) -> bool:
        g = np.maximum(np.maximum(self.lo - y, 0.0), y - self.hi)
        return bool(np.all(np.einsum("ij,ij->i", g, g) > self.radius**2))

    def segment_ok(self, ya: np.ndarray, yb: np.ndarray) -> bool:
        # Boxes farther than rho (L-inf) from the segment's bounding box cannot meet the tube:
        # a sound pre-filter; the rest get the exact test.
        r = self.radius
        near = np.all((self.lo <= np.maximum(ya, yb) + r) & (self.hi >= np.minimum(ya, yb) - r),
                      axis=1)
        for k in np.flatnonzero(near):
            self.exact_tests += 1
            if self._sbd(ya[None], yb[None], self.lo[k], self.hi[k])[0] <= r:
                return False
        return True


def _space(ob, lower, upper):
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    bounds.low = [float(x) for x in lower]
    bounds.high = [float(x) for x in upper]
    space.setBounds(bounds)
    return space


def run_instance(inst: dict, time_limit: float) -> dict:
    """All queries of one map instance; see the module docstring."""
    from ompl import base as ob
    from ompl import geometric as og

    geo = _Geometry(inst)
    sw = geo.sw
    space = _space(ob, inst["domain"][0], inst["domain"][1])
    si = ob.SpaceInformation(space)

    def valid(s) -> bool:
        geo.state_checks += 1
        return geo.point_ok(np.array([s[0], s[1], s[2]]) * sw)

    class Motion(ob.MotionValidator):
        def checkMotion(self, a, b) -> bool:  # noqa: N802 - OMPL's name
            geo.motion_checks += 1
            return geo.segment_ok(np.array([a[0], a[1], a[2]]) * sw,
                                  np.array([b[0], b[1], b[2]]) * sw)

    si.setStateValidityChecker(valid)
    motion = Motion(si)
    si.setMotionValidator(motion)
    si.setup()

    def state(p):
        s = si.allocState()
        for i in range(3):
            s[i] = float(p[i])
        return s

    start = state(inst["start"])

    def problem(goal):
        pdef = ob.ProblemDefinition(si)
        pdef.addStartState(start)
        pdef.setGoal(goal)
        obj = ob.PathLengthOptimizationObjective(si)
        obj.setCostThreshold(ob.Cost(math.inf))  # the first route satisfies it
        pdef.setOptimizationObjective(obj)
        return pdef, obj

    out = {"start_valid": bool(si.isValid(start) and si.satisfiesBounds(start)),
           "prm": {}, "rrtc": {}}
    keep = []  # OMPL objects the C++ side references
    prm = og.PRMstar(si)
    for name, _lo, _hi, point in inst["targets"]:
        g = ob.GoalState(si)
        g.setState(state(point))
        pdef, obj = problem(g)
        keep += [g, pdef, obj]
        if not si.isValid(state(point)):
            out["prm"][name] = {"ok": False, "seconds": 0.0, "cpu": 0.0, "note": "goal state invalid"}
            continue
        prm.clearQuery()
        prm.setProblemDefinition(pdef)
        t0, c0 = time.perf_counter(), time.process_time()
        prm.solve(float(time_limit))
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        out["prm"][name] = {"ok": bool(pdef.hasExactSolution()), "seconds": dt, "cpu": dc,
                            "milestones": int(prm.milestoneCount())}
    for name, centre_lo, centre_hi, _point in inst["targets"]:
        lo = np.maximum(centre_lo, inst["domain"][0])
        hi = np.minimum(centre_hi, inst["domain"][1])
        if np.any(lo > hi):
            out["rrtc"][name] = {"ok": False, "seconds": 0.0, "cpu": 0.0, "note": "centre box outside bounds"}
            continue
        gspace = _space(ob, lo, hi)
        g = ob.GoalSpace(si)
        g.setSpace(gspace)
        pdef, obj = problem(g)
        planner = og.RRTConnect(si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        keep += [gspace, g, pdef, obj, planner]
        t0, c0 = time.perf_counter(), time.process_time()
        planner.solve(float(time_limit))
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        out["rrtc"][name] = {"ok": bool(pdef.hasExactSolution()), "seconds": dt, "cpu": dc}
    out["state_checks"] = geo.state_checks
    out["motion_checks"] = geo.motion_checks
    out["exact_tube_box_tests"] = geo.exact_tests
    keep.append(prm)
    return out


def main(argv: list[str]) -> None:
    from ompl import util as ou

    with open(argv[0], encoding="utf-8") as f:
        job = json.load(f)
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(int(job["seed"]) + 1)  # OMPL rejects seed 0; set once per process
    results = [run_instance(inst, job["time_limit"]) for inst in job["instances"]]
    with open(argv[1], "w", encoding="utf-8") as f:
        json.dump(results, f)
    sys.stdout.flush()
    sys.stderr.flush()
    # nanobind reports OMPL's Python-side trampolines as leaks at interpreter exit; skip that.
    os._exit(0)


if __name__ == "__main__":
    main(sys.argv[1:])
