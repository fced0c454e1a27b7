"""The project's flight checker (tests/flight_check.py): it passes a real flight and catches forgeries.

One 40 s ``barrierplan fly`` is written once; each mutation is applied to a copy of it, and
the checker (as a library and as a script, the way the end-to-end tests run it) must name
what was changed.
"""

import json
import math
import shutil
import tomllib

import numpy as np
import pytest
import tomli_w

import flight_check
from cli_runner import check_flight, run_cli


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("fly40")
    r = run_cli("fly", "--waypoints", "5,5,5;25,8,6", "--duration", "40", "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def _copy(flight, tmp_path, *, trace=None, summary=None, scenario=None):
    """A copy of the flight's folder with ``trace``/``summary``/``scenario`` edited in place by callables."""
    out = tmp_path / "copy"
    shutil.copytree(flight, out)
    if trace is not None:
        with np.load(out / "trace.npz") as data:
            arrays = {k: np.array(data[k]) for k in data.files}
        trace(arrays)
        np.savez(out / "trace.npz", **arrays)
    if summary is not None:
        s = json.loads((out / "summary.json").read_text())
        summary(s)
        (out / "summary.json").write_text(json.dumps(s))
    if scenario is not None:
        sc = tomllib.loads((out / "scenario.toml").read_text())
        scenario(sc)
        (out / "scenario.toml").write_text(tomli_w.dumps(sc))
    return out


# ----------------------------------------------------------------------------- hand-computed cases


def test_thrust_axis_follows_rz_ry_rx():
    # Roll by +90° tips the body z axis onto -y; pitch by +90° onto +x; yaw alone keeps it up.
    euler = np.array([[math.pi / 2, 0, 0], [0, math.pi / 2, 0], [0, 0, 1.0], [0, 0, 0]])
    expected = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1], [0, 0, 1]], float)
    assert np.allclose(flight_check.thrust_axis(euler), expected, atol=1e-15)
    # Pitch then yaw: Rz(90°) maps the pitched axis +x onto +y.
    assert np.allclose(flight_check.thrust_axis(np.array([[0, math.pi / 2, math.pi / 2]])), [[0, 1, 0]])


def test_h0_of_eq13_by_hand():
    b = dict(epsilon=2.0, beta=0.05, a1=0.25, a2=2.0, a3=-2.0, norm_weights=[1.0, 4.0, 1.0])
    z = np.zeros((1, 3))
    at_centre = 4 * 0.95 - 4 * 0.05 / (math.pi / 2) * 0.25 * math.atan(-2.0)
    assert flight_check.h0_eq13(z, z, z, b)[0] == pytest.approx(at_centre, abs=1e-15)
    # 0.5 m off along y weighs 4 x 0.25 = 1 m^2; level attitude, so the arctan sees (r - r0) . e3 = 0.
    r = np.array([[0.0, 0.5, 0.0]])
    assert flight_check.h0_eq13(r, z, z, b)[0] == pytest.approx(at_centre - 1.0, abs=1e-15)
    assert flight_check.weighted_deviation(r, z, b)[0] == pytest.approx(1.0)
    # 1 m up with the thrust axis up: the arctan's argument is 2 * 1 - 2 = 0.
    r = np.array([[0.0, 0.0, 1.0]])
    assert flight_check.h0_eq13(r, z, z, b)[0] == pytest.approx(4 * 0.95 - 1.0, abs=1e-15)


def test_entries_count_separate_visits():
    assert flight_check.entries(np.array([1, 1, 0, 0, 1, 0, 1, 1], bool)) == 3
    assert flight_check.entries(np.array([0, 0, 0], bool)) == 0


@pytest.mark.parametrize("formula", [
    "G !obstacle & GF t1 & GF t2 & GF t3",
    "G(t1 -> F t2) & GF t1 & G !obstacle",
    "F(t1 & F(t2 & F t3)) & G !obstacle",
    "[]<>t1 && []!obstacle",
    "(GF a & GF b) & G !o",
    "a -> GF b & GF c",
    "G(F(t1)) & G F (t2)",
    "GF a | GF b",
    "G F a U b & GF c",
    "GF(a)U(b) & GF(c)",
    'GF "Foo" & GFt1',
])
def test_gf_targets_agree_with_the_parser(formula):
    # The checker finds them by text; barrierplan by its parser: two routes, one answer.
    from barrierplan import ltl
    from barrierplan.pipeline import recurrence_targets

    assert flight_check.recurrence_targets(formula) == list(recurrence_targets(ltl.parse(formula)))


