r"""Fly the hybrid controller on RotorPy's ``Multirotor``: a simulator we did not write.

RotorPy (Folk et al., 2023; ``pip install "barrierplan[rotorpy]"``, an optional extra) integrates a
rigid body with quaternion attitude, first-order motor dynamics and optional aerodynamic drag
with ``scipy.integrate.solve_ivp`` (RK45) per control period. Here the *same* controller as in
:mod:`barrierplan.simulation.simulate` (supervisor → SE(3) tracker → h1 Lie derivatives →
CBF-QP, one jitted call per control update) commands collective thrust and body moments
(RotorPy's ``cmd_ctbm`` abstraction), and the wind is applied as an external world-frame force
(RotorPy's own wind enters only through airspeed drag, so the plant is subclassed to add
:math:`d/m` to the acceleration).

Parameter mapping (Table I: m = 5 kg, J = diag(0.01, 0.01, 0.01) kg m², g = 9.81 m/s²):
mass and inertia exactly; an X quadrotor with 0.3 m arms, thrust coefficient
2.5e-5 N/(rad/s)², yaw-moment coefficient 0.016 m times that, and a rotor speed limit that
gives 3× hover thrust in all (about 36.8 N per rotor). See :data:`MODEL_DIFFERENCES` for what
still differs from eq. (12).
"""

from __future__ import annotations

import math
import time

import numpy as np

from barrierplan._jax import jax
from barrierplan.errors import Error
from barrierplan.simulation import simulate as _sim
from barrierplan.simulation.trace import FIELDS, Trace

#: Differences between RotorPy's Multirotor and eq. (12), and which assumption each touches.
MODEL_DIFFERENCES = {
    "rotor_dynamics": (
        "RotorPy's rotor speeds follow the command with a first-order lag (tau_m, default "
        "5 ms) and thrust is k_eta * omega^2 per rotor; eq. (12) and the barrier's Lie "
        "derivatives assume u = (f_z, tau) acts instantly, so the QP's constraint holds only "
        "up to the lag (Section IV's robust margin gamma2 h1 absorbs it or not)"),
    "motor_limits": (
        "rotor speeds are clipped to [0, omega_max] (no negative thrust per rotor, at most 3x "
        "hover in all); the paper's barrier conditions assume unbounded inputs, so a large QP "
        "correction can be saturated"),
    "allocation": (
        "thrust and moments are allocated to four rotors (X layout, 0.3 m arms); the yaw moment "
        "comes from rotor drag torque (k_m / k_eta = 0.016 m), which is small, so large yaw "
        "torques saturate first"),
    "attitude": (
        "RotorPy integrates a unit quaternion (renormalized each step); eq. (12) uses "
        "Z-Y-X Euler angles; the controller sees Euler angles converted from the quaternion"),
    "integrator": (
        "solve_ivp RK45 (adaptive) per control period vs classical RK4 at fixed dt; the wind "
        "force is held over each control period (our loop evaluates its time profile at the "
        "RK4 stage times)"),
    "drag": (
        "aero=False (default) turns RotorPy's parasitic and rotor drag off, as in eq. (12); "
        "aero=True adds them (Hummingbird coefficients scaled by (m / 0.5 kg)^(2/3)), an "
        "unmodelled disturbance outside D"),
}


def _require_rotorpy():
    try:
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        raise Error('the RotorPy plant needs rotorpy: pip install "barrierplan[rotorpy]"') from None
    return Multirotor


