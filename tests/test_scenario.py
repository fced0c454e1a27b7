"""Scenario files: every key checked, defaults written back, the built-in one is the paper's."""

import math
import tomllib

import pytest

from barrierplan import scenario as sc_mod
from barrierplan.errors import ScenarioError


def _builtin_raw():
    return tomllib.loads(sc_mod.BUILTIN_TOML)


def test_builtin_is_the_papers_section_iv():
    sc = sc_mod.builtin()
    assert sc.specification == "G !obstacle & GF t1 & GF t2 & GF t3"
    assert sc.duration == 300.0
    assert len(sc.regions_with("obstacle")) == 4
    assert [r.name for r in sc.regions if r.labels[0].startswith("t")] == ["t1", "t2", "t3"]
    b = sc.barrier
    assert (b.epsilon, b.beta, b.a1, b.a2, b.a3, b.gamma1, b.gamma2) == (2, 0.05, 0.25, 2, -2, 1.5, 4.5)
    assert (sc.vehicle.mass, sc.vehicle.inertia, sc.vehicle.gravity) == (5.0, (0.01,) * 3, 9.81)
    assert sc.disturbance.bound == 30.0
    gust = [w for w in sc.disturbance.wind if w.kind == "gust"][0]
    assert (gust.start, gust.end, gust.amplitude, gust.direction) == (60.0, 80.0, 30.0, (-1.0, 0.0, 0.0))
    # Every target holds a ball of radius epsilon (a waypoint there is a certain visit).
    for name in ("t1", "t2", "t3"):
        r = sc.region(name)
        assert min(h - l for l, h in zip(r.lower, r.upper)) >= 2 * b.epsilon


def test_builtin_blocks_the_straight_lines_between_targets():
    sc = sc_mod.builtin()
    centers = {n: [(l + h) / 2 for l, h in zip(sc.region(n).lower, sc.region(n).upper)] for n in ("t1", "t2", "t3")}
    for a, b in (("t1", "t2"), ("t2", "t3"), ("t1", "t3")):
        pts = [[ca + s / 200 * (cb - ca) for ca, cb in zip(centers[a], centers[b])] for s in range(201)]
        assert any(sc.labels_at(p) >= {"obstacle"} for p in pts), (a, b)


def test_round_trip_with_defaults_filled():
    sc = sc_mod.builtin()
    text = sc_mod.dumps(sc)
    again = sc_mod.loads(text)
    assert again == sc
    raw = tomllib.loads(text)
    for section in ("tracker", "filter", "reference", "planner", "simulation"):
        assert section in raw
    assert math.isinf(raw["filter"]["thrust_max"])


def test_minimal_scenario_gets_defaults():
    sc = sc_mod.loads('[workspace]\nlower=[0,0,0]\nupper=[10,10,10]\n[start]\nposition=[1,1,1]\n')
    assert sc.barrier.epsilon == 2.0 and sc.duration == 300.0 and sc.disturbance.wind == ()
    # the sampled-data margin follows the control period unless it is given
    assert sc.filter.sampled_data_margin == pytest.approx(0.1)
    slow = sc_mod.loads('[workspace]\nlower=[0,0,0]\nupper=[10,10,10]\n[start]\nposition=[1,1,1]\n'
                        '[simulation]\ndt=0.002\ncontrol_every=2\n')
    assert slow.filter.sampled_data_margin == pytest.approx(0.4)
    paper = sc_mod.loads('[workspace]\nlower=[0,0,0]\nupper=[10,10,10]\n[start]\nposition=[1,1,1]\n'
                         '[filter]\nsampled_data_margin=0.0\n')
    assert paper.filter.sampled_data_margin == 0.0


@pytest.mark.parametrize(
    "edit,fragment",
    [
        (lambda r: r.update(colour="red"), "unknown key 'colour'"),
        (lambda r: r["barrier"].update(epsilon=0.0), "barrier.epsilon must be > 0"),
        (lambda r: r["barrier"].update(epsilon=-1.0), "barrier.epsilon must be > 0"),
        (lambda r: r["barrier"].update(beta=1.5), "barrier.beta must be in (0, 1)"),
        (lambda r: r["barrier"].update(beta=float("nan")), "barrier.beta must be finite"),
        (lambda r: r["barrier"].update(gain=1.0), "[barrier]: unknown key 'gain'"),
        (lambda r: r["vehicle"].update(mass=float("inf")), "vehicle.mass must be finite"),
        (lambda r: r["regions"][0].update(upper=[9.0, 30.0, 15.0]), "region 'o1': lower [10, 10, 0] must be below upper [9, 30, 15]"),
        (lambda r: r["regions"][5].update(lower=[50.0, 2.0, 2.0], upper=[52.0, 8.0, 8.0]), "outside the workspace"),
        (lambda r: r["start"].update(position=[12.0, 20.0, 5.0]), "inside obstacle 'o1'"),
        (lambda r: r["disturbance"]["wind"][1].update(kind="hurricane"), "kind must be one of"),
        (lambda r: r["disturbance"]["wind"][1].update(speed=3), "unknown key 'speed'"),
        (lambda r: r["regions"][0].update(kind="sphere"), "kind must be 'box' or 'polytope'"),
        (lambda r: r.update(duration="long"), "duration must be a number"),
        (lambda r: r["regions"][1].update(name="o1"), "region names must be unique"),
        (lambda r: r.setdefault("filter", {}).update(sampled_data_margin=-0.1), "filter.sampled_data_margin must be >= 0"),
    ],
)
def test_bad_scenarios_name_the_key(edit, fragment):
    raw = _builtin_raw()
    edit(raw)
    with pytest.raises(ScenarioError) as info:
        sc_mod.from_dict(raw)
    assert fragment in str(info.value)


def test_labels_at():
    sc = sc_mod.builtin()
    assert sc.labels_at((5.0, 35.0, 5.0)) == {"t1"}
    assert sc.labels_at((12.0, 20.0, 5.0)) == {"obstacle"}
    assert sc.labels_at((16.0, 25.0, 5.0)) == frozenset()


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        sc_mod.load(tmp_path / "nope.toml")
    p = tmp_path / "bad.toml"
    p.write_text("name = \n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        sc_mod.load(p)
