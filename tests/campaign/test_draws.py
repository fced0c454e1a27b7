"""Drawn runs: inside D, inside the initial barrier set, reproducible per run index."""

from __future__ import annotations

import numpy as np
import pytest
from campaign_helpers import flight

from barrierplan._jax import jax, jnp
from barrierplan.barriers.quadrotor import h0_numpy
from barrierplan.simulation import campaign as C
from barrierplan.simulation.falsify import DIM, theta_to_wind


@pytest.fixture(scope="module")
def fl():
    return flight()


@jax.jit
def _profile_sum(model, t, lgd):
    return jax.vmap(lambda s: sum(p.force(s, lgd) for p in model.profiles))(t)


def _unclipped_force(w: C.WindDraw, t: np.ndarray, lgd: np.ndarray) -> np.ndarray:
    """The sum of the profiles' forces at times t, without WindModel's clip to D."""
    return np.asarray(_profile_sum(w.model(30.0), jnp.asarray(t), jnp.asarray(lgd)))


def test_random_winds_stay_inside_D(fl):
    spec = C.DrawPlan(runs=60, seed=3, wind="random", chunk=4)
    runs = C.draw_runs(spec, fl, range(60))
    t = np.linspace(0.0, fl.duration + 300.0, 301)
    rng = np.random.default_rng(0)
    for r in runs:
        assert r.family == "random"
        assert r.wind.peak <= fl.bound + 1e-12
        f = _unclipped_force(r.wind, t, rng.normal(size=3))
        assert np.abs(f).max() <= fl.bound + 1e-9
    # The draws are not degenerate: amplitudes spread over the bound, several profiles used.
    peaks = np.array([r.wind.peak for r in runs])
    assert peaks.min() < 0.5 * fl.bound < peaks.max()


def test_worst_case_runs_fly_the_adversary_at_the_bound(fl):
    spec = C.DrawPlan(runs=6, seed=1, wind="both", chunk=4)
    runs = C.draw_runs(spec, fl, range(6))
    assert [r.family for r in runs] == ["random", "worst_case"] * 3
    for r in runs[1::2]:
        assert r.wind.worst_case_amplitude == fl.bound and r.wind.peak == fl.bound
        lgd = np.array([0.3, -2.0, 1e-3])
        assert np.asarray(r.wind.model(fl.bound).force(0.0, lgd)).tolist() == [-30.0, 30.0, -30.0]


def test_initial_states_hover_inside_the_initial_barrier_set(fl):
    spec = C.DrawPlan(runs=40, seed=5, wind="random", chunk=4, position_radius=0.9, tilt=0.3)
    runs = C.draw_runs(spec, fl, range(40))
    x0 = np.array([r.x0 for r in runs])
    r0 = np.tile([5.0, 5.0, 5.0], (len(runs), 1))
    h0 = h0_numpy(x0[:, :3], x0[:, 6:9], r0, fl.loop.barrier)
    assert (h0 >= 0).all()
    assert all(fl.barrier_values(x)[1] >= 0 for x in x0)
    assert np.all(x0[:, 3:6] == 0) and np.all(x0[:, 9:12] == 0)
    assert np.linalg.norm(x0[:, :3] - r0, axis=1).max() <= 0.9 * 2.0 + 1e-12
    assert np.ptp(x0[:, 0]) > 0.5  # offsets are really drawn


def test_run_draws_do_not_depend_on_chunking_or_order(fl):
    a = C.draw_runs(C.DrawPlan(runs=10, seed=9, chunk=3), fl, range(10))
    b = C.draw_runs(C.DrawPlan(runs=10, seed=9, chunk=5), fl, [7, 2])
    assert a[7] == b[0] and a[2] == b[1]
    c = C.draw_runs(C.DrawPlan(runs=10, seed=10, chunk=3), fl, [7])
    assert c[0] != a[7]


def test_wind_rows_round_trip_and_profiles_replay(fl):
    r = C.draw_run(C.DrawPlan(runs=1, seed=2, wind="random"), fl, 0)
    assert C.WindDraw.from_row(r.wind.to_row()) == r.wind
    kinds = {p["kind"] for p in r.wind.profiles()}
    assert kinds <= {"turbulence", "gust", "sinusoid", "constant"}
    for p in r.wind.profiles():
        assert p["amplitude"] > 0
        if p["kind"] == "gust":
            assert p["rise"] > 0 and 2 * p["rise"] <= p["end"] - p["start"]


def test_falsification_search_space_stays_inside_D():
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 60.0, 121)
    for theta in rng.uniform(-0.2, 1.2, (40, DIM)):
        w = theta_to_wind(theta, 30.0, 60.0, turbulence_seed=3)
        assert w.peak <= 30.0 + 1e-12
        assert np.abs(_unclipped_force(w, t, rng.normal(size=3))).max() <= 30.0 + 1e-9
    with pytest.raises(C.CampaignError, match="18 entries"):
        theta_to_wind(np.zeros(3), 30.0, 60.0)


@pytest.mark.parametrize("kw,match", [
    (dict(runs=0), "--runs"), (dict(runs=3, chunk=0), "--chunk"), (dict(runs=3, wind="gusty"), "--wind"),
    (dict(runs=3, seed=-1), "seed"), (dict(runs=3, position_radius=1.5), "position_radius"),
])
def test_bad_campaign_options_are_rejected(kw, match):
    with pytest.raises(C.CampaignError, match=match):
        C.DrawPlan(**kw)


def test_a_small_campaign_is_one_chunk_of_its_own_size():
    # a batch is never padded beyond the campaign (a 3-run campaign flies 3 runs, not 64)
    spec = C.DrawPlan(runs=3)
    assert spec.chunk == 3 and spec.n_chunks == 1 and list(spec.chunk_runs(0)) == [0, 1, 2]
    assert C.DrawPlan(runs=200).chunk == 64