def rotorpy_params(quad, *, arm_length: float = 0.3, thrust_coefficient: float = 2.5e-5,
                   moment_ratio: float = 0.016, thrust_to_weight: float = 3.0,
                   motor_time_constant: float = 0.005, aero: bool = False) -> dict:
    """RotorPy ``quad_params`` for the quadrotor ``quad`` (mass, inertia of Table I).

    Parameters
    ----------
    quad : QuadrotorParams or QuadrotorSystem
        The airframe (a loop's ``plant`` works as it is).
    arm_length : float
        m.
    thrust_coefficient : float
        N s^2 (per rotor, thrust = k ω²).
    moment_ratio : float
        m, drag torque per N of thrust.
    thrust_to_weight : float
        All rotors at full speed against the weight.
    motor_time_constant : float
        s.
    aero : bool
        Whether RotorPy's drag is on.

    Returns
    -------
    dict
    """
    quad = getattr(quad, "params", quad)
    m = float(quad.mass)
    J = np.broadcast_to(np.asarray(quad.inertia, float), (3,))
    weight = m * float(quad.gravity)
    omega_max = math.sqrt(thrust_to_weight * weight / 4.0 / thrust_coefficient)
    s = 1.0 / math.sqrt(2.0)
    scale = (m / 0.5) ** (2.0 / 3.0) if aero else 0.0
    return {
        "mass": m, "Ixx": float(J[0]), "Iyy": float(J[1]), "Izz": float(J[2]),
        "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
        "num_rotors": 4, "rotor_radius": 0.2,
        "rotor_pos": {"r1": arm_length * np.array([s, s, 0.0]), "r2": arm_length * np.array([s, -s, 0.0]),
                      "r3": arm_length * np.array([-s, -s, 0.0]), "r4": arm_length * np.array([-s, s, 0.0])},
        "rotor_directions": np.array([1, -1, 1, -1]), "rI": np.zeros(3),
        "c_Dx": 0.5e-2 * scale, "c_Dy": 0.5e-2 * scale, "c_Dz": 1e-2 * scale,
        "k_eta": thrust_coefficient, "k_m": moment_ratio * thrust_coefficient,
        "k_d": 1.19e-4 * scale, "k_z": 2.32e-4 * scale, "k_h": 3.39e-3 * scale, "k_flap": 0.0,
        "tau_m": float(motor_time_constant), "rotor_speed_min": 0.0, "rotor_speed_max": omega_max,
        "motor_noise_std": 0.0,
    }


def _forced_plant(Multirotor):
    class ForcedMultirotor(Multirotor):
        """RotorPy's Multirotor with an external world-frame force added to the acceleration."""

        external_force = np.zeros(3)

        def _s_dot_fn(self, t, s, cmd_rotor_speeds):
            s_dot = super()._s_dot_fn(t, s, cmd_rotor_speeds)
            s_dot[3:6] += self.external_force / self.mass
            return s_dot

    return ForcedMultirotor


def _euler_of(q) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    yaw, pitch, roll = Rotation.from_quat(q).as_euler("ZYX")  # R = Rz(psi) Ry(theta) Rx(phi)
    return np.array([roll, pitch, yaw])


def _quat_of(euler) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    roll, pitch, yaw = euler
    return Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()  # [i, j, k, w]


def _control_fn(loop, supervisor, wind):
    """The loop's control update (simulate._control) jitted with everything but (t, x, carry) closed over."""

    def control(t, x, carry):
        carry, leg, mode = supervisor.step(carry, t, x)
        u, lgd, record = _sim._control(t, x, leg, mode, loop, True)
        record["disturbance"] = wind.force(t, lgd)  # held over the control period on RotorPy
        return carry, u, record

    return jax.jit(control)


