"""abstraction stage (Section III-C): regions and tubes, sampling roadmap, planning relation.

* :mod:`.regions` — boxes, polytopes, weighted-norm balls X_i, tubes (capsules) and their sound
  relation and label tests (eq. 11);
* :mod:`.roadmap` — the seeded sampling roadmap of admissible waypoints;
* :mod:`.planning_relation` — the abstraction 𝒯 (states ξ_ij, inputs μ_j, Theorem 2);
* :mod:`.planner` — the incremental loop sample → abstract → synthesize → refine.
"""

from .planner import PlannerBudget, PlanResult, PlanStats, plan
from .planning_relation import Abstraction, LegTable, build_abstraction, certify_legs
from .regions import Ball, Box, Polytope, Region, Relation, Tube, label_sets, relation, relations
from .roadmap import Roadmap, build_roadmap

__all__ = [
    "Abstraction",
    "Ball",
    "Box",
    "LegTable",
    "PlanResult",
    "PlanStats",
    "PlannerBudget",
    "Polytope",
    "Region",
    "Relation",
    "Roadmap",
    "Tube",
    "build_abstraction",
    "build_roadmap",
    "certify_legs",
    "label_sets",
    "plan",
    "relation",
    "relations",
]
