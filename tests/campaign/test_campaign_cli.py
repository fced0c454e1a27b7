"""`barrierplan campaign`: options, exit codes, campaign.json, resume, replay of the worst case."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from barrierplan.cli import main

SMALL = str(Path(__file__).parent / "data" / "small.toml")


@pytest.mark.parametrize("argv,msg", [
    (["campaign", "--runs", "0"], "--runs must be >= 1"),
    (["campaign", "--runs", "2", "--chunk", "0"], "--chunk must be >= 1"),
    (["campaign", "--runs", "2", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --executor dask"),
    (["campaign", "--runs", "2", "--seed", "-3"], "--seed must be >= 0"),
    (["campaign", "--runs", "2", "--workers", "0"], "--workers must be >= 1"),
])
def test_bad_options_exit_2_with_a_message(argv, msg, capsys):
    assert main(argv) == 2
    assert msg in capsys.readouterr().err


def test_runs_is_required_and_wind_is_checked(capsys):
    with pytest.raises(SystemExit) as e:
        main(["campaign"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["campaign", "--runs", "2", "--wind", "gale"])
    assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_a_large_chunk_of_long_flights_is_not_refused_for_trace_memory(monkeypatch, capsys, tmp_path):
    """Chunks keep no traces: 1024 runs x 3000 s per chunk reach the campaign (stopped here)."""
    from barrierplan import evidence
    from barrierplan.errors import ScenarioError

    def stop(*a, **k):
        raise ScenarioError("stopped by the test")

    monkeypatch.setattr(evidence, "campaign", stop)
    argv = ["campaign", "--runs", "4096", "--chunk", "1024", "--duration", "3000", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "stopped by the test" in err and "GiB" not in err


def test_an_unreachable_scheduler_is_a_clear_error(capsys, tmp_path):
    pytest.importorskip("dask.distributed")
    from campaign_helpers import flight, spec

    from barrierplan.simulation import campaign as C

    with pytest.raises(C.CampaignError, match="cannot reach the Dask scheduler"):
        C.run_campaign(flight(), spec(runs=1), tmp_path,
                       C.Execution(executor="dask", scheduler="tcp://127.0.0.1:9",
                                   connect_timeout=1.0))


@pytest.mark.slow
def test_campaign_exit_code_is_the_conjunction_of_its_checks_and_resume_reuses_runs(tmp_path, capsys):
    out = tmp_path / "c"
    argv = ["campaign", SMALL, "--runs", "4", "--chunk", "2", "--out", str(out), "--wind", "random",
            "--no-progress"]
    code = main(argv)
    err = capsys.readouterr()
    assert "4/4 runs of 24 s" in err.out and "closed-loop steps/s" in err.out
    s = json.loads((out / "campaign.json").read_text())
    assert s["runs"] == 4 and s["complete"] and s["families"] == {"random": 4}
    assert s["qp"]["accounted"] and sum(s["qp"]["status_counts"].values()) == s["qp"]["samples"]
    assert "falsification" not in s  # random winds only
    assert (out / "figures" / "campaign.png").exists()
    # The exit code is the conjunction of the checks, and each failed check is on stderr.
    failed = [k for k, c in s["checks"].items() if not c["ok"]]
    assert code == (2 if failed else 0) and s["ok"] == (not failed)
    assert all(f"check failed: {k}" in err.err for k in failed)
    if not failed:
        assert s["obstacle_hits"]["samples"] == 0 and s["nonfinite_runs"] == 0
        assert s["mission"]["holds"] == 4
        assert s["min_h0"]["value"] >= -s["integration_error"]["error_bound"] - 1e-9
    else:  # a failure names its runs, so it can be replayed
        assert s["mission"]["violations"] == len(s["mission"]["violating_runs"]) or "mission" not in failed
    # Resume a finished campaign: nothing is flown again, the statistics are the same.
    assert main(argv + ["--resume"]) == code
    s2 = json.loads((out / "campaign.json").read_text())
    assert s2["min_h0"] == s["min_h0"] and s2["timing"]["chunks_flown_now"] == 0
    # Without --resume an existing campaign is never overwritten.
    capsys.readouterr()
    assert main(argv) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.slow
def test_worst_case_campaign_verdict_follows_the_numbers_and_replays(tmp_path, capsys):
    out = tmp_path / "w"
    code = main(["campaign", SMALL, "--runs", "2", "--chunk", "2", "--out", str(out), "--wind",
                 "worst-case", "--falsify", "4", "--falsify-horizon", "6", "--no-progress"])
    s = json.loads((out / "campaign.json").read_text())
    ie = s["integration_error"]
    assert {"min_h0_dt_half", "min_h0_control_period_half", "error_bound"} <= set(ie)
    # Exit 0 exactly when every check holds; a dip below 0 beyond the integration error is
    # never excused (a finding about the controller, reported with its numbers).
    assert (code == 0) == all(c["ok"] for c in s["checks"].values())
    if s["min_h0"]["value"] < -ie["error_bound"] - 1e-9:
        assert code == 2 and not s["checks"]["min_h0_nonnegative"]["ok"]
        assert "min_h0_nonnegative" in capsys.readouterr().err
    f = s["falsification"]
    assert f["evaluations"] == 4 and f["horizon_s"] == 6
    assert (out / "worst_case" / "summary.json").exists()
    replay = json.loads((out / "worst_case" / "summary.json").read_text())
    assert replay["simulated_time_s"] == pytest.approx(24.0)
    assert f["replay"]["spec_holds_on_trace"] == replay["spec_holds_on_trace"]


@pytest.mark.slow
def test_a_short_smoke_campaign_can_ask_for_safety_only(tmp_path, capsys):
    # 3 s flights cannot close the mission's cycle: all checks fail on "too short", safety
    # only does not (the mission's check is reported, not counted)
    base = ["campaign", SMALL, "--runs", "2", "--chunk", "2", "--duration", "3", "--wind", "random",
            "--no-progress"]
    assert main(base + ["--out", str(tmp_path / "all")]) == 2
    assert "too short to close the policy's cycle" in capsys.readouterr().err
    assert main(base + ["--out", str(tmp_path / "safe"), "--checks", "safety"]) == 0
    s = json.loads((tmp_path / "safe" / "campaign.json").read_text())
    assert s["checks_asked"] == "safety" and s["ok"] is True
    mission = s["checks"]["mission_on_observed_labels"]
    assert mission["ok"] is False and mission["counted"] is False
    assert all(c["ok"] for k, c in s["checks"].items() if c.get("counted", True))
