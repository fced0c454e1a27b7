"""The RotorPy peer shared by the benchmarks: Multirotor + SE3Control stepped at 1 kHz."""

import time

import numpy as np


def rotorpy_step_times(n_steps: int) -> tuple[float, float] | None:
    """(wall, CPU) seconds per closed-loop step of RotorPy 3.0, or None (with a message) if absent."""
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.hummingbird_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError as exc:
        print(f"RotorPy not installed ({exc}); `.venv/bin/pip install rotorpy==3.0.0` to compare")
        return None
    vehicle = Multirotor(quad_params)
    controller = SE3Control(quad_params)
    state = dict(vehicle.initial_state)
    flat = {"x": np.array([0.5, 0.0, 0.2]), "x_dot": np.zeros(3), "x_ddot": np.zeros(3),
            "x_dddot": np.zeros(3), "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0,
            "yaw_ddot": 0.0}
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n_steps):
        control = controller.update(k * 1e-3, state, flat)
        state = vehicle.step(state, control, 1e-3)
    return (time.perf_counter() - t0) / n_steps, (time.process_time() - c0) / n_steps


def rotorpy_seconds_per_step(n_steps: int) -> float | None:
    """Wall seconds per closed-loop step of RotorPy 3.0, or None (with a message) if absent."""
    out = rotorpy_step_times(n_steps)
    return None if out is None else out[0]