# ----------------------------------------------------------------------------- a real flight


def test_the_checker_passes_a_real_flight(flight):
    assert flight_check.check(flight) == []
    r = check_flight(flight)
    assert r.returncode == 0, r.stdout
    assert r.stdout.splitlines()[-1].startswith("ok: min h0 ")


def _caught(folder, fragment, **flags):
    problems = flight_check.check(folder, **flags)
    assert any(fragment in p for p in problems), problems
    args = [f"--{k.replace('_', '-')}" for k, v in flags.items() if v]
    r = check_flight(folder, *args)
    assert r.returncode == 1 and fragment in r.stdout, r.stdout
    assert r.stdout.splitlines()[-1].startswith(f"FAIL ({len(problems)} problem")
    return problems


def _corrupt_h0(tr):
    tr["h0"][len(tr["h0"]) // 2] += 1e-3


def _sample_into_obstacle(tr):
    # Shift one sample and its reference together: h0 and the deviation stay the same, only the
    # position now lies in o1 (x 10-14, y 10-30), so only the obstacle count can tell.
    shift = np.array([12.0, 20.0, 7.0]) - tr["position"][0]
    tr["position"][0] += shift
    tr["reference"][0] += shift


def _wind_over_the_bound(tr):
    tr["disturbance"][100, 1] = 30.5


@pytest.mark.parametrize("mutate,fragment", [
    (dict(trace=_corrupt_h0), "differs from eq. (13)"),
    (dict(trace=_sample_into_obstacle), "summary obstacle_samples"),
    (dict(summary=lambda s: s.update(min_h0=s["min_h0"] + 0.05)), "summary min_h0"),
    (dict(trace=_wind_over_the_bound), "exceeds the bound 30 N"),
    (dict(summary=lambda s: s["target_visits"].update(t1=1)), "target_visits['t1']"),
    (dict(summary=lambda s: s["obstacle_clearance_m"].update(o4=0.3)), "obstacle_clearance_m['o4']"),
    (dict(summary=lambda s: s.update(max_deviation_m=1.0)), "summary max_deviation_m"),
    (dict(scenario=lambda sc: sc["vehicle"].update(arm_radius=0.5)), "grown by arm_radius 0.5 m"),
], ids=["h0", "obstacle", "min_h0", "disturbance", "visits", "clearance", "deviation", "arm_radius"])
def test_each_forgery_is_caught(flight, tmp_path, mutate, fragment):
    _caught(_copy(flight, tmp_path, **mutate), fragment)


def test_a_sample_moved_into_an_obstacle_is_seen_by_the_obstacle_checks_alone(flight, tmp_path):
    problems = flight_check.check(_copy(flight, tmp_path, trace=_sample_into_obstacle))
    assert "summary obstacle_samples 122 != 123 recomputed" in problems[0], problems
    assert problems[1].startswith("summary obstacle_clearance_m['o1']") and problems[1].endswith("!= 0 recomputed")
    assert all("obstacle" in p for p in problems), problems  # h0 and the deviation still agree


def test_mission_mode_demands_what_a_fly_does_not_give(flight):
    # This route crosses o4 (x 18-22, y 0-10) and visits no target: fine for `fly`, not a mission.
    problems = flight_check.check(flight, mission=True)
    assert any("abstraction.json, policy.json" in p for p in problems), problems
    assert any("inside obstacles" in p and "o4" in p for p in problems), problems
    assert any("GF target t1 entered 0 times" in p for p in problems), problems
    assert any("duration is 300 s" in p for p in problems), problems


def test_a_gust_outside_the_flight_is_reported(flight):
    _caught(flight, "does not cover the gust 60-80 s", require_gust=True)


def test_a_gust_the_wind_does_not_show_is_caught(flight, tmp_path):
    def early_gust(sc):
        for w in sc["disturbance"]["wind"]:
            if w["kind"] == "gust":
                w.update(start=10.0, end=30.0)

    problems = _caught(_copy(flight, tmp_path, scenario=early_gust), "the applied wind pushes along",
                       require_gust=True)
    assert any("never changed the nominal input" in p for p in problems), problems
