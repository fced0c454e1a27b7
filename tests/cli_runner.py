"""Run the barrierplan CLI and the project's flight checker as separate processes (for end-to-end tests)."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The independent re-check of an output folder (imports nothing from barrierplan).
CHECKER = ROOT / "tests" / "flight_check.py"
EXAMPLES = ROOT / "examples"


def run_cli(*args, timeout=1200):
    """``python -m barrierplan ARGS`` from the checkout's root; the CompletedProcess."""
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "barrierplan", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)


def check_flight(folder, *flags):
    """``tests/flight_check.py FOLDER FLAGS`` in its own process; the CompletedProcess (exit 0: no problem)."""
    return subprocess.run([sys.executable, str(CHECKER), str(folder), *map(str, flags)],
                          capture_output=True, text=True)
