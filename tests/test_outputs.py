"""Output folders (barrierplan.outputs) and the checks the CLI makes before any work."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from barrierplan import outputs
from barrierplan.cli import main
from barrierplan.outputs import MARKER, OutputError, prepare

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture
def no_work(monkeypatch):
    """Planning and flying fail the test: the checks under test must come before them."""
    from barrierplan import evidence, pipeline

    def forbidden(*a, **k):
        raise AssertionError("planned or flew before the check")

    for mod, name in ((pipeline, "run"), (pipeline, "plan"), (pipeline, "fly"), (evidence, "campaign")):
        monkeypatch.setattr(mod, name, forbidden)


def _write(folder: Path, names, command=None):
    folder.mkdir(parents=True, exist_ok=True)
    for n in names:
        p = folder / n
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("old")
    if command:
        (folder / MARKER).write_text(json.dumps({"command": command}))


# ----------------------------------------------------------------------------- prepare


def test_out_naming_a_file_is_refused(tmp_path):
    f = tmp_path / "report.txt"
    f.write_text("mine")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        prepare(f, "run")
    assert f.read_text() == "mine"


def test_out_under_a_file_is_refused(tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("mine")
    with pytest.raises(OutputError, match="which is a file"):
        outputs.check(f / "sub" / "dir", "run")


def test_check_changes_nothing(tmp_path):
    d = tmp_path / "o"
    _write(d, ["policy.json", "figures/plan.png"], command="run")
    before = sorted(p.relative_to(d).as_posix() for p in d.rglob("*"))
    assert outputs.check(d, "fly") == [d / "figures", d / "policy.json"]
    assert sorted(p.relative_to(d).as_posix() for p in d.rglob("*")) == before
    assert outputs.check(tmp_path / "new", "fly") == [] and not (tmp_path / "new").exists()


def test_a_foreign_non_empty_folder_is_refused_unless_forced(tmp_path):
    d = tmp_path / "thesis"
    _write(d, ["chapter1.tex", "summary.json"])
    with pytest.raises(OutputError, match="did not write.*--force"):
        prepare(d, "fly")
    prepare(d, "fly", force=True)  # forced: written beside the rest, nothing deleted
    assert (d / "chapter1.tex").read_text() == "old" and (d / "summary.json").read_text() == "old"
    assert json.loads((d / MARKER).read_text())["command"] == "fly"


def test_new_and_empty_folders_get_the_marker(tmp_path):
    for d in (tmp_path / "a" / "b", tmp_path / "empty"):
        if d.name == "empty":
            d.mkdir()
        prepare(d, "run")
        assert json.loads((d / MARKER).read_text()) == {
            "tool": "barrierplan", "command": "run", "version": __import__("barrierplan").__version__}


def test_reusing_our_folder_clears_the_stale_files_of_another_command(tmp_path):
    d = tmp_path / "o"
    _write(d, ["summary.json", "trace.npz", "policy.json", "abstraction.json", "report.html",
               "figures/plan.png", "figures/trajectory.png", "notes.txt"], command="run")
    prepare(d, "fly")
    left = sorted(p.relative_to(d).as_posix() for p in d.rglob("*"))
    assert left == [MARKER, "notes.txt"]  # the user's own file stays
    assert json.loads((d / MARKER).read_text())["command"] == "fly"


def test_a_folder_written_before_the_marker_is_recognised(tmp_path):
    d = tmp_path / "legacy"
    d.mkdir()
    (d / "summary.json").write_text(json.dumps({"command": "run", "realizable": True}))
    (d / "policy.json").write_text("{}")
    prepare(d, "fly")
    assert not (d / "policy.json").exists() and not (d / "summary.json").exists()


def test_a_campaigns_finished_runs_are_kept_unless_forced(tmp_path):
    d = tmp_path / "c"
    _write(d, ["runs.parquet/chunk-00000.parquet", "manifest.json", "campaign.json",
               "summary.json"], command="campaign")
    with pytest.raises(OutputError, match="--resume"):
        prepare(d, "campaign")
    with pytest.raises(OutputError, match="finished runs"):
        prepare(d, "run")
    prepare(d, "campaign", resume=True)
    assert (d / "runs.parquet" / "chunk-00000.parquet").exists() and (d / "manifest.json").exists()
    assert not (d / "summary.json").exists() and not (d / "campaign.json").exists()
    prepare(d, "campaign", force=True)
    assert not (d / "runs.parquet").exists()


def test_an_interrupted_campaign_without_marker_is_ours(tmp_path):
    d = tmp_path / "c"
    _write(d, ["runs.npz/chunk-00000.npz", "manifest.json"])
    prepare(d, "campaign", resume=True)
    assert (d / "runs.npz" / "chunk-00000.npz").exists()


def test_resume_into_a_run_folder_is_refused(tmp_path):
    d = tmp_path / "r"
    _write(d, ["summary.json"], command="run")
    with pytest.raises(OutputError, match="not by a campaign"):
        prepare(d, "campaign", resume=True)


# ----------------------------------------------------------------------------- names


@pytest.mark.parametrize("name,expected", [
    ("paper", "paper"), ("../../escape", "_.._escape"), ("/etc/passwd", "_etc_passwd"),
    ("..", "scenario"), (".hidden", "hidden"), ("-rf", "rf"), ("a b", "a_b"), ("", "scenario"),
    ("x" * 300, "x" * 100),
])
def test_default_out_stays_inside_out(tmp_path, name, expected):
    folder = outputs.default_out(name, root=tmp_path / "out")
    assert folder.name == expected
    assert folder.resolve().parent == (tmp_path / "out").resolve()


def test_an_escaping_scenario_name_is_refused_before_any_work(tmp_path, monkeypatch, capsys, no_work):
    monkeypatch.chdir(tmp_path)
    p = tmp_path / "s.toml"
    p.write_text((EXAMPLES / "response.toml").read_text().replace('name = "response"', 'name = "../../escape"'))
    assert main(["run", str(p)]) == 2
    err = capsys.readouterr().err
    assert "name '../../escape' cannot name an output folder" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == [p]


def test_run_no_barrier_defaults_beside_the_real_run(tmp_path, monkeypatch, capsys):
    from barrierplan import pipeline

    monkeypatch.chdir(tmp_path)
    seen = {}

    def fake_run(sc, *, use_barrier, **kw):
        seen["use_barrier"] = use_barrier
        return pipeline.CommandResult(exit_code=1, summary={
            "realizable": False, "diagnosis": {"kind": "budget", "message": "budget: stub"}})

    monkeypatch.setattr(pipeline, "run", fake_run)
    monkeypatch.setattr(pipeline, "write_outputs", lambda out, sc, o: seen.setdefault("out", out))
    assert main(["run", str(EXAMPLES / "response.toml"), "--no-barrier"]) == 1
    assert seen == {"use_barrier": False, "out": Path("out/response-no-barrier")}
    assert (tmp_path / "out" / "response-no-barrier" / MARKER).exists()
    assert "-> out/response-no-barrier" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["run", "--out", "FILE"],
    ["fly", "--waypoints", "5,5,5;25,8,6", "--out", "FILE"],
    ["campaign", "--runs", "2", "--out", "FILE"],
])
def test_cli_refuses_a_file_as_out_before_any_work(tmp_path, capsys, no_work, argv):
    f = tmp_path / "FILE"
    f.write_text("keep")
    assert main([str(f) if a == "FILE" else a for a in argv]) == 2
    err = capsys.readouterr().err
    assert "is a file, not a folder" in err and "Traceback" not in err
    assert f.read_text() == "keep"


def test_cli_refuses_a_foreign_folder_before_any_work(tmp_path, capsys, no_work):
    (tmp_path / "mine.txt").write_text("keep")
    assert main(["fly", "--waypoints", "5,5,5;25,8,6", "--out", str(tmp_path)]) == 2
    assert "--force" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the map


def test_run_refuses_a_polytope_map_before_planning(tmp_path, capsys, no_work):
    text = (EXAMPLES / "sequencing.toml").read_text().replace(
        'name = "o4"\nkind = "box"\nlower = [18.0, 0.0, 0.0]\nupper = [22.0, 10.0, 15.0]',
        'name = "o4"\nkind = "polytope"\nA = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], '
        '[0, 0, -1]]\nb = [22, -18, 10, 0, 15, 0]')
    assert 'kind = "polytope"' in text
    p = tmp_path / "poly.toml"
    p.write_text(text)
    assert main(["run", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "region 'o4' is a polytope" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()  # a refused run leaves no folder behind


# ----------------------------------------------------------------------------- sizes


def test_trace_estimate_is_samples_times_fields_times_8():
    from barrierplan.simulation.trace import FIELDS, Trace

    assert outputs.trace_fields() == sum(int(np.prod(s)) for s in FIELDS.values()) == 32
    n = outputs.trace_samples(2.0, 1e-3, 10)
    assert n == 201 and outputs.trace_bytes(2.0, 1e-3, 10) == 201 * 32 * 8
    tr = Trace(**{k: np.zeros((n, *s)) for k, s in FIELDS.items()})
    assert sum(getattr(tr, k).nbytes for k in FIELDS) <= outputs.trace_bytes(2.0, 1e-3, 10)


def test_a_trace_too_large_is_refused_with_the_numbers_and_the_fix():
    from barrierplan import scenario

    sc = scenario.builtin()
    assert outputs.check_trace_size(sc) == 30001 * 32 * 8
    with pytest.raises(OutputError) as info:
        outputs.check_trace_size(sc, 1e6)
    msg = str(info.value)
    assert "100,000,001 samples x 32 fields x 8 B = 23.8 GiB" in msg
    assert "at most 83,886 s" in msg and "log_every to 120" in msg


@pytest.mark.parametrize("argv,fragment", [
    (["run", "--duration", "1e6"], "2 x 100,000,001 samples"),
    (["run", "--duration", "1e6", "--no-barrier"], "100,000,001 samples"),
    (["fly", "--waypoints", "5,5,5;25,8,6", "--duration", "1e6"], "100,000,001 samples"),
    (["campaign", "--runs", "100", "--duration", "1e6"], "pass --falsify 0"),
])
def test_cli_refuses_a_trace_too_large_before_any_work(tmp_path, capsys, no_work, argv, fragment):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "GiB" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- extras


def test_rotorpy_missing_is_said_before_planning(monkeypatch, capsys, no_work, tmp_path):
    monkeypatch.setitem(sys.modules, "rotorpy", None)
    assert main(["run", "--plant", "rotorpy", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert 'pip install "barrierplan[rotorpy]"' in err and ".venv" not in err


def test_dask_missing_is_said_before_planning(monkeypatch, capsys, no_work, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(["campaign", "--runs", "2", "--executor", "dask", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--executor dask needs distributed" in err and 'pip install "barrierplan[campaign]"' in err


def test_campaign_says_which_fallback_it_uses(monkeypatch, capsys, tmp_path):
    from barrierplan import evidence
    from barrierplan.errors import ScenarioError

    def stop(*a, **k):
        raise ScenarioError("stopped by the test")

    monkeypatch.setattr(evidence, "campaign", stop)
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "cma", None)
    assert main(["campaign", "--runs", "2", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "warning: pyarrow is not installed: the runs are stored as .npz files" in err
    assert "warning: cma is not installed: the falsification uses random search" in err
    assert err.count('pip install "barrierplan[campaign]"') == 2
    # resuming Parquet runs without pyarrow cannot work: an error, before planning
    d = tmp_path / "p"
    _write(d, ["runs.parquet/chunk-00000.parquet", "manifest.json"], command="campaign")
    assert main(["campaign", "--runs", "2", "--out", str(d), "--resume"]) == 2
    assert "needs pyarrow" in capsys.readouterr().err


@pytest.mark.parametrize("argv,target", [
    (["run"], "run"),
    (["fly", "--waypoints", "5,5,5;9,5,5", "--duration", "5"], "fly"),
    (["campaign", "--runs", "2"], None),
])
def test_a_missing_plotly_is_said_before_any_work(monkeypatch, capsys, tmp_path, argv, target):
    from barrierplan import evidence, pipeline
    from barrierplan.errors import ScenarioError

    def stop(*a, **k):
        raise ScenarioError("stopped by the test")

    monkeypatch.setattr(pipeline if target else evidence, target or "campaign", stop)
    monkeypatch.setitem(sys.modules, "plotly", None)
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    warning = ('barrierplan: warning: plotly is not installed: report.html shows the static figures '
               'only, without the interactive view (pip install "barrierplan[report]" for it)\n')
    assert err.index(warning) < err.index("stopped by the test"), err
    assert err.count(warning) == 1
