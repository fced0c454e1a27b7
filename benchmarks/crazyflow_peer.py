"""The crazyflow 0.4.0 peer: its bare simulator step (no barrier, no QP), timed in its own venv.

Run by :func:`crazyflow_step_times` as a child process with the crazyflow venv's Python, so
that crazyflow's jax (and its float32 default) never meets barrierplan's. The child prints
one JSON line per world count: CPU and wall seconds per ``sim.step`` (a ``lax.scan`` of
steps, compiled first), drone-steps per CPU-second and per wall second.

Create the venv with ``make peers`` (or ``python3 -m venv <checkout>/.peers/crazyflow &&
<checkout>/.peers/crazyflow/bin/pip install crazyflow==0.4.0``); ``CRAZYFLOW_PYTHON`` overrides
where its Python is.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import tempfile

#: Default location of the crazyflow venv's interpreter (``make peers`` creates it).
DEFAULT_PYTHON = str(pathlib.Path(__file__).resolve().parent.parent / ".peers" / "crazyflow" / "bin" / "python")

#: Simulated steps per timed call; the child takes the median of REPEATS calls.
STEPS, REPEATS = 2000, 5


def crazyflow_python() -> str:
    """Path of the crazyflow venv's Python (``CRAZYFLOW_PYTHON`` or :data:`DEFAULT_PYTHON`)."""
    return os.environ.get("CRAZYFLOW_PYTHON", DEFAULT_PYTHON)


def crazyflow_step_times(worlds=(1, 1000), steps: int = STEPS, timeout: float = 900.0):
    """Time crazyflow's ``sim.step`` for each world count in a child process.

    Parameters
    ----------
    worlds : sequence of int
        World counts (one drone each) to time.
    steps : int
        Simulated steps per timed call (each call is one jitted ``lax.scan``).
    timeout : float
        Seconds to wait for the child.

    Returns
    -------
    tuple of (dict or None, str)
        ``({n_worlds: row}, "")`` with each row's ``cpu_s``/``wall_s`` per call, ``steps``,
        ``worlds``, ``us_per_step_cpu``, ``drone_steps_per_cpu_s`` (and ``..._wall``) and
        the child's ``jax``/``dtype``/``config``; or ``(None, reason)`` when crazyflow's venv is
        absent or the child failed.
    """
    py = crazyflow_python()
    if not os.path.exists(py):
        return None, (f"crazyflow's venv not found ({py}); create it with `make peers` "
                      "(python3 -m venv <checkout>/.peers/crazyflow && "
                      "<checkout>/.peers/crazyflow/bin/pip install crazyflow==0.4.0)")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "XLA_", "PYTHONPATH"))}
    cmd = [py, os.path.abspath(__file__), "--child", str(steps)] + [str(w) for w in worlds]
    try:
        # in a scratch directory: MuJoCo writes MUJOCO_LOG.TXT into the working directory
        with tempfile.TemporaryDirectory(prefix="crazyflow_peer_") as cwd:
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout,
                                  check=False, cwd=cwd)
    except subprocess.TimeoutExpired:
        return None, f"crazyflow child timed out after {timeout:.0f} s"
    if proc.returncode != 0:
        return None, f"crazyflow child exited {proc.returncode}: {proc.stderr.strip()[-400:]}"
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    return {r["worlds"]: r for r in rows}, ""


def _child(steps: int, worlds: list[int]) -> int:
    """Child process: one JSON line per world count (see :func:`crazyflow_step_times`)."""
    import time

    import jax
    import numpy as np
    from crazyflow.sim import Sim

    for n in worlds:
        # crazyflow's defaults (first-principles dynamics, attitude control, Euler
        # integration), stepped at 1 kHz like barrierplan's loop
        sim = Sim(n_worlds=n, n_drones=1, freq=1000, device="cpu")
        sim.reset()
        sim.step(steps)  # compile
        jax.block_until_ready(sim.data)
        walls, cpus = [], []
        for _ in range(REPEATS):
            w0, c0 = time.perf_counter(), time.process_time()
            sim.step(steps)
            jax.block_until_ready(sim.data)
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
        wall, cpu = float(np.median(walls)), float(np.median(cpus))
        dtype = str(sim.data.states.pos.dtype)
        print(json.dumps(dict(
            worlds=n, steps=steps, wall_s=wall, cpu_s=cpu,
            us_per_step_cpu=cpu / steps * 1e6, us_per_step_wall=wall / steps * 1e6,
            drone_steps_per_cpu_s=n * steps / cpu, drone_steps_per_wall_s=n * steps / wall,
            jax=jax.__version__, dtype=dtype,
            config=f"{sim.dynamics}, {sim.control}, {sim.integrator}, {sim.freq} Hz")), flush=True)
    return 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "--child":
        sys.exit(_child(int(sys.argv[2]), [int(a) for a in sys.argv[3:]]))
    out, why = crazyflow_step_times()
    print(json.dumps(out) if out is not None else why)
