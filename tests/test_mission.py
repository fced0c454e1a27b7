"""The paper's mission end to end (Section IV), and the example missions, re-checked from outside.

Each flight is checked by the project's flight checker, tests/flight_check.py (h0 recomputed
by eq. 13 from the raw arrays, obstacles, target entries, the gust) and its policy by
`barrierplan synth --check-policy` on the written abstraction: neither shares code with the
run that produced them.
"""

import json

import numpy as np
import pytest

from cli_runner import EXAMPLES, check_flight, run_cli

pytestmark = pytest.mark.slow


def _checker(folder, *flags):
    r = check_flight(folder, *flags)
    return r.returncode, r.stdout


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    r = run_cli("run", "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.splitlines()[0] == "REALIZABLE"
    return out


def test_paper_mission_passes_the_flight_checker(paper_run):
    # --paper and --min-visits 2: the paper's shape and a mission flown more than once around.
    code, out = _checker(paper_run, "--mission", "--require-gust", "--paper", "--min-visits", "2")
    assert code == 0, out


def test_paper_policy_passes_the_independent_check(paper_run):
    s = json.loads((paper_run / "summary.json").read_text())
    r = run_cli("synth", paper_run / "abstraction.json", "--formula", s["specification"],
             "--check-policy", paper_run / "policy.json")
    assert r.returncode == 0 and r.stdout.startswith("VERIFIED"), r.stdout + r.stderr


def test_paper_summary_claims_match_the_trace(paper_run):
    s = json.loads((paper_run / "summary.json").read_text())
    tr = np.load(paper_run / "trace.npz")
    assert s["realizable"] is True and s["spec_holds_on_trace"] is True
    assert s["simulated_time_s"] == pytest.approx(300.0, abs=0.05)
    assert s["min_h0"] == pytest.approx(float(tr["h0"].min()))
    assert s["min_h1"] == pytest.approx(float(tr["h1"].min()))
    assert all(v >= 2 for v in s["target_visits"].values()), s["target_visits"]
    assert s["obstacle_samples"] == 0
    assert s["abstract_states"] == len(json.loads((paper_run / "abstraction.json").read_text())["states"])
    assert set(np.unique(tr["abstract_state"])) <= set(range(s["abstract_states"]))
    # The paper's motivation: the nominal tracker alone leaves the epsilon-tube in the gust.
    assert s["no_barrier"]["max_deviation_m"] > s["epsilon"] > s["max_deviation_m"]
    for stage in ("plan_and_synthesize", "simulate", "verify_policy"):
        assert s["timings_s"][stage] > 0


def test_report_shows_figures_and_checks(paper_run):
    html = (paper_run / "report.html").read_text()
    for needle in ("figures/trajectory.png", "figures/barriers.png", "figures/inputs.png",
                   "policy_model_checked", "G !obstacle &amp; GF t1"):
        assert needle in html


@pytest.mark.parametrize("name", ["sequencing", "response", "crazyflie", "point_mass"])
def test_example_missions_run_without_code_changes(name, tmp_path):
    r = run_cli("run", EXAMPLES / f"{name}.toml", "--out", tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["spec_holds_on_trace"] is True and s["obstacle_samples"] == 0
    code, out = _checker(tmp_path)
    assert code == 0, out
    r = run_cli("synth", tmp_path / "abstraction.json", "--formula", s["specification"],
             "--check-policy", tmp_path / "policy.json")
    assert r.returncode == 0, r.stdout + r.stderr


def test_no_barrier_run_reports_the_comparison_and_exits_0(tmp_path):
    r = run_cli("run", EXAMPLES / "sequencing.toml", "--duration", "30", "--no-barrier", "--out", tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    tr = np.load(tmp_path / "trace.npz")
    assert np.array_equal(tr["u"], tr["u_nominal"])  # the filter never touched the input
    assert s["max_deviation_m"] == pytest.approx(float(np.sqrt(((tr["position"] - tr["reference"]) ** 2).sum(1)).max()))
    # the summary says the barrier was off, and its failed checks are marked as expected
    assert s["use_barrier"] is False
    assert all(c.get("expected_without_barrier") for c in s["checks"].values() if c["ok"] is False)


def test_a_flight_too_short_for_the_policy_is_undecided_not_failed(tmp_path):
    # 20 s cannot close the sequencing mission's cycle: safe, so exit 0, and the mission and
    # the visits are "undecided: too short ... needs about N s", not failed checks
    r = run_cli("run", EXAMPLES / "sequencing.toml", "--duration", "20", "--out", tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    undecided = {k for k, c in s["checks"].items() if c["ok"] is None}
    assert undecided == {"mission_on_observed_labels", "targets_visited"}
    detail = s["checks"]["mission_on_observed_labels"]["detail"]
    assert "too short to close the policy's cycle (needs about" in detail
    need = float(detail.split("needs about ")[1].split(" s")[0])
    assert need > 20 and "undecided: mission_on_observed_labels" in r.stderr
    assert "check failed" not in r.stderr
    assert all(c["ok"] for k, c in s["checks"].items() if k not in undecided)


def test_run_on_rotorpy_writes_the_same_outputs(tmp_path):
    pytest.importorskip("rotorpy")
    r = run_cli("run", EXAMPLES / "sequencing.toml", "--plant", "rotorpy", "--duration", "4", "--out", tmp_path)
    # 4 s cannot finish the mission: exit 2 with the reason, but a safe, checkable flight.
    assert r.returncode == 2 and "RotorPy" in r.stderr, r.stdout + r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["plant"] == "rotorpy" and s["safe"] is True and s["spec_holds_on_trace"] is False
    code, out = _checker(tmp_path)
    assert code == 0, out


def test_the_vehicles_size_is_kept_from_every_obstacle(tmp_path):
    # [vehicle] arm_radius: obstacles grow by it in planning, in the tubes' labels and in the
    # flight's checks; summary.json's clearance is recomputed here from the raw positions.
    text = (EXAMPLES / "sequencing.toml").read_text()
    assert text.count("[vehicle]\n") == 1 and "arm_radius" not in text
    p = tmp_path / "arm.toml"
    p.write_text(text.replace("[vehicle]\n", "[vehicle]\narm_radius = 0.75\n"))
    r = run_cli("run", p, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stdout + r.stderr
    out = tmp_path / "out"
    s = json.loads((out / "summary.json").read_text())
    tr = np.load(out / "trace.npz")
    ab = json.loads((out / "abstraction.json").read_text())
    import tomllib

    sc = tomllib.loads((out / "scenario.toml").read_text())
    assert sc["vehicle"]["arm_radius"] == 0.75 and s["arm_radius_m"] == 0.75
    boxes = {r["name"]: (np.array(r["lower"]), np.array(r["upper"]))
             for r in sc["regions"] if "obstacle" in r["labels"]}
    pos = tr["position"]
    for name, (lo, hi) in boxes.items():
        gap = np.maximum(np.maximum(lo - pos, 0), pos - hi)
        clearance = float(np.sqrt((gap ** 2).sum(axis=1)).min()) - 0.75
        assert s["obstacle_clearance_m"][name] == pytest.approx(clearance, abs=1e-9)
        assert clearance > 0
    assert s["min_obstacle_clearance_m"] == pytest.approx(min(s["obstacle_clearance_m"].values()))
    # every waypoint keeps epsilon + clearance + arm radius from every obstacle box
    wp = np.array(s["waypoints"])[1:]
    rho = sc["barrier"]["epsilon"] + sc["planner"]["clearance"] + 0.75
    for lo, hi in boxes.values():
        gap = np.maximum(np.maximum(lo - wp, 0), wp - hi)
        assert np.all(np.sqrt((gap ** 2).sum(axis=1)) > rho - 1e-9)
    assert not any("obstacle" in ls for sets in ab["labels"].values() for ls in sets)
