"""``[vehicle] model``: the loader builds the System, refuses keys of the other model, writes
back only its model's keys, and the quadrotor-only commands refuse another plant up front."""

import tomllib
from pathlib import Path

import pytest

from barrierplan import scenario as sc_mod
from barrierplan.cli import main
from barrierplan.controllers.plants import DoubleIntegratorSystem, QuadrotorSystem
from barrierplan.errors import ScenarioError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _point_mass():
    return tomllib.loads((EXAMPLES / "point_mass.toml").read_text())


def test_point_mass_builds_a_double_integrator():
    sc = sc_mod.load(EXAMPLES / "point_mass.toml")
    loop = sc.closed_loop()
    assert sc.vehicle.model == "double_integrator"
    assert isinstance(loop.plant, DoubleIntegratorSystem) and loop.filter.input_bounds is None
    assert (float(loop.plant.mass), float(loop.plant.kx), float(loop.plant.kv)) == (1.0, 2.0, 2.8)


def test_the_default_model_is_the_quadrotor():
    sc = sc_mod.builtin()
    assert sc.vehicle.model == "quadrotor" and isinstance(sc.closed_loop().plant, QuadrotorSystem)


def test_force_max_bounds_the_double_integrators_input():
    raw = _point_mass()
    raw["vehicle"]["force_max"] = 5.0
    loop = sc_mod.from_dict(raw).closed_loop()
    assert loop.filter.input_bounds.lower.tolist() == [-5.0] * 3
    assert loop.filter.input_bounds.upper.tolist() == [5.0] * 3


@pytest.mark.parametrize("section, key, value, model", [
    ("vehicle", "inertia", [0.01, 0.01, 0.01], "quadrotor"),
    ("vehicle", "gravity", 9.81, "quadrotor"),
    ("tracker", "kR", 4.0, "quadrotor"),
    ("filter", "thrust_max", 100.0, "quadrotor"),
    ("filter", "lambda_f", 2.0, "quadrotor"),
])
def test_quadrotor_keys_are_refused_for_a_double_integrator(section, key, value, model):
    raw = _point_mass()
    raw.setdefault(section, {})[key] = value
    with pytest.raises(ScenarioError, match=rf'\[{section}\] {key}: applies to vehicle.model = "{model}" only'):
        sc_mod.from_dict(raw)


def test_force_max_is_refused_for_a_quadrotor():
    raw = tomllib.loads(sc_mod.BUILTIN_TOML)
    raw["vehicle"]["force_max"] = 5.0
    with pytest.raises(ScenarioError, match=r'force_max: applies to vehicle.model = "double_integrator"'):
        sc_mod.from_dict(raw)


def test_an_unknown_model_suggests_one():
    raw = _point_mass()
    raw["vehicle"]["model"] = "double-integrator"
    with pytest.raises(ScenarioError, match=r"vehicle.model must be one of double_integrator, quadrotor, "
                       r"got 'double-integrator' \(did you mean 'double_integrator'\?\)"):
        sc_mod.from_dict(raw)


@pytest.mark.parametrize("source", ["point_mass", "builtin"])
def test_written_scenarios_load_back_the_same(source):
    sc = sc_mod.builtin() if source == "builtin" else sc_mod.load(EXAMPLES / "point_mass.toml")
    again = sc_mod.loads(sc_mod.dumps(sc))
    assert again == sc
    written = tomllib.loads(sc_mod.dumps(sc))
    assert written["vehicle"]["model"] == sc.vehicle.model
    if sc.vehicle.model == "double_integrator":
        assert "inertia" not in written["vehicle"] and "kR" not in written["tracker"]
        assert "thrust_max" not in written["filter"]
    else:
        assert "force_max" not in written["vehicle"]


def test_the_schema_names_the_models():
    props = sc_mod.json_schema()["properties"]["vehicle"]["properties"]
    assert props["model"]["enum"] == ["quadrotor", "double_integrator"]
    assert props["force_max"]["exclusiveMinimum"] == 0


@pytest.mark.parametrize("args", [["campaign", "--runs", "2"], ["run", "--plant", "rotorpy"]])
def test_quadrotor_only_commands_refuse_the_double_integrator(args, tmp_path, capsys):
    code = main([args[0], str(EXAMPLES / "point_mass.toml"), *args[1:], "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert 'flies the quadrotor only' in err and '"double_integrator"' in err
    assert not (tmp_path / "o").exists()
