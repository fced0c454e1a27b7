"""Chunks, reductions, streaming, resume, reproducibility, and Dask against local."""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest
from campaign_helpers import CHUNK, REGIONS, assert_same_columns, flight, spec

from barrierplan.barriers.quadrotor import h0_numpy
from barrierplan.scenario import RegionConfig
from barrierplan.simulation import campaign as C
from barrierplan.simulation.simulate import simulate_batch, stack


@pytest.fixture(scope="module")
def fl():
    return flight()


@pytest.fixture(scope="module")
def local_run(fl, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    return C.run_campaign(fl, spec(), out), out


def _inside(pos, r):
    if r.kind == "box":
        return np.all((pos >= np.asarray(r.lower)) & (pos <= np.asarray(r.upper)), axis=-1)
    return np.all(pos @ np.asarray(r.A).T <= np.asarray(r.b), axis=-1)


def test_reductions_agree_with_the_full_traces(fl):
    """Every per-run number, folded in as the loop flies, is recomputed from the full trace in NumPy."""
    runs = C.draw_runs(spec(), fl, range(CHUNK))
    cols = C.fly_chunk(fl, runs, pad_to=CHUNK)
    tr = simulate_batch(fl.loop, fl.supervisor, stack([r.wind.model(fl.bound) for r in runs]),
                        np.array([r.x0 for r in runs]), fl.duration)
    # The worst runs are re-flown from their stored draws: the very same flights.
    again = C.fly_traces(fl, [C.RunDraw.from_columns(cols, i) for i in range(CHUNK)])
    assert np.array_equal(again.h0, tr.h0) and np.array_equal(again.position, tr.position)
    for i in range(CHUNK):
        pos = tr.position[i]
        assert cols["samples"][i] == len(pos)
        assert cols["final_h0"][i] == tr.h0[i][-1]
        assert cols["faults"][i] == np.sum(tr.abstract_state[i] < 0)
        active = np.max(np.abs(tr.u[i] - tr.u_nominal[i]), axis=1) > 1e-9
        assert abs(cols["barrier_active_fraction"][i] - active.mean()) <= 1e-12
        h0 = h0_numpy(pos, tr.euler[i], tr.reference[i], fl.loop.barrier)
        np.testing.assert_allclose(h0, tr.h0[i], atol=1e-12)  # the logged h0 is eq. (13)
        assert cols["min_h0"][i] == tr.h0[i].min()
        assert cols["t_min_h0"][i] == tr.t[i][np.argmin(tr.h0[i])]
        assert cols["min_h1"][i] == tr.h1[i].min()
        np.testing.assert_allclose(cols["max_deviation"][i],
                                   np.linalg.norm(pos - tr.reference[i], axis=1).max(), rtol=1e-14)
        masks = np.array([_inside(pos, r) for r in REGIONS])  # (R, N)
        assert cols["region_samples"][i].tolist() == masks.sum(axis=1).tolist()
        assert cols["obstacle_samples"][i] == masks[0].sum()
        for p, name in enumerate(fl.regions.propositions):
            m = np.any([masks[k] for k, r in enumerate(REGIONS) if name in r.labels], axis=0)
            assert cols["entries"][i][p] == int(m[0] + np.sum(np.diff(m.astype(int)) == 1)), name
        gap = np.maximum(np.maximum(np.asarray(REGIONS[0].lower) - pos, pos - np.asarray(REGIONS[0].upper)), 0)
        np.testing.assert_allclose(cols["clearance"][i], np.linalg.norm(gap, axis=1).min(), rtol=1e-12)
        st = tr.filter_status[i]
        assert cols["status_counts"][i].tolist() == [int(np.sum(st == s)) for s in range(4)]
        assert cols["status_other"][i] == 0 and cols["status_counts"][i].sum() == len(st)
        assert cols["max_slack"][i] == tr.slack[i].max()
        assert cols["max_disturbance"][i] == np.abs(tr.disturbance[i]).max()
        assert bool(cols["all_finite"][i])
        # The observed-label word: every change of (label set, mode), nothing else.
        letters = [frozenset(lab for k, r in enumerate(REGIONS) if masks[k, n] for lab in r.labels)
                   for n in range(len(pos))]
        mode = tr.abstract_state[i]
        change = [0] + [n for n in range(1, len(pos)) if letters[n] != letters[n - 1] or mode[n] != mode[n - 1]]
        word, modes, samples = C.observed_word(cols, i, fl.regions)
        assert samples.tolist() == change
        assert word == [letters[n] for n in change]
        assert modes.tolist() == [int(mode[n]) for n in change]
        # Expanded back, it is the per-sample sequence; the sample times are i dt exactly.
        full_letters, full_modes = C.expanded_word(cols, i, fl.regions)
        assert full_letters == letters and full_modes.tolist() == mode.tolist()
        t = (np.arange(len(pos)) * fl.loop.timing.log_every).astype(float) * fl.loop.timing.dt
        assert np.array_equal(t, tr.t[i])
    # The draws really exercise the regions: some run visits t1 or the polytope t2.
    assert cols["region_samples"][:, 1:].sum() > 0
    # A word longer than its capacity keeps its first events and counts them all (an overflow).
    assert cols["n_events"].max() > 2
    small = C.fly_chunk(dataclasses.replace(fl, max_events=2), runs, pad_to=CHUNK)
    assert small["n_events"].tolist() == cols["n_events"].tolist()
    for k in ("ev_sample", "ev_bits", "ev_mode"):
        assert np.array_equal(small[k], cols[k][:, :2]), k
    assert np.array_equal(small["min_h0"], cols["min_h0"])


def test_chunks_are_streamed_and_reproducible_bit_for_bit(fl, local_run, tmp_path):
    first, out = local_run
    assert first.complete and first.chunks_flown == 3
    assert sorted(p.name for p in (out / "runs.parquet").iterdir()) == [
        "chunk-00000.parquet", "chunk-00001.parquet", "chunk-00002.parquet"]
    assert first.columns["run"].tolist() == list(range(2 * CHUNK + 1))
    again = C.run_campaign(fl, spec(), tmp_path)
    assert_same_columns(first.columns, again.columns)
    other = C.run_campaign(fl, spec(seed=8, runs=CHUNK), tmp_path / "other")
    assert not np.array_equal(other.columns["min_h0"], first.columns["min_h0"][:CHUNK])


def test_an_interrupted_campaign_resumes_without_losing_a_run(fl, local_run, tmp_path):
    first, _ = local_run
    none = C.run_campaign(fl, spec(), tmp_path, C.Execution(time_limit=1e-9))  # out of time at once
    assert none.chunks_flown == 0 and not none.complete and none.columns == {}
    part = C.run_campaign(fl, spec(), tmp_path, C.Execution(stop_after=1))
    assert not part.complete and part.chunks_flown == 1 and len(part.columns["run"]) == CHUNK
    with pytest.raises(C.CampaignError, match="--resume"):
        C.run_campaign(fl, spec(), tmp_path)
    with pytest.raises(C.CampaignError, match="another campaign.*seed"):
        C.run_campaign(fl, spec(seed=99), tmp_path, C.Execution(resume=True))
    # A chunk that was being written when the process died leaves only a .tmp file: ignored.
    (tmp_path / "runs.parquet" / "chunk-00001.parquet.tmp").write_bytes(b"partial")
    rest = C.run_campaign(fl, spec(), tmp_path, C.Execution(resume=True))
    assert rest.complete and rest.chunks_resumed == 1 and rest.chunks_flown == 2
    assert_same_columns(first.columns, rest.columns)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["runs"] == 2 * CHUNK + 1 and manifest["flight"] == fl.fingerprint()


def test_npz_store_holds_the_same_columns_as_parquet(fl, local_run, tmp_path):
    first, _ = local_run
    store = C.RunStore(tmp_path, fmt="npz")
    sub = {k: v[:CHUNK] for k, v in first.columns.items()}
    store.write(0, sub)
    assert store.done() == {0} and (tmp_path / "runs.npz" / "chunk-00000.npz").exists()
    assert_same_columns(sub, store.read())
    assert C.RunStore(tmp_path).fmt == "npz"  # an existing folder keeps its format
    with pytest.raises(C.CampaignError, match="unknown run store format"):
        C.RunStore(tmp_path, fmt="csv")


@pytest.mark.slow
def test_dask_local_cluster_matches_local_bit_for_bit(fl, local_run, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    first, _ = local_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, distributed.Client(cluster) as client:
        held = []  # the chunk futures the client still holds each time a chunk is recorded

        async def settled():
            pass

        def progress(done, total):
            # Future.release() only queues its decref on the client's event loop; running a
            # no-op there first lets every release queued before it take effect (FIFO)
            client.sync(settled)
            held.append([k for k in client.futures if str(k).startswith("chunk-")])

        res = C.run_campaign(fl, spec(), tmp_path, C.Execution(executor="dask", client=client,
                                                                progress=progress))
        assert res.complete and res.chunks_flown == 3 and res.executor == "dask"
        assert len(set(client.run(os.getpid).values())) == 2  # two worker processes
        # a stored chunk is released: its result does not stay in a worker's memory
        assert [len(h) for h in held[-3:]] == [2, 1, 0], held
    assert_same_columns(first.columns, res.columns)


@pytest.mark.slow
def test_local_worker_processes_match_one_process_bit_for_bit(fl, local_run, tmp_path):
    first, _ = local_run
    res = C.run_campaign(fl, spec(), tmp_path, C.Execution(workers=2))
    assert res.complete and res.chunks_flown == 3 and res.executor == "local"
    assert len({pid for pid, _, _ in res.chunk_times} - {os.getpid()}) == 2  # two spawned workers
    assert_same_columns(first.columns, res.columns)
    with pytest.raises(C.CampaignError, match="workers must be a positive integer"):
        C.run_campaign(fl, spec(), tmp_path / "w0", C.Execution(workers=0))


def test_unknown_executor_is_rejected(fl, tmp_path):
    with pytest.raises(C.CampaignError, match="--executor"):
        C.run_campaign(fl, spec(runs=1), tmp_path, C.Execution(executor="spark"))


def test_the_steady_rate_is_one_wall_interval_after_every_process_compiled():
    # two processes: A compiles until t = 4, B until t = 6; after t = 6 chunks of 8 runs finish
    # at 7, 8, 9 and 10 s: 32 runs in 4 s = 8 runs/s (adding per-process rates would say more)
    stamps = ((4.0, 8), (6.0, 8), (7.0, 8), (8.0, 8), (9.0, 8), (10.0, 8))
    pids = (("A", 8, 4.0), ("B", 8, 6.0), ("A", 8, 3.0), ("B", 8, 2.0), ("A", 8, 2.0), ("B", 8, 2.0))
    run = C.ChunksResult(columns={}, chunks_flown=6, chunks_resumed=0, wall_s=10.0, fly_s=10.0,
                        executor="local", complete=True, finished_at=stamps, chunk_times=pids)
    assert run.steady_runs_per_s == pytest.approx(8.0)
    one = C.ChunksResult(columns={}, chunks_flown=1, chunks_resumed=0, wall_s=4.0, fly_s=4.0,
                        executor="local", complete=True, finished_at=stamps[:1],
                        chunk_times=pids[:1])
    assert one.steady_runs_per_s is None


def test_ctrl_c_stops_after_the_flying_chunk_and_keeps_what_finished(tmp_path):
    # A real SIGINT, sent to the campaign's own process after its first chunk: the campaign
    # stops (it no longer depends on where Python raises KeyboardInterrupt), keeps the
    # finished chunk, says so, and --resume continues from it.
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {str(os.path.dirname(__file__))!r})
        from campaign_helpers import flight, spec
        from barrierplan.simulation import campaign as C
        def progress(done, total):
            if done:
                os.kill(os.getpid(), signal.SIGINT)
        try:
            C.run_campaign(flight(), spec(), {str(tmp_path)!r}, C.Execution(progress=progress))
        except KeyboardInterrupt as exc:
            print("INTERRUPTED", exc)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=600)
    assert "INTERRUPTED campaign interrupted: 1 of 3 chunks" in out.stdout, out.stdout + out.stderr
    rest = C.run_campaign(flight(), spec(), tmp_path, C.Execution(resume=True))
    assert rest.complete and rest.chunks_resumed == 1 and rest.chunks_flown == 2


