"""Scenario input: byte-order marks, 'did you mean', safe names, the checks before planning,
and the JSON Schema generated from the loader's tables."""

import copy
import json
import math
import re
import tomllib
from pathlib import Path

import pytest

from barrierplan import scenario as sc_mod
from barrierplan.cli import main
from barrierplan.errors import ScenarioError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _raw():
    return tomllib.loads(sc_mod.BUILTIN_TOML)


def _box(name, lower, upper, labels=None):
    d = {"name": name, "kind": "box", "lower": list(lower), "upper": list(upper)}
    if labels is not None:
        d["labels"] = labels
    return d


# ----------------------------------------------------------------------------- reading


def test_a_byte_order_mark_is_accepted(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + (EXAMPLES / "response.toml").read_bytes())
    assert sc_mod.load(p) == sc_mod.load(EXAMPLES / "response.toml")
    assert sc_mod.loads("\ufeff" + sc_mod.BUILTIN_TOML) == sc_mod.builtin()
    assert sc_mod.loads(p.read_bytes()).name == "response"


def test_text_that_is_not_utf8_is_a_clear_error(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(ScenarioError, match="is not UTF-8 text.*save it as UTF-8"):
        sc_mod.load(p)


@pytest.mark.parametrize("edit,fragment", [
    (lambda r: r.update(specificaton="G !obstacle"), "scenario: unknown key 'specificaton' (did you mean 'specification'?)"),
    (lambda r: r.update(Duration=3.0), "unknown key 'Duration' (did you mean 'duration'?)"),
    (lambda r: r["barrier"].update(epsilno=1.0), "[barrier]: unknown key 'epsilno' (did you mean 'epsilon'?)"),
    (lambda r: r["vehicle"].update(mas=1.0), "[vehicle]: unknown key 'mas' (did you mean 'mass'?)"),
    (lambda r: r.setdefault("planner", {}).update(sample=10), "[planner]: unknown key 'sample' (did you mean 'samples'?)"),
    (lambda r: r.setdefault("simulation", {}).update(log_evry=5), "(did you mean 'log_every'?)"),
    (lambda r: r["workspace"].update(uper=[1, 2, 3]), "[workspace]: unknown key 'uper' (did you mean 'upper'?)"),
    (lambda r: r["start"].update(positon=[1, 2, 3]), "[start]: unknown key 'positon' (did you mean 'position'?)"),
    (lambda r: r["disturbance"].update(bond=3.0), "[disturbance]: unknown key 'bond' (did you mean 'bound'?)"),
    (lambda r: r["regions"][4].update(lables=["t1"]), "region 't1': unknown key 'lables' (did you mean 'labels'?)"),
    (lambda r: r["regions"][4].update(kind="boxes"), "kind must be 'box' or 'polytope', got 'boxes' (did you mean 'box'?)"),
    (lambda r: r["disturbance"]["wind"][1].update(amplitdue=3.0), "(gust): unknown key 'amplitdue' (did you mean 'amplitude'?)"),
    (lambda r: r["disturbance"]["wind"][1].update(period=3.0), "unknown key 'period' ('period' belongs to sinusoid winds)"),
    (lambda r: r["disturbance"]["wind"][1].update(kind="gusts"), "got 'gusts' (did you mean 'gust'?)"),
    (lambda r: r["disturbance"]["wind"][0].update(kind="Turbulence"), "(did you mean 'turbulence'?)"),
])
def test_unknown_keys_and_kinds_suggest_the_closest_at_every_level(edit, fragment):
    raw = _raw()
    edit(raw)
    with pytest.raises(ScenarioError) as info:
        sc_mod.from_dict(raw)
    assert fragment in str(info.value)


@pytest.mark.parametrize("name", ["../../escape", "..", ".hidden", "-rf", "a/b", "a b", "", "x" * 101,
                                  "C:\\evil", "name\n"])
def test_names_that_cannot_name_a_folder_are_refused(name):
    raw = _raw()
    raw["name"] = name
    with pytest.raises(ScenarioError, match="name"):
        sc_mod.from_dict(raw)


@pytest.mark.parametrize("name", ["paper", "v1.2", "my-mission_3", "_x", "A" * 100])
def test_safe_names_are_kept(name):
    raw = _raw()
    raw["name"] = name
    assert sc_mod.from_dict(raw).name == name


def test_a_name_taken_from_the_file_is_made_safe(tmp_path):
    p = tmp_path / "my mission (v2).toml"
    p.write_text((EXAMPLES / "response.toml").read_text().replace('name = "response"\n', ""))
    assert sc_mod.load(p).name == "my_mission__v2_"


def test_log_every_must_be_a_multiple_of_control_every():
    raw = _raw()
    raw["simulation"] = {"control_every": 3, "log_every": 10}
    with pytest.raises(ScenarioError, match=r"log_every \(10\) must be a multiple of simulation.control_every \(3\)"):
        sc_mod.from_dict(raw)
    raw["simulation"]["log_every"] = 9
    assert sc_mod.from_dict(raw).simulation.log_every == 9


# ----------------------------------------------------------------------------- static checks


def test_the_builtin_and_the_examples_raise_no_warning():
    assert sc_mod.static_warnings(sc_mod.builtin()) == []
    for p in sorted(EXAMPLES.glob("*.toml")):
        assert sc_mod.static_warnings(sc_mod.load(p)) == [], p.name


def test_a_target_inside_an_obstacle_is_named():
    raw = _raw()
    raw["regions"].append(_box("t4", [11, 12, 2], [13, 14, 4]))
    raw["specification"] += " & GF t4"
    warnings = sc_mod.static_warnings(sc_mod.from_dict(raw))
    assert any(w.startswith("target 't4' lies wholly inside obstacle 'o1'") for w in warnings), warnings


def test_a_target_inside_a_grown_obstacle_says_so():
    raw = _raw()
    raw["regions"].append(_box("t4", [9.8, 12, 2], [10.2, 14, 4]))  # pokes out of o1 by 0.2 m
    raw["specification"] += " & GF t4"
    assert not any("inside obstacle" in w for w in sc_mod.static_warnings(sc_mod.from_dict(raw)))
    raw["vehicle"]["arm_radius"] = 0.3
    assert any("inside obstacle 'o1' (grown by vehicle.arm_radius)" in w
               for w in sc_mod.static_warnings(sc_mod.from_dict(raw)))


def test_a_target_narrower_than_the_epsilon_ball_names_its_axis():
    raw = _raw()
    raw["regions"][4].update(lower=[2.0, 32.0, 2.0], upper=[8.0, 35.0, 8.0])  # t1: 3 m in y
    warnings = sc_mod.static_warnings(sc_mod.from_dict(raw))
    assert warnings == ["target 't1' is 3 m wide in y, narrower than the epsilon-ball (4 m across at "
                        "barrier.epsilon = 2): no tube fits inside it, so a visit is never certain; "
                        "widen it or lower barrier.epsilon"]
    raw["barrier"]["norm_weights"] = [1.0, 0.25, 1.0]  # y counts for half: the ball is 8 m across in y
    assert "8 m across" in sc_mod.static_warnings(sc_mod.from_dict(raw))[0]
    raw["barrier"]["epsilon"] = 0.7
    assert sc_mod.static_warnings(sc_mod.from_dict(raw)) == []


def test_polytope_targets_are_checked_too():
    raw = _raw()
    # a thin slab 1 m thick, x in [2, 3], and a polytope inside o1
    raw["regions"][4] = {"name": "t1", "kind": "polytope",
                         "A": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                         "b": [3, -2, 38, -32, 8, -2]}
    raw["regions"].append({"name": "t4", "kind": "polytope",
                           "A": [[1, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                           "b": [25, -11, -12, 5, -1]})
    raw["specification"] += " & GF t4"
    warnings = sc_mod.static_warnings(sc_mod.from_dict(raw))
    assert any(w.startswith("target 't1' holds no epsilon-ball (the largest inside has radius 0.5 <")
               for w in warnings), warnings
    assert any(w.startswith("target 't4' lies wholly inside obstacle 'o1'") for w in warnings), warnings


def test_forbidden_and_unnamed_regions_are_not_targets():
    raw = _raw()
    raw["regions"].append(_box("keep_out", [11, 12, 2], [13, 14, 4]))
    raw["regions"].append(_box("tiny", [30, 25, 2], [31, 26, 3]))
    raw["specification"] += " & G !keep_out"
    sc = sc_mod.from_dict(raw)
    assert [r.name for r in sc_mod.targets(sc)] == ["t1", "t2", "t3"]
    assert sc_mod.static_warnings(sc) == []


def test_polytope_regions_the_hybrid_controller_cannot_fly_are_refused():
    raw = _raw()
    raw["regions"][6] = {"name": "t3", "kind": "polytope",
                         "A": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                         "b": [38, -32, 8, -2, 8, -2]}
    sc = sc_mod.from_dict(raw)
    with pytest.raises(ScenarioError, match="region 't3' is a polytope.*box regions only.*kind = \"box\""):
        sc_mod.check_flyable(sc)
    sc_mod.check_flyable(sc_mod.builtin())


def test_scenario_check_prints_warning_lines(tmp_path, capsys):
    raw_text = (EXAMPLES / "sequencing.toml").read_text().replace(
        "lower = [2.0, 32.0, 2.0]\nupper = [8.0, 38.0, 8.0]", "lower = [2.0, 32.0, 2.0]\nupper = [8.0, 33.0, 8.0]")
    p = tmp_path / "thin.toml"
    p.write_text(raw_text)
    assert main(["scenario", "check", str(p)]) == 0
    out, err = capsys.readouterr()
    assert err.startswith("barrierplan: warning: target 't1' is 1 m wide in y") and "1 warning" in out
    assert main(["scenario", "check", str(EXAMPLES / "response.toml")]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out == "response: ok (7 regions, mission 'G(t1 -> F t2) & GF t1 & G !obstacle')\n"


# ----------------------------------------------------------------------------- schema


@pytest.fixture(scope="module")
def validator():
    jsonschema = pytest.importorskip("jsonschema")
    schema = sc_mod.json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_the_schema_is_draft_2020_12_from_the_loaders_tables():
    schema = sc_mod.json_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    props = schema["properties"]
    assert set(props) == sc_mod._TOP_KEYS
    for section, defaults in sc_mod._DEFAULTS.items():
        # [vehicle] model is a choice of strings, not one of the numeric defaults
        extra = {"model"} if section == "vehicle" else set()
        assert set(props[section]["properties"]) == set(defaults) | extra
        assert props[section]["additionalProperties"] is False
    assert props["barrier"]["properties"]["epsilon"] == {"type": "number", "exclusiveMinimum": 0, "default": 2.0}
    assert schema["$defs"]["wind"]["properties"]["kind"]["enum"] == sorted(sc_mod._WIND_KEYS)
    assert schema["$defs"]["region"]["properties"]["kind"]["enum"] == ["box", "polytope"]


def test_the_schema_accepts_every_bundled_scenario(validator):
    docs = [_raw(), tomllib.loads(sc_mod.dumps(sc_mod.builtin()))]
    docs += [tomllib.loads(p.read_text()) for p in sorted(EXAMPLES.glob("*.toml"))]
    docs.append(tomllib.loads((Path(__file__).parent / "campaign" / "data" / "small.toml").read_text()))
    for doc in docs:
        errors = [e.message for e in validator.iter_errors(doc)]
        assert errors == [], errors


@pytest.mark.parametrize("edit", [
    lambda r: r.update(colour="red"),
    lambda r: r["barrier"].update(epsilno=1.0),
    lambda r: r["regions"][0].update(kind="sphere"),
    lambda r: r["regions"][0].pop("upper"),
    lambda r: r["regions"][0].update(lower=[1, 2]),
    lambda r: r["regions"][0].update(labels=["Obstacle"]),
    lambda r: r["disturbance"]["wind"][1].update(period=3.0),
    lambda r: r["disturbance"]["wind"][1].update(kind="hurricane"),
    lambda r: r["disturbance"]["wind"][1].pop("end"),
    lambda r: r.update(name="../../escape"),
    lambda r: r.pop("workspace"),
    lambda r: r.update(seed=1.5),
    lambda r: r.setdefault("planner", {}).update(samples="many"),
])
def test_the_schema_and_the_loader_reject_the_same_mistakes(validator, edit):
    raw = _raw()
    edit(raw)
    assert list(validator.iter_errors(raw)), "the schema accepted it"
    with pytest.raises(ScenarioError):
        sc_mod.from_dict(raw)


def _range_cases():
    for rule, rng in sc_mod._RANGES.items():
        for bound_key in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
            if bound_key in rng:
                v = rng[bound_key]
                step = 0.5 if isinstance(v, int) and rule not in ("simulation.dt",) else 1e-4
                yield rule, v
                yield rule, v + step
                yield rule, v - step


def _set(raw, rule, value):
    """Put ``value`` at ``rule`` (section.key, wind.key on the gust, top-level key)."""
    head, _, key = rule.rpartition(".")
    if head == "":
        raw[key] = value
    elif head == "wind":
        gust = raw["disturbance"]["wind"][1]
        if key in ("seed", "correlation_time"):
            gust = raw["disturbance"]["wind"][0]  # the turbulence
        if key == "period":
            gust = {"kind": "sinusoid", "amplitude": 1.0, "direction": [1, 0, 0]}
            raw["disturbance"]["wind"].append(gust)
        gust[key] = value
    elif head == "disturbance":
        raw["disturbance"][key] = value
    else:
        table = raw.setdefault(head, {})
        default = sc_mod._DEFAULTS[head][key]
        table[key] = [value] * 3 if isinstance(default, tuple) else value


@pytest.mark.parametrize("rule,value", list(_range_cases()))
def test_the_schema_and_the_loader_agree_on_every_range(validator, rule, value):
    kind = sc_mod._VALUE_TYPES.get(rule) or ("integer" if rule.endswith(("seed", "every", "rounds"))
                                             else "number")
    if kind == "integer" and not float(value).is_integer():
        return
    value = int(value) if kind == "integer" else float(value)
    raw = _raw()
    _set(raw, rule, value)
    if rule in ("wind.start", "wind.end", "wind.rise"):  # keep the gust itself consistent
        raw["disturbance"]["wind"][1].update({"start": 60.0, "end": 80.0, "rise": 2.0, rule[5:]: value})
    schema_ok = not list(validator.iter_errors(raw))
    try:
        sc_mod.from_dict(raw)
        loader_ok = True
    except ScenarioError as exc:
        loader_ok = False
        if schema_ok:  # the loader may refuse more (relations between keys), never a range alone
            key = re.escape(rule.split(".")[-1])
            assert not re.search(rf"{key}(\[\d\])? must be (in|>|<)", str(exc)), str(exc)
    if loader_ok:
        assert schema_ok, f"{rule} = {value}: the loader accepts it, the schema does not"


def test_scenario_schema_prints_the_schema(capsys):
    assert main(["scenario", "schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(json.dumps(sc_mod.json_schema()))
    assert all(math.isfinite(v) for v in _numbers(printed))


def _numbers(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _numbers(v)
    elif isinstance(x, list):
        for v in x:
            yield from _numbers(v)
    elif isinstance(x, float):
        yield x


# ----------------------------------------------------------------------------- examples


def test_example_prints_the_bundled_file(capsys):
    for p in sorted(EXAMPLES.glob("*.toml")):
        assert main(["example", p.stem]) == 0
        assert capsys.readouterr().out == p.read_text()
    assert main(["example"]) == 0
    assert sorted(line.split()[0] for line in capsys.readouterr().out.splitlines()) == [
        "crazyflie", "point_mass", "response", "sequencing", "unrealizable"]


def test_an_unknown_example_suggests_one(capsys):
    assert main(["example", "sequence"]) == 2
    assert "no example named 'sequence' (did you mean 'sequencing'?)" in capsys.readouterr().err


def test_the_examples_are_package_data():
    from importlib.resources import files

    bundled = files("barrierplan").joinpath("examples")
    assert sorted(p.name for p in bundled.iterdir() if p.name.endswith(".toml")) == [
        "crazyflie.toml", "point_mass.toml", "response.toml", "sequencing.toml", "unrealizable.toml"]
    # examples/ at the checkout's root is the same folder (README and tests use it)
    assert EXAMPLES.resolve() == Path(str(bundled)).resolve()


def test_a_scenario_on_stdin(monkeypatch, capsys):
    import io

    from barrierplan.cli._common import load_scenario

    data = b"\xef\xbb\xbf" + (EXAMPLES / "response.toml").read_bytes()
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(data)))
    assert load_scenario("-") == sc_mod.load(EXAMPLES / "response.toml")
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(b"")))
    with pytest.raises(ScenarioError, match="stdin is empty"):
        load_scenario("-")


def test_copy_of_raw_is_untouched_by_loading():
    raw = _raw()
    before = copy.deepcopy(raw)
    sc_mod.from_dict(raw)
    assert raw == before
