"""README's user-defined System: the code block runs as written, and its flight passes the checker."""

import os
import re
import subprocess
import sys

import pytest

from cli_runner import ROOT, check_flight

pytestmark = pytest.mark.slow


def _system_example() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    found = [b for b in blocks if "bp.SystemBase" in b]
    assert len(found) == 1, "README must hold one user-defined System example"
    return found[0]


def test_the_readme_system_example_is_short():
    assert len(_system_example().splitlines()) <= 40


def test_the_readme_system_example_flies_and_passes_the_flight_checker(tmp_path):
    # run where the block says: examples/ beside it, out/drag written there
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    script = tmp_path / "example.py"
    script.write_text(_system_example())
    # the checkout's code, also from another folder (a relative PYTHONPATH would not reach it)
    path = os.pathsep.join(p for p in (str(ROOT / "src"), os.environ.get("PYTHONPATH", "")) if p)
    env = dict(os.environ, PYTHONPATH=path, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=1500, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith("min h0 = ")
    out = tmp_path / "out" / "drag"
    checked = check_flight(out)
    assert checked.returncode == 0, checked.stdout
    import json

    import numpy as np

    s = json.loads((out / "summary.json").read_text())
    tr = np.load(out / "trace.npz")
    assert tr["u"].shape[1] == 3 and s["obstacle_samples"] == 0 and s["min_h0"] >= -1e-3
    assert (out / "figures" / "inputs.png").is_file()
