"""End to end through the CLI: outputs per docs/formats.md, re-checked by the independent checker."""

import json
import re

import numpy as np
import pytest

from cli_runner import EXAMPLES, check_flight, run_cli


def _cli(*args):
    return run_cli(*args, timeout=900)


@pytest.fixture(scope="module")
def gust_flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("fly")
    r = _cli("fly", "--waypoints", "5,5,5;25,8,6;25,25,8", "--duration", "100", "--out", out)
    assert r.returncode == 0, r.stderr
    return out


def test_fly_writes_the_contract_outputs(gust_flight):
    for name in ("summary.json", "trace.npz", "scenario.toml", "figures/trajectory.png",
                 "figures/barriers.png", "figures/inputs.png", "report.html"):
        assert (gust_flight / name).exists(), name
    tr = np.load(gust_flight / "trace.npz")
    n = len(tr["t"])
    for key, shape in (("position", (n, 3)), ("euler", (n, 3)), ("u", (n, 4)), ("u_nominal", (n, 4)),
                       ("h0", (n,)), ("disturbance", (n, 3)), ("abstract_state", (n,))):
        assert tr[key].shape == shape, key
    s = json.loads((gust_flight / "summary.json").read_text())
    assert s["min_h0"] == pytest.approx(float(tr["h0"].min()), abs=1e-12)
    assert s["simulated_time_s"] == pytest.approx(100.0, abs=0.05)


def test_fly_passes_the_independent_checker_with_the_gust(gust_flight):
    r = check_flight(gust_flight, "--require-gust")
    assert r.returncode == 0, r.stdout + r.stderr


def test_filter_acts_in_the_gust_and_hands_back_after(gust_flight):
    tr = np.load(gust_flight / "trace.npz")
    t = tr["t"]
    changed = np.abs(tr["u"] - tr["u_nominal"]).max(axis=1) > 1e-9
    assert changed[(t > 60) & (t < 80)].any()
    assert not changed[(t > 95) & (t <= 100)].any(), "the filter should hand control back after the wind"


def test_no_barrier_strays_further(gust_flight, tmp_path):
    r = _cli("fly", "--waypoints", "5,5,5;25,8,6;25,25,8", "--duration", "100", "--out", tmp_path, "--no-barrier")
    assert r.returncode == 0, r.stderr
    with_b = json.loads((gust_flight / "summary.json").read_text())["max_deviation_m"]
    without = json.loads((tmp_path / "summary.json").read_text())["max_deviation_m"]
    assert without > with_b


@pytest.mark.parametrize(
    "args,fragment",
    [
        (["fly", "--waypoints", "5,5,5;95,8,6"], "outside the workspace"),
        (["fly", "--waypoints", "5,5;25,8,6"], "needs 3 numbers"),
        (["fly", "--waypoints", "5,5,nan"], "not finite"),
        (["fly", "--waypoints", "5,5,5", "--duration", "-3"], "--duration must be a positive"),
        (["fly", "no_such_file.toml", "--waypoints", "5,5,5"], "does not exist"),
        (["run", "--duration", "0"], "--duration must be a positive"),
    ],
)
def test_bad_input_is_one_line_exit_2(args, fragment):
    r = _cli(*args)
    assert r.returncode == 2
    assert fragment in r.stderr
    assert "Traceback" not in r.stderr


def test_bad_scenario_key_exit_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text((EXAMPLES / "sequencing.toml").read_text().replace("[barrier]", "[barrier]\ngain = 3"))
    r = _cli("run", p)
    assert r.returncode == 2 and "unknown key 'gain'" in r.stderr and "Traceback" not in r.stderr


def test_mission_naming_an_undefined_proposition_exit_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text((EXAMPLES / "sequencing.toml").read_text().replace('F t3))', 'F t9))'))
    r = _cli("run", p)
    assert r.returncode == 2 and "'t9'" in r.stderr and "no region defines" in r.stderr


def test_unrealizable_example_is_an_answer_with_a_diagnosis(tmp_path):
    r = _cli("run", EXAMPLES / "unrealizable.toml", "--out", tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stdout.splitlines()[0] == "UNREALIZABLE"
    assert "t2" in r.stdout
    assert r.stdout.splitlines()[1].startswith("geometry: ")
    # run's stage lines, with the elapsed time, on stderr only
    stages = [ln for ln in r.stderr.splitlines() if re.match(r"barrierplan: \[ *\d+\.\d s\] ", ln)]
    assert [ln.split("] ", 1)[1] for ln in stages] == [
        "planning: deciding, sampling, certifying legs, synthesizing",
        "writing the outputs and the report"], r.stderr
    assert "barrierplan: [" not in r.stdout
    s = json.loads((tmp_path / "summary.json").read_text())
    d = s["diagnosis"]
    assert s["realizable"] is False and d["kind"] == "geometry" and d["regions"] == ["t2"]
    assert "t2" in d["message"] and "wall_south" in d["blockers"]
    assert s["planner"]["waypoints"] == 1  # proved before any sampling
    assert (tmp_path / "abstraction.json").exists()
    # the report shows the map with what blocked the mission
    assert (tmp_path / "figures" / "plan.png").stat().st_size > 10_000
    page = (tmp_path / "report.html").read_text()
    assert "Diagnosis: geometry" in page and "figures/plan.png" in page


@pytest.mark.parametrize("spec,kind", [
    ("G !obstacle & F t1 & G !t1 & GF t2", "specification"),
    ("G !obstacle & F (t1 & t2)", "specification"),
])
def test_an_impossible_formula_is_a_specification_answer(tmp_path, spec, kind):
    p = tmp_path / "s.toml"
    text = (EXAMPLES / "sequencing.toml").read_text()
    p.write_text(re.sub(r'^specification = .*$', f'specification = "{spec}"', text, flags=re.M))
    r = _cli("run", p, "--out", tmp_path / "out")
    assert r.returncode == 1, r.stderr
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["diagnosis"]["kind"] == kind and s["planner"]["waypoints"] == 1
