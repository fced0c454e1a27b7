"""End to end: --json and --quiet, a scenario piped on stdin, a folder reused by another command."""

import json
import os
import shlex
import subprocess
import sys

import pytest

from cli_runner import EXAMPLES, ROOT, run_cli

BARRIERPLAN = f"{shlex.quote(sys.executable)} -m barrierplan"


def test_example_piped_into_run_from_stdin_quiet(tmp_path):
    out = tmp_path / "response"
    cmd = f"{BARRIERPLAN} example response | {BARRIERPLAN} run - --out {shlex.quote(str(out))} --quiet"
    r = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, cwd=ROOT,
                       timeout=1200, env=dict(os.environ, MPLBACKEND="Agg"))
    assert r.returncode == 0, r.stderr
    assert r.stdout == "REALIZABLE\n"
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == "response" and s["realizable"] and s["spec_holds_on_trace"]
    assert (out / "policy.json").exists() and (out / ".barrierplan").exists()


@pytest.fixture(scope="module")
def unrealizable(tmp_path_factory):
    out = tmp_path_factory.mktemp("unrealizable")
    r = run_cli("run", EXAMPLES / "unrealizable.toml", "--out", out, "--json")
    return out, r


def test_run_json_prints_the_summary(unrealizable):
    out, r = unrealizable
    assert r.returncode == 1, r.stderr
    assert json.loads(r.stdout) == json.loads((out / "summary.json").read_text())
    assert json.loads(r.stdout)["diagnosis"]["kind"] == "geometry"


def test_run_quiet_prints_only_the_answer(unrealizable):
    out, _ = unrealizable
    r = run_cli("run", EXAMPLES / "unrealizable.toml", "--out", out, "--quiet")
    assert r.returncode == 1 and r.stdout == "UNREALIZABLE\n" and r.stderr == ""


def test_json_and_quiet_exclude_each_other():
    r = run_cli("run", "--json", "--quiet")
    assert r.returncode == 2 and "not allowed with argument" in r.stderr


def test_fly_into_a_former_run_folder_leaves_no_stale_files(unrealizable, tmp_path):
    out, _ = unrealizable
    assert (out / "abstraction.json").exists() and (out / "figures" / "plan.png").exists()
    r = run_cli("fly", "--waypoints", "5,5,5;9,5,5", "--duration", "5", "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["command"] == "fly" and s == json.loads((out / "summary.json").read_text())
    assert not (out / "abstraction.json").exists() and not (out / "figures" / "plan.png").exists()
    assert (out / "figures" / "trajectory.png").exists()
    r = run_cli("fly", "--waypoints", "5,5,5;9,5,5", "--duration", "5", "--out", tmp_path / "q", "--quiet")
    assert r.returncode == 0 and r.stdout == "", r.stdout + r.stderr
    assert (tmp_path / "q" / "summary.json").exists()