def test_progress_on_a_log_is_lines_not_a_carriage_return_bar():
    import io

    from barrierplan import evidence

    log = io.StringIO()  # not a terminal
    show = evidence._progress_bar(log)
    for done in range(0, 101, 5):
        show(done, 100)
    text = log.getvalue()
    assert "\r" not in text and text.count("\n") == 11 and "100/100 runs flown" in text


def test_a_dask_shutdown_that_times_out_is_a_warning_not_an_error():
    # At a load of 20 a LocalCluster flew every chunk, then timed out closing: the campaign
    # is complete on disk, so the shutdown must not become "internal error: TimeoutError".
    class Slow:
        def close(self):
            raise TimeoutError("timed out after 10 s")

    with pytest.warns(UserWarning, match="did not close cleanly.*chunks are stored"):
        C._close_quietly(Slow())


def test_a_chunk_is_flown_in_sub_batches_with_its_event_columns_cut_to_the_longest_word(fl, monkeypatch):
    """Memory must not grow with --chunk: the event columns are as wide as the longest word, not max_events."""
    runs = C.draw_runs(spec(), fl, range(CHUNK))
    whole = C.fly_chunk(fl, runs, pad_to=CHUNK)
    assert whole["ev_sample"].shape[1] == max(1, whole["n_events"].max()) < fl.max_events
    monkeypatch.setattr(C, "SUB_BATCH", 2)  # CHUNK runs in calls of 2, each cut to its own longest word
    split = C.fly_chunk(fl, runs, pad_to=CHUNK)
    assert_same_columns(whole, split)


