"""barrierplan: temporal-logic missions to barrier-certified hybrid controllers.

The pipeline (``docs/design.md``): ``ltl`` (LTL\\X) → ``abstraction`` (sampling planner,
certified legs) → ``discrete`` (synthesis) → ``controllers`` (Theorem 1's hybrid controller,
the CBF-QP) → ``simulation`` → ``report``; ``pipeline`` chains the stages and ``cli`` parses
arguments.

The names below are the public API; each is imported on first use, so that
``import barrierplan`` stays fast (JAX is loaded only by what flies or certifies).

Examples
--------
>>> import barrierplan as bp
>>> bp.evaluate(bp.parse_formula("G !o & GF t"), [], [["t"], []])
True
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> (module, attribute)
_EXPORTS = {
    # scenarios and the pipeline
    "Scenario": ("barrierplan.scenario", "Scenario"),
    "load_scenario": ("barrierplan.scenario", "load"),
    "builtin_scenario": ("barrierplan.scenario", "builtin"),
    "plan": ("barrierplan.pipeline", "plan"),
    "run": ("barrierplan.pipeline", "run"),
    "fly": ("barrierplan.pipeline", "fly"),
    "write_outputs": ("barrierplan.pipeline", "write_outputs"),
    # LTL\X
    "parse_formula": ("barrierplan.ltl", "parse"),
    "evaluate": ("barrierplan.ltl", "evaluate"),
    "translate": ("barrierplan.ltl", "translate"),
    "determinize": ("barrierplan.ltl", "determinize"),
    "Monitor": ("barrierplan.ltl", "Monitor"),
    # discrete synthesis
    "TransitionSystem": ("barrierplan.discrete.transition_system", "TransitionSystem"),
    "Policy": ("barrierplan.discrete.policy", "Policy"),
    "synthesize": ("barrierplan.discrete.synthesize", "synthesize"),
    "verify_policy": ("barrierplan.discrete.verify", "verify"),
    # planning
    "PlanningProblem": ("barrierplan.abstraction.planner", "PlanningProblem"),
    "PlannerConfig": ("barrierplan.abstraction.planner", "PlannerConfig"),
    "LegModel": ("barrierplan.abstraction.planner", "LegModel"),
    "Diagnosis": ("barrierplan.abstraction.planner", "Diagnosis"),
    "DiagnosisKind": ("barrierplan.abstraction.planner", "DiagnosisKind"),
    "planning_problem": ("barrierplan.abstraction.planner", "planning_problem"),
    "plan_abstraction": ("barrierplan.abstraction.planner", "plan"),
    "Box": ("barrierplan.abstraction.regions", "Box"),
    "Polytope": ("barrierplan.abstraction.regions", "Polytope"),
    "Region": ("barrierplan.abstraction.regions", "Region"),
    # the model, the barrier and the closed loop
    "System": ("barrierplan.systems.protocol", "System"),
    "SystemBase": ("barrierplan.systems.protocol", "SystemBase"),
    "Kinematics": ("barrierplan.systems.protocol", "Kinematics"),
    "pytree_dataclass": ("barrierplan._pytree", "pytree_dataclass"),
    "QuadrotorSystem": ("barrierplan.controllers.plants", "QuadrotorSystem"),
    "DoubleIntegratorSystem": ("barrierplan.controllers.plants", "DoubleIntegratorSystem"),
    "reference_derivatives": ("barrierplan.barriers.reference", "reference_derivatives"),
    "QuadrotorParams": ("barrierplan.systems.quadrotor", "QuadrotorParams"),
    "DisturbanceSet": ("barrierplan.systems.disturbances", "DisturbanceSet"),
    "WindModel": ("barrierplan.systems.disturbances", "WindModel"),
    "BarrierParams": ("barrierplan.barriers.quadrotor", "BarrierParams"),
    "certify_leg": ("barrierplan.barriers.verify", "certify_leg"),
    "CertifierSettings": ("barrierplan.barriers.verify", "CertifierSettings"),
    "TrackerGains": ("barrierplan.controllers.geometric", "TrackerGains"),
    "InputBounds": ("barrierplan.controllers.safety_filter", "InputBounds"),
    "ClosedLoop": ("barrierplan.controllers.closed_loop", "ClosedLoop"),
    "FilterSettings": ("barrierplan.controllers.closed_loop", "FilterSettings"),
    "Timing": ("barrierplan.controllers.closed_loop", "Timing"),
    "simulate": ("barrierplan.simulation.simulate", "simulate"),
    "simulate_batch": ("barrierplan.simulation.simulate", "simulate_batch"),
    "ScheduleSupervisor": ("barrierplan.simulation.simulate", "ScheduleSupervisor"),
    "Trace": ("barrierplan.simulation.trace", "Trace"),
    # errors
    "Error": ("barrierplan.errors", "Error"),
    "ScenarioError": ("barrierplan.errors", "ScenarioError"),
    "SpecError": ("barrierplan.errors", "SpecError"),
    "SpecSyntaxError": ("barrierplan.errors", "SpecSyntaxError"),
    "SolverError": ("barrierplan.errors", "SolverError"),
}

__all__ = ["__version__", *sorted(_EXPORTS)]


def __getattr__(name: str):
    try:
        module, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'barrierplan' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
