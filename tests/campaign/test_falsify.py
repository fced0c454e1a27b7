"""Falsification finds worse winds than random sampling, stays inside D, and is reproducible."""

from __future__ import annotations

import numpy as np
import pytest
from campaign_helpers import CHUNK, flight

from barrierplan.simulation import campaign as C
from barrierplan.simulation.falsify import falsify, theta_to_wind


@pytest.fixture(scope="module")
def fl():
    return flight()


def _hover_runs(fl, winds):
    x0 = np.zeros(12)
    x0[:3] = (5.0, 5.0, 5.0)
    return [C.RunDraw(index=i, family="random", x0=tuple(x0), wind=w) for i, w in enumerate(winds)]


def test_cma_finds_a_worse_case_than_random_sampling(fl):
    pytest.importorskip("cma")
    budget = 4 * CHUNK
    res = falsify(fl, budget=budget, popsize=CHUNK, seed=0, method="cma")
    assert res.evaluations == budget and res.method.startswith("cma-es")
    assert list(res.history) == sorted(res.history, reverse=True)  # the incumbent only improves
    rng = np.random.default_rng(np.random.SeedSequence([0, 1]))
    winds = [C.draw_random_wind(rng, fl.bound, fl.duration) for _ in range(budget)]
    runs = _hover_runs(fl, winds)
    random_min = min(C.fly_chunk(fl, runs[k:k + CHUNK], pad_to=CHUNK)["min_h0"].min()
                     for k in range(0, budget, CHUNK))
    assert res.min_h0 < random_min
    # The worst case replays: its wind flown again gives the same min h0.
    again = C.fly_chunk(fl, _hover_runs(fl, [res.wind]), pad_to=CHUNK)
    assert again["min_h0"][0] == pytest.approx(res.min_h0, abs=1e-12)
    assert res.wind.peak <= fl.bound + 1e-12


def test_random_search_with_refinement_is_seeded(fl):
    a = falsify(fl, budget=2 * CHUNK, popsize=CHUNK, seed=3, method="random")
    b = falsify(fl, budget=2 * CHUNK, popsize=CHUNK, seed=3, method="random")
    assert a.min_h0 == b.min_h0 and a.theta == b.theta
    assert a.wind == theta_to_wind(a.theta, fl.bound, fl.duration, 0)
    assert {p["kind"] for p in a.wind.profiles()} <= {"turbulence", "gust", "sinusoid", "constant", "worst_case"}


@pytest.mark.parametrize("kw,match", [(dict(method="nelder"), "method"), (dict(budget=1), "budget"),
                                      (dict(sigma0=2.0), "sigma0")])
def test_bad_falsification_options(fl, kw, match):
    with pytest.raises(C.CampaignError, match=match):
        falsify(fl, **kw)