@pytest.mark.slow
def test_two_campaign_clusters_at_once_start_without_a_warning():
    """Our LocalCluster takes a free port for its dashboard: a second one beside it says nothing."""
    pytest.importorskip("dask.distributed")
    import warnings

    with C.dask_local_cluster(1), warnings.catch_warnings():
        warnings.simplefilter("error")
        with C.dask_local_cluster(1) as second:
            assert second.scheduler_address


def test_drawing_a_chunk_compiles_nothing_once_the_first_is_drawn(fl):
    """A worker draws every chunk it flies: the hybrid controller's eager step compiled (and kept) anew each time."""
    import io
    import logging

    from barrierplan._jax import jax
    from barrierplan.controllers.hybrid import build_supervisor

    region = RegionConfig(name="a", kind="box", labels=("a",), lower=(0.0, 0.0, 0.0), upper=(20.0, 10.0, 10.0))
    system = {"states": ["s0", "s1"], "inputs": ["u"], "transitions": [["s0", "u", "s1"], ["s1", "u", "s0"]],
              "labels": {"s0": [["a"]], "s1": [["a"]]}, "initial": ["s0"]}
    policy = {"memory": ["m"], "initial_memory": "m", "decide": [["m", "s0", "u", "m"], ["m", "s1", "u", "m"]],
              "observe": [["m", ["a"], "m"]]}
    legs = {"r_from": np.array([[5.0, 5.0, 5.0], [9.0, 5.0, 5.0]]),
            "r_to": np.array([[9.0, 5.0, 5.0], [5.0, 5.0, 5.0]]), "duration": np.array([3.0, 3.0])}
    sup, _ = build_supervisor(system, legs, policy, [region])
    hybrid = dataclasses.replace(fl, supervisor=sup, regions=C.RegionTable.from_regions([region]),
                                 obstacles=(False,))
    C.draw_runs(spec(), hybrid, range(CHUNK))
    log, handler = logging.getLogger("jax"), logging.StreamHandler(io.StringIO())
    log.addHandler(handler)  # jax's loggers do not reach pytest's capture
    try:
        with jax.log_compiles():
            C.draw_runs(spec(), hybrid, range(CHUNK, 2 * CHUNK))
    finally:
        log.removeHandler(handler)
    assert "Compiling" not in handler.stream.getvalue(), handler.stream.getvalue()[:400]


def test_released_loops_are_dropped_and_the_next_flight_is_the_same(fl):
    # The campaign's checks release the loops they flew once (simulate.release_compiled):
    # nothing compiled is kept, and a loop flown after the release flies the same runs.
    from barrierplan.simulation import simulate as S

    runs = C.draw_runs(spec(), fl, range(CHUNK))
    before = C.fly_chunk(fl, runs)
    assert S._COMPILED
    S.release_compiled()
    assert not S._COMPILED
    assert_same_columns(before, C.fly_chunk(fl, runs))