def fly_rotorpy(loop, supervisor, wind, x0, duration: float, *,
                motor_time_constant: float = 0.005, aero: bool = False,
                progress=None) -> tuple[Trace, dict]:
    r"""Fly ``supervisor`` on RotorPy and log a :class:`Trace` like :func:`~barrierplan.simulation.simulate.simulate`.

    The controller runs every ``control_every * dt`` s on the state RotorPy reports (Euler
    angles from its quaternion); RotorPy integrates each control period with its motors
    starting at the speeds it had. Rotor speeds start at hover.

    Parameters
    ----------
    loop : ClosedLoop
        As for :func:`~barrierplan.simulation.simulate.simulate`; its plant must be a
        :class:`~barrierplan.controllers.plants.QuadrotorSystem`.
    supervisor : AbstractSupervisor
        Gives the leg per control update.
    wind : WindModel
        The applied wind, N.
    x0 : array_like, shape (12,)
        Initial state :math:`(r, v, \xi, \omega)`: m, m/s, rad, rad/s.
    duration : float
        Flight time, s.
    motor_time_constant : float, optional
        First-order motor lag of RotorPy's rotors, s (default 0.005).
    aero : bool, optional
        True adds RotorPy's parasitic and rotor drag (default False, as in eq. (12)).
    progress : callable, optional
        Called as ``progress(t, duration)`` (both s) at logged samples.

    Returns
    -------
    trace : Trace
        The logged flight.
    info : dict
        RotorPy's version and parameters, the wall time and the seconds per control step.

    Raises
    ------
    barrierplan.errors.Error
        RotorPy is not installed, or the loop's plant is not a quadrotor.
    """
    Multirotor = _require_rotorpy()
    import rotorpy

    from barrierplan.controllers.plants import QuadrotorSystem

    if not isinstance(loop.plant, QuadrotorSystem):
        raise Error(f"RotorPy flies a multirotor: the loop's plant must be a QuadrotorSystem, "
                    f"got {type(loop.plant).__name__}")
    quad = loop.plant.params
    dt, control_every, log_every = loop.timing.dt, loop.timing.control_every, loop.timing.log_every
    params = rotorpy_params(quad, motor_time_constant=motor_time_constant, aero=aero)
    x0 = np.asarray(x0, float)
    hover_speed = math.sqrt(float(quad.mass) * float(quad.gravity) / 4.0 / params["k_eta"])
    state = {"x": x0[0:3].copy(), "v": x0[3:6].copy(), "q": _quat_of(x0[6:9]), "w": x0[9:12].copy(),
             "wind": np.zeros(3), "rotor_speeds": np.full(4, hover_speed)}
    plant = _forced_plant(Multirotor)(params, initial_state=state, control_abstraction="cmd_ctbm",
                                      aero=aero, enable_ground=False)
    ctrl = _control_fn(loop, supervisor, wind)
    period = dt * control_every
    n_updates = int(math.floor(duration / period + 1e-9)) + 1
    per_log = max(1, log_every // control_every)
    carry = supervisor.init()
    logs = {k: [] for k in FIELDS}
    t_wall = time.perf_counter()
    for i in range(n_updates):
        t = i * period
        x = np.concatenate([state["x"], state["v"], _euler_of(state["q"]), state["w"]])
        if not np.isfinite(x).all():
            raise Error(f"RotorPy flight: the state became non-finite at t = {t:.3f} s")
        carry, u, record = ctrl(t, x, carry)
        rec = jax.device_get((u, record))
        u, record = rec
        if i % per_log == 0:
            for k in FIELDS:
                logs[k].append(np.asarray(record[k]))
            if progress:
                progress(t, duration)
        if i == n_updates - 1:
            break
        u = np.asarray(u)
        plant.external_force = np.asarray(record["disturbance"], float)
        state = plant.step(state, {"cmd_thrust": float(u[0]), "cmd_moment": u[1:4].astype(float)}, period)
    wall = time.perf_counter() - t_wall
    trace = Trace(**{k: np.stack(v) for k, v in logs.items()})
    info = {"version": getattr(rotorpy, "__version__", "3.0.0"),
            "control_abstraction": "cmd_ctbm", "aero": aero,
            "motor_time_constant_s": motor_time_constant,
            "rotor_speed_max_rad_s": params["rotor_speed_max"],
            "thrust_coefficient": params["k_eta"], "arm_length_m": 0.3,
            "wall_s": wall, "s_per_control_step": wall / max(n_updates, 1)}
    return trace, info
