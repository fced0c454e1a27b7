"""Run the barrierplan CLI and the shared flight checker as separate processes (for end-to-end tests)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKER = ROOT.parent / "shared" / "checks" / "check_flight.py"
EXAMPLES = ROOT / "examples"


def run_cli(*args, timeout=1200):
    """``python -m barrierplan ARGS`` from the checkout's root; the CompletedProcess."""
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "barrierplan", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)


def check_flight(folder, *flags):
    """The shared checker on an output folder (skips the test when shared/ is not beside the checkout)."""
    if not CHECKER.exists():
        pytest.skip("shared/checks/check_flight.py is not beside the checkout")
    return subprocess.run([sys.executable, str(CHECKER), str(folder), *flags], capture_output=True, text=True)
