r"""The closed loop as one value: plant, barrier, tracker, safety filter, D and timing.

Every stage that flies or certifies the controller reads the same :class:`ClosedLoop`: the
simulator (:func:`barrierplan.simulation.simulate.simulate` and its batch), the RotorPy plant,
the campaigns and the leg certifier. So the certificate of a leg and the filter that enforces
it see the same disturbance set D, the same input bounds and the same sampled-data margin,
and a new knob changes this module, not five signatures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from barrierplan._jax import jax
from barrierplan.barriers.quadrotor import BarrierParams
from barrierplan.errors import ScenarioError
from barrierplan.systems.disturbances import DisturbanceSet
from barrierplan.systems.protocol import System, check_system
from barrierplan.systems.quadrotor import QuadrotorParams

from .geometric import TrackerGains
from .plants import QuadrotorSystem
from .safety_filter import DEFAULT_LAMBDA_F, InputBounds

__all__ = ["ClosedLoop", "FilterSettings", "Timing"]


@dataclass(frozen=True)
class FilterSettings:
    r"""The CBF-QP's settings (Section IV).

    Attributes
    ----------
    lambda_f : float
        Weight of thrust against torque changes in the QP's objective (> 0); read by the
        plant's ``qp_weights`` (the double integrator weighs its forces alike).
    input_bounds : InputBounds or None
        Box on the plant's input (the quadrotor's (f_z N, τ N m), the double integrator's
        force N); None: the paper's unbounded input.
    margin : float
        δ >= 0 of :math:`\gamma_2 h_1 + \min_{d \in D}\mathcal{L}h_1 \ge \delta`, the
        sampled-data margin (0: the paper's QP).
    """

    lambda_f: float = DEFAULT_LAMBDA_F
    input_bounds: InputBounds | None = None
    margin: float = 0.0

    def __post_init__(self):
        for key, val, ok, bound in (("lambda_f", self.lambda_f, lambda v: v > 0, "> 0"),
                                    ("margin", self.margin, lambda v: v >= 0, ">= 0")):
            if isinstance(val, bool) or not (isinstance(val, int | float | np.floating)
                                             and math.isfinite(val) and ok(val)):
                raise ScenarioError(f"filter: {key} must be a finite number {bound}, got {val!r}")
        if self.input_bounds is not None and not isinstance(self.input_bounds, InputBounds):
            raise ScenarioError(
                f"filter: input_bounds must be an InputBounds, got {type(self.input_bounds).__name__}")
        object.__setattr__(self, "lambda_f", float(self.lambda_f))
        object.__setattr__(self, "margin", float(self.margin))


@dataclass(frozen=True)
class Timing:
    """The loop's clock.

    Attributes
    ----------
    dt : float
        Integration step, s (> 0).
    control_every : int
        Integration steps per control update (u is held in between).
    log_every : int
        Integration steps per logged sample; a multiple of ``control_every``.
    """

    dt: float = 1e-3
    control_every: int = 1
    log_every: int = 10

    def __post_init__(self):
        if not (isinstance(self.dt, int | float) and math.isfinite(self.dt) and self.dt > 0):
            raise ScenarioError(f"timing: dt must be a finite number > 0 s, got {self.dt!r}")
        for key in ("control_every", "log_every"):
            val = getattr(self, key)
            if not (isinstance(val, int | np.integer) and not isinstance(val, bool) and val >= 1):
                raise ScenarioError(f"timing: {key} must be a positive integer, got {val!r}")
        if self.log_every % self.control_every:
            raise ScenarioError(f"timing: log_every ({self.log_every}) must be a multiple of "
                                f"control_every ({self.control_every})")
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "control_every", int(self.control_every))
        object.__setattr__(self, "log_every", int(self.log_every))

    @property
    def control_period(self) -> float:
        """Seconds between control updates."""
        return self.dt * self.control_every

    def samples(self, duration: float) -> int:
        """Logged samples of a flight of ``duration`` s (t = 0, Δ, ..., Δ = dt log_every).

        Parameters
        ----------
        duration : float
            Flight time, s (finite, >= 0).

        Returns
        -------
        int
            The number of samples, >= 1.

        Raises
        ------
        barrierplan.errors.ScenarioError
            ``duration`` is negative or not finite.
        """
        if not (isinstance(duration, int | float) and math.isfinite(duration) and duration >= 0):
            raise ScenarioError(f"duration must be a finite number >= 0 s, got {duration!r}")
        return int(math.floor(duration / (self.dt * self.log_every) + 1e-9)) + 1


@dataclass(frozen=True)
class ClosedLoop:
    """Everything the closed loop of Theorem 1 is made of, but the supervisor and the wind.

    Attributes
    ----------
    plant : System
        The control-affine plant with its nominal tracker
        (:class:`~barrierplan.systems.protocol.System`): a
        :class:`~barrierplan.controllers.plants.QuadrotorSystem`, a
        :class:`~barrierplan.controllers.plants.DoubleIntegratorSystem` or one of
        user code. Given as :class:`QuadrotorParams` (eq. 12, Table I) together with
        ``tracker``, it becomes ``QuadrotorSystem(plant, tracker)``.
    barrier : BarrierParams
        Eqs. (13)–(14), Table I.
    tracker : TrackerGains or None
        Only with ``plant`` given as QuadrotorParams: the SE(3) tracker's gains. None
        afterwards (a System carries its tracker).
    filter : FilterSettings
        λ_f, the input box (of the plant's ``input_dim``) and the sampled-data margin δ.
    disturbance : DisturbanceSet
        D, what the robust barrier condition guards against (the design, not the wind).
    timing : Timing

    Raises
    ------
    barrierplan.errors.ScenarioError
        A part is of the wrong type, the plant is not a System, or the input box does not
        have the plant's ``input_dim`` entries.

    Examples
    --------
    >>> loop = ClosedLoop(QuadrotorParams.paper(), BarrierParams.paper(),
    ...                   TrackerGains(kx=10.0, kv=14.0, kR=4.0, kOmega=0.36),
    ...                   FilterSettings(margin=0.1), DisturbanceSet(30.0))
    >>> loop.timing.control_period, type(loop.plant).__name__
    (0.001, 'QuadrotorSystem')
    """

    plant: System
    barrier: BarrierParams
    tracker: TrackerGains | None
    filter: FilterSettings
    disturbance: DisturbanceSet
    timing: Timing = field(default_factory=Timing)

    def __post_init__(self):
        if isinstance(self.plant, QuadrotorParams):
            if not isinstance(self.tracker, TrackerGains):
                raise ScenarioError("closed loop: a plant given as QuadrotorParams needs tracker "
                                    f"TrackerGains, got {type(self.tracker).__name__}")
            object.__setattr__(self, "plant", QuadrotorSystem(self.plant, self.tracker))
            object.__setattr__(self, "tracker", None)
        elif self.tracker is not None:
            raise ScenarioError("closed loop: tracker must be None when plant is a System "
                                "(the System carries its tracker)")
        check_system(self.plant, "closed loop: plant")
        for name, cls in (("barrier", BarrierParams), ("filter", FilterSettings),
                          ("disturbance", DisturbanceSet), ("timing", Timing)):
            val = getattr(self, name)
            if not isinstance(val, cls):
                raise ScenarioError(
                    f"closed loop: {name} must be a {cls.__name__}, got {type(val).__name__}")
        bounds = self.filter.input_bounds
        if bounds is not None and np.shape(bounds.lower) != (self.plant.input_dim,):
            raise ScenarioError(f"closed loop: input_bounds has {np.size(bounds.lower)} entries, "
                                f"the plant has {self.plant.input_dim} inputs")

    def key(self) -> tuple:
        """A hashable value of every number in the loop (the compilation cache's key).

        Returns
        -------
        tuple
            The pytree structure (the plant's class included) and every leaf's values, λ_f,
            δ and the timing.
        """
        leaves, treedef = jax.tree_util.tree_flatten(
            (self.plant, self.barrier, self.filter.input_bounds, self.disturbance))
        values = tuple(tuple(np.ravel(np.asarray(v, dtype=np.float64)).tolist()) for v in leaves)
        return (treedef, values, self.filter.lambda_f, self.filter.margin, self.timing)
