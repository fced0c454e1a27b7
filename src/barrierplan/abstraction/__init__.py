"""abstraction stage (Section III-C): regions and tubes, sampling roadmap, planning relation.

* :mod:`.regions` — boxes, polytopes, weighted-norm balls X_i, tubes (capsules) and their sound
  relation and label tests (eq. 11);
* :mod:`.obstacles` — the forbidden shapes, indexed for the tube tests;
* :mod:`.freespace` — the conservative voxel map of free ball centres (proofs of "no route");
* :mod:`.mission` — what the formula needs of the map (letters, satisfiability, needed regions);
* :mod:`.roadmap` — the seeded PRM* roadmap of admissible waypoints;
* :mod:`.planning_relation` — the abstraction 𝒯 (states ξ_ij, inputs μ_j, Theorem 2);
* :mod:`.planner` — decide → sample → abstract → synthesize → certify lazily.
"""

from .freespace import FreeSpace
from .obstacles import ObstacleIndex
from .planner import (
    Diagnosis,
    DiagnosisKind,
    LegModel,
    PlannerConfig,
    PlanningProblem,
    PlanResult,
    PlanStats,
    plan,
    planning_problem,
)
from .planning_relation import Abstraction, LegTable, build_abstraction, certify_legs
from .regions import Ball, Box, Polytope, Region, Relation, Tube, label_sets, relation, relations
from .roadmap import Roadmap, RoadmapSettings, build_roadmap

__all__ = [
    "Abstraction",
    "Ball",
    "Box",
    "Diagnosis",
    "DiagnosisKind",
    "FreeSpace",
    "LegModel",
    "LegTable",
    "ObstacleIndex",
    "PlanResult",
    "PlanStats",
    "PlannerConfig",
    "PlanningProblem",
    "Polytope",
    "Region",
    "Relation",
    "Roadmap",
    "RoadmapSettings",
    "Tube",
    "build_abstraction",
    "build_roadmap",
    "certify_legs",
    "label_sets",
    "plan",
    "planning_problem",
    "relation",
    "relations",
]
