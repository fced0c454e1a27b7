r"""discrete stage: transition systems with non-deterministic labels → verified policies.

Public API
----------
``TransitionSystem``, ``ProgressGroup``, ``DeadEndWarning`` (transition_system);
``ProductGame``, ``build_game`` (game); ``attractor`` and the ``solve_*`` functions
(solvers); ``Policy``, ``extract_policy`` (policy); ``verify``, ``VerificationResult``
(verify); ``synthesize``, ``SynthesisResult``, ``Status``, ``UnusedPropositionWarning``
(synthesize).
"""

from .game import ProductGame, build_game
from .policy import Policy, extract_policy
from .solvers import (
    AttractorResult,
    GameSolution,
    attractor,
    solve,
    solve_buchi,
    solve_generalized_buchi,
    solve_parity,
    solve_reachability,
    solve_safety,
)
from .synthesize import Status, SynthesisResult, UnusedPropositionWarning, synthesize
from .transition_system import DeadEndWarning, ProgressGroup, TransitionSystem
from .verify import Step, VerificationResult, verify

__all__ = [
    "AttractorResult",
    "DeadEndWarning",
    "GameSolution",
    "Policy",
    "ProductGame",
    "ProgressGroup",
    "Status",
    "Step",
    "SynthesisResult",
    "TransitionSystem",
    "UnusedPropositionWarning",
    "VerificationResult",
    "attractor",
    "build_game",
    "extract_policy",
    "solve",
    "solve_buchi",
    "solve_generalized_buchi",
    "solve_parity",
    "solve_reachability",
    "solve_safety",
    "synthesize",
    "verify",
]
