"""The same controller on RotorPy's Multirotor (a simulator we did not write) vs our 12-D loop."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from campaign_helpers import flight

from barrierplan.errors import Error
from barrierplan.simulation import rotorpy_plant
from barrierplan.simulation.simulate import simulate
from barrierplan.systems.disturbances import ConstantWind, WindModel


def test_missing_rotorpy_gives_the_install_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "rotorpy.vehicles.multirotor", None)
    with pytest.raises(Error, match=r'pip install "barrierplan\[rotorpy\]"'):
        rotorpy_plant._require_rotorpy()


def test_parameters_map_table_one():
    fl = flight()
    p = rotorpy_plant.rotorpy_params(fl.loop.plant)
    assert p["mass"] == 5.0 and (p["Ixx"], p["Iyy"], p["Izz"]) == (0.01, 0.01, 0.01)
    max_thrust = 4 * p["k_eta"] * p["rotor_speed_max"] ** 2
    assert max_thrust == pytest.approx(3 * 5.0 * 9.81)
    assert p["c_Dx"] == p["k_d"] == 0.0  # drag off: eq. (12) has none


@pytest.mark.slow
def test_rotorpy_flight_follows_our_model_closely():
    pytest.importorskip("rotorpy")
    fl = flight(duration=1.0)
    wind = WindModel(profiles=(ConstantWind(direction=(0.0, 1.0, 0.0), amplitude=10.0),), bound=30.0)
    x0 = np.zeros(12)
    x0[:3] = (5.0, 5.0, 5.0)
    ours = simulate(fl.loop, fl.supervisor, wind, x0, 1.0)
    theirs, info = rotorpy_plant.fly_rotorpy(fl.loop, fl.supervisor, wind, x0, 1.0)
    assert info["version"].startswith("3.")
    np.testing.assert_array_equal(theirs.t, ours.t)
    # Same controller, different integrator, motor lag and attitude parametrization: the
    # trajectories agree to centimetres over 1 s, and both keep the barrier.
    assert np.abs(theirs.position - ours.position).max() < 0.02
    assert np.abs(theirs.euler - ours.euler).max() < 0.1 * np.abs(ours.euler).max()
    assert theirs.h0.min() > 0 and ours.h0.min() > 0
    # The wind pushed both in +y (the external force really reaches RotorPy's plant).
    assert theirs.disturbance[:, 1].max() == 10.0
