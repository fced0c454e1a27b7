"""The wheel in a fresh virtual environment, as a user meets it: first without any extra (each
missing extra announced, with its install hint, and a fallback that works), then with the
campaign and report extras (the fallbacks gone: Parquet, CMA-ES, the interactive report).

The commands run from a folder outside the checkout, with nothing of the checkout on the
path, so only what the wheel carries is used. pip takes the pinned versions of
requirements.lock (as constraints) from the machine's package index and its cache.
"""

from __future__ import annotations

import html
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from test_packaging import _tree

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "tests" / "campaign" / "data" / "small.toml"
CAMPAIGN_HINT = 'pip install "barrierplan[campaign]"'
REPORT_HINT = 'pip install "barrierplan[report]"'

pytestmark = pytest.mark.slow


def _sh(cmd, cwd, env, timeout=2400):
    """Run ``cmd`` (a shell line: pipes allowed) with bash -o pipefail; the CompletedProcess."""
    return subprocess.run(["bash", "-o", "pipefail", "-c", cmd], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


class Venv:
    """A fresh venv (no system site-packages) and the environment its commands run in."""

    def __init__(self, where: Path):
        self.dir = where / "venv"
        r = subprocess.run([sys.executable, "-m", "venv", str(self.dir)], capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        self.bin = self.dir / "bin"
        env = {k: v for k, v in os.environ.items()
               if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME", "PYTHONSTARTUP")}
        env["PATH"] = f"{self.bin}{os.pathsep}{env.get('PATH', '')}"
        env["MPLBACKEND"] = "Agg"
        env.setdefault("PIP_NO_INPUT", "1")
        self.env = env

    def pip_install(self, *what: str) -> None:
        cmd = [str(self.bin / "python"), "-m", "pip", "install", "-q", "--no-compile", "-c", str(ROOT / "requirements.lock"),
               *what]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=self.env)
        assert r.returncode == 0, r.stdout + r.stderr

    def run(self, cmd: str, cwd: Path):
        return _sh(cmd, cwd, self.env)


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("install")
    tree = _tree(tmp)
    dist = tmp / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                        str(tree), "-w", str(dist)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("barrierplan-*.whl")
    shutil.rmtree(tree)  # nothing of the sources is left to import from
    v = Venv(tmp)
    v.pip_install(str(wheel))
    v.wheel = wheel
    v.work = tmp / "work"
    v.work.mkdir()
    shutil.copy(SMALL, v.work / "small.toml")
    return v


def _lines(text: str, prefix: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.startswith(prefix)]


def test_without_extras_every_command_works_and_names_what_is_missing(venv):
    w = venv.work
    r = venv.run("python -c 'import barrierplan, sys; print(barrierplan.__file__)'", w)
    assert r.returncode == 0 and str(venv.dir) in r.stdout, r.stdout + r.stderr
    r = venv.run("python -c 'import plotly'", w)
    assert r.returncode != 0, "the bare install must not have plotly"

    r = venv.run("barrierplan ltl translate 'GF t1 & G !obstacle' --format json", w)
    assert r.returncode == 0 and json.loads(r.stdout), r.stderr

    # an example from the wheel, piped in: the unrealizable one answers before any flight
    r = venv.run("barrierplan example unrealizable | barrierplan run - --out unreal", w)
    assert r.returncode == 1, r.stdout + r.stderr
    assert r.stdout.splitlines()[0] == "UNREALIZABLE" and "geometry" in r.stdout
    assert REPORT_HINT in r.stderr and "plotly is not installed" in r.stderr
    assert (w / "unreal" / "report.html").exists()

    # a short flight of a small scenario: planned, flown, checked, reported
    r = venv.run("barrierplan run small.toml --duration 6 --out small", w)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.splitlines()[0] == "REALIZABLE"
    warnings = _lines(r.stderr, "barrierplan: warning:")
    assert warnings == [f"barrierplan: warning: plotly is not installed: report.html shows the static "
                        f"figures only, without the interactive view ({REPORT_HINT} for it)"], r.stderr
    stages = _lines(r.stderr, "barrierplan: [")
    assert any("planning" in s for s in stages) and any("flying 6 s" in s for s in stages), r.stderr
    page = (w / "small" / "report.html").read_text(encoding="utf-8")
    assert "id=bp-static-note" in page and html.escape(REPORT_HINT) in page  # how to get the interactive one
    s = json.loads((w / "small" / "summary.json").read_text())
    assert s["realizable"] and s["min_h0"] >= 0 and s["obstacle_samples"] == 0

    # a campaign without Dask, pyarrow and cma: refused for Dask before planning ...
    r = venv.run("barrierplan campaign small.toml --runs 2 --executor dask --out dask", w)
    assert r.returncode == 2 and CAMPAIGN_HINT in r.stderr and "dask" in r.stderr, r.stderr
    assert not _lines(r.stderr, "barrierplan: [") and not (w / "dask").exists()
    # ... its fallbacks announced before planning (this mission is refused right after) ...
    (w / "bad.toml").write_text((w / "small.toml").read_text().replace("GF t2", "GF t9"))
    r = venv.run("barrierplan campaign bad.toml --runs 2 --wind both --out bad", w)
    assert r.returncode == 2 and "'t9'" in r.stderr.splitlines()[-1], r.stderr
    assert [ln.split(":")[2].strip() for ln in _lines(r.stderr, "barrierplan: warning:")] == [
        "pyarrow is not installed", "cma is not installed", "plotly is not installed"], r.stderr
    # ... and local with the announced fallbacks: .npz runs, random-search falsification
    r = venv.run("barrierplan campaign small.toml --runs 2 --chunk 2 --duration 4 --workers 1 "
                 "--falsify 2 --falsify-horizon 2 --checks safety --no-progress --out camp", w)
    assert r.returncode == 0, r.stdout + r.stderr
    warnings = "\n".join(_lines(r.stderr, "barrierplan: warning:"))
    assert "pyarrow is not installed" in warnings and "cma is not installed" in warnings
    assert "plotly is not installed" in warnings
    assert warnings.count(CAMPAIGN_HINT) == 2 and REPORT_HINT in warnings
    assert (w / "camp" / "runs.npz").is_dir() and not (w / "camp" / "runs.parquet").exists()
    c = json.loads((w / "camp" / "campaign.json").read_text())
    assert c["runs"] == 2 and c["falsification"]["method"].startswith("random search"), c["falsification"]
    assert "2/2 runs of 4 s" in r.stdout


def test_with_the_extras_the_fallbacks_are_gone(venv):
    # after the bare install's test (same venv): add the extras
    venv.pip_install(f"{venv.wheel}[campaign,report]")
    w = venv.work
    # the extras are looked for before planning: a mission naming an undefined proposition
    # is refused right after that look, so the warnings' absence costs no flight
    r = venv.run("barrierplan campaign bad.toml --runs 2 --wind both --out bad", w)
    assert r.returncode == 2 and "'t9'" in r.stderr, r.stderr
    assert "warning" not in r.stderr and "barrierplan[" not in r.stderr, r.stderr
    # Parquet runs and an interactive report (random winds: no falsification to wait for)
    r = venv.run("barrierplan campaign small.toml --runs 2 --chunk 2 --duration 4 --workers 1 "
                 "--wind random --checks safety --no-progress --out camp-extras", w)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "is not installed" not in r.stderr and "barrierplan[" not in r.stderr, r.stderr
    out = w / "camp-extras"
    assert (out / "runs.parquet").is_dir() and not (out / "runs.npz").exists()
    assert "Plotly" in (out / "report.html").read_text(encoding="utf-8")
    r = venv.run("barrierplan example unrealizable | barrierplan run - --out unreal-extras", w)
    assert r.returncode == 1 and "warning" not in r.stderr, r.stderr
    page = (w / "unreal-extras" / "report.html").read_text(encoding="utf-8")
    assert "id=bp-static-note" not in page and "Plotly" in page
