"""A small campaign flight shared by the campaign tests (one compiled batch shape for all)."""

from __future__ import annotations

import numpy as np

from barrierplan.barriers.quadrotor import BarrierParams
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings, Timing
from barrierplan.controllers.geometric import TrackerGains
from barrierplan.scenario import RegionConfig
from barrierplan.simulation.campaign import CampaignSetup, DrawPlan, RegionTable
from barrierplan.simulation.simulate import ScheduleSupervisor
from barrierplan.systems.disturbances import DisturbanceSet
from barrierplan.systems.quadrotor import QuadrotorParams

#: Every test flies chunks of this size and this flight, so JAX compiles the batch once.
CHUNK = 4
DURATION = 1.0
REGIONS = (
    RegionConfig(name="o1", kind="box", labels=("obstacle",), lower=(6.4, 4.0, 0.0), upper=(9.0, 6.0, 15.0)),
    RegionConfig(name="t1", kind="box", labels=("t1",), lower=(4.0, 4.0, 4.0), upper=(5.2, 6.0, 6.0)),
    RegionConfig(name="t2", kind="polytope", labels=("t2", "zone"),
               A=((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0),
                  (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)),
               b=(6.0, -5.3, 6.0, -4.0, 6.0, -4.0)),
)


def flight(duration: float = DURATION) -> CampaignSetup:
    sup = ScheduleSupervisor.from_waypoints([(5.0, 5.0, 5.0), (9.0, 5.0, 5.0)], max_speed=2.5,
                                            max_acceleration=1.0)
    loop = ClosedLoop(QuadrotorParams.paper(), BarrierParams.paper(),
                      TrackerGains(kx=4.0, kv=4.0, kR=0.3, kOmega=0.05), FilterSettings(),
                      DisturbanceSet(30.0), Timing(dt=1e-3, control_every=1, log_every=10))
    return CampaignSetup(supervisor=sup, loop=loop, duration=duration,
                  regions=RegionTable.from_regions(REGIONS), obstacles=(True, False, False))


def spec(runs: int = 2 * CHUNK + 1, seed: int = 7, wind: str = "both") -> DrawPlan:
    return DrawPlan(runs=runs, seed=seed, wind=wind, chunk=CHUNK)


def assert_same_columns(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.shape == y.shape, k
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), k
        else:
            assert np.array_equal(x, y), k
