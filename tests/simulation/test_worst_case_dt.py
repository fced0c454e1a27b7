"""The integration error of the barrier guarantee under the worst-case wind, as a function of dt.

The guarantee h0 >= 0 holds in continuous time; the sampled loop holds u and the adversary's
d for one step, so h0 can dip below zero by an amount that shrinks with dt. This measures it.
"""

import numpy as np
import pytest

from barrierplan.barriers.quadrotor import BarrierParams
from barrierplan.controllers.closed_loop import ClosedLoop, FilterSettings, Timing
from barrierplan.controllers.geometric import TrackerGains
from barrierplan.simulation.simulate import ScheduleSupervisor, simulate
from barrierplan.systems.disturbances import DisturbanceSet, WindModel, WorstCase
from barrierplan.systems.quadrotor import QuadrotorParams, make_state

Q, B, G = QuadrotorParams.paper(), BarrierParams.paper(), TrackerGains.default()


def _loop(dt, margin=0.0):
    """The paper's loop at integration step dt, logging every step."""
    return ClosedLoop(Q, B, G, FilterSettings(margin=margin), DisturbanceSet(30.0),
                      Timing(dt=dt, control_every=1, log_every=1))


def min_h0_under_worst_case(dt, duration=12.0):
    """Return min h0 of a leg flown against the worst-case 30 N adversary, logging every step."""
    sup = ScheduleSupervisor.from_waypoints([(0, 0, 5), (6, 2, 6)], max_speed=1.0, max_acceleration=0.5)
    wind = WindModel(profiles=(WorstCase(amplitude=30.0),), bound=30.0)
    x0 = make_state((0.8, -0.5, 5.3), velocity=(0.5, 0.3, 0.0))
    tr = simulate(_loop(dt), sup, wind, x0, duration)
    return float(tr.h0.min()), float(np.mean(tr.filter_status == 1))


@pytest.mark.slow
def test_worst_case_error_shrinks_with_dt(capsys):
    rows = [(dt, *min_h0_under_worst_case(dt)) for dt in (4e-3, 2e-3, 1e-3, 5e-4)]
    with capsys.disabled():
        print("\n  dt [ms]   min h0        filter active")
        for dt, m, act in rows:
            print(f"  {dt * 1e3:6.1f}   {m: .3e}   {act:.2f}")
    mins = [m for _, m, _ in rows]
    # small, and shrinking with dt (first order: the input is held for one step)
    assert all(m > -0.05 for m in mins)
    errs = [max(0.0, -m) for m in mins]
    assert errs[-1] <= errs[0]
    assert mins[2] > -1e-3  # dt = 1 ms: within the 1e-3 the flight check allows


@pytest.mark.slow
def test_the_sampled_data_margin_closes_the_gap():
    """δ in γ2 h1 + min_d ℒh1 >= δ: the worst-case dip at dt = 2 ms (zero-order hold) goes, and the
    margin a scenario defaults to (100/s times the control period) is enough at 1 ms too."""
    from barrierplan.scenario import SAMPLED_DATA_MARGIN_RATE

    sup = ScheduleSupervisor.from_waypoints([(0, 0, 5), (6, 2, 6)], max_speed=1.0, max_acceleration=0.5)
    wind = WindModel(profiles=(WorstCase(amplitude=30.0),), bound=30.0)
    x0 = make_state((0.8, -0.5, 5.3), velocity=(0.5, 0.3, 0.0))
    for dt in (2e-3, 1e-3):
        run = [simulate(_loop(dt, m), sup, wind, x0, 12.0)
               for m in (0.0, SAMPLED_DATA_MARGIN_RATE * dt)]
        assert run[0].h0.min() < 0.0 < run[1].h0.min()  # the dip is real, and closed
        assert run[1].h1.min() > 0.0
        # the margin costs little: the tube is still used (h0 stays small), not abandoned
        assert run[1].h0.min() < 0.1
    with pytest.raises(Exception, match="margin must be a finite number >= 0"):
        _loop(1e-3, -1.0)
