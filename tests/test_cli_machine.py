"""End to end: --json and --quiet, a scenario piped on stdin, a folder reused by another command."""

import io
import json
import os
import re
import shlex
import signal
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


STAGE = re.compile(r"^barrierplan: \[ *\d+\.\d s\] ")


def _stages(text: str) -> list[str]:
    return [STAGE.sub("", ln) for ln in text.splitlines() if STAGE.match(ln)]


def test_fly_says_its_stages_on_stderr_and_json_stays_pure(tmp_path):
    r = run_cli("fly", "--waypoints", "5,5,5;9,5,5", "--duration", "5", "--out", tmp_path / "f")
    assert r.returncode == 0, r.stderr
    assert _stages(r.stderr) == [
        "flying 2 waypoints for 5 s (compiling the loop first), then checking the flight",
        "writing the outputs and the report"], r.stderr
    assert not _stages(r.stdout) and r.stdout.startswith("flew 5.0 s")
    elapsed = [float(STAGE.match(ln).group(0).split("[")[1].split("s]")[0])
               for ln in r.stderr.splitlines() if STAGE.match(ln)]
    assert elapsed == sorted(elapsed) and elapsed[-1] > elapsed[0]  # the flight took time
    r = run_cli("fly", "--waypoints", "5,5,5;9,5,5", "--duration", "5", "--out", tmp_path / "j", "--json",
                "--no-barrier")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["use_barrier"] is False  # stdout is the JSON alone
    assert not _stages(r.stderr), r.stderr


@pytest.mark.slow
def test_campaign_says_its_stages_on_stderr(tmp_path):
    small = ROOT / "tests" / "campaign" / "data" / "small.toml"
    r = run_cli("campaign", small, "--runs", "2", "--chunk", "2", "--duration", "3", "--wind", "random",
                "--checks", "safety", "--workers", "1", "--out", tmp_path / "c")
    assert r.returncode == 0, r.stderr
    stages = _stages(r.stderr)
    assert stages[0] == "planning: deciding, sampling, certifying legs, synthesizing", r.stderr
    assert stages[1] == "flying 2 of 2 runs of 3 s, wind random (compiling the loop first)", r.stderr
    assert stages[-1] == "checking the runs, writing campaign.json and the report", r.stderr  # no falsification
    assert "campaign: 2/2 runs flown" in stages[-2], r.stderr  # the run count, between the stages
    assert not _stages(r.stdout) and r.stdout.startswith("2/2 runs of 3 s")
    # without the run count, the stages remain
    r = run_cli("campaign", small, "--runs", "2", "--chunk", "2", "--duration", "3", "--wind", "random",
                "--checks", "safety", "--workers", "1", "--out", tmp_path / "c", "--resume", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert [s.split(" ")[0] for s in _stages(r.stderr)] == ["planning:", "flying", "checking"], r.stderr
    # --json: campaign.json alone on stdout, no stage lines; --quiet: nothing on stdout
    r = run_cli("campaign", small, "--runs", "2", "--chunk", "2", "--duration", "3", "--wind", "random",
                "--checks", "safety", "--workers", "1", "--out", tmp_path / "c", "--resume", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == json.loads((tmp_path / "c" / "campaign.json").read_text())
    assert not _stages(r.stderr), r.stderr
    r = run_cli("campaign", small, "--runs", "2", "--chunk", "2", "--duration", "3", "--wind", "random",
                "--checks", "safety", "--workers", "1", "--out", tmp_path / "c", "--resume", "--quiet")
    assert r.returncode == 0 and r.stdout == "" and not _stages(r.stderr), (r.stdout, r.stderr)


def test_ctrl_c_during_planning_is_one_line_and_exit_130(tmp_path):
    # a real SIGINT, as a terminal's Ctrl-C sends it, once run has said it is planning
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.Popen([sys.executable, "-m", "barrierplan", "run", "--out", str(tmp_path / "r")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    try:
        first = p.stderr.readline()
        assert "planning" in first, first
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, first + err
    assert "barrierplan: interrupted" in err and "Traceback" not in err, err
    assert "REALIZABLE" not in out


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_campaign_draws_its_bar_only_on_a_terminal():
    pytest.importorskip("tqdm")
    from barrierplan import evidence

    log = io.StringIO()
    show = evidence._progress_bar(log)
    for done in range(0, 21):
        show(done, 20)
    lines = log.getvalue().splitlines()
    # on a log: plain lines, one per tenth of the runs and the last, no carriage returns
    assert "\r" not in log.getvalue() and lines[-1].endswith("campaign: 20/20 runs flown")
    assert len(lines) == 11 and all(STAGE.match(ln) for ln in lines), lines
    tty = _Terminal()
    show = evidence._progress_bar(tty)
    for done in range(0, 21):
        show(done, 20)
    assert "\r" in tty.getvalue() and "runs flown" not in tty.getvalue()  # tqdm's bar
