"""Small scenarios and synthetic traces for the report's tests (no flight needed)."""

from __future__ import annotations

import tomllib
from types import SimpleNamespace

import numpy as np

from barrierplan import scenario as scenario_mod

#: A map with one region of every kind the figures must tell apart: an obstacle box, an
#: obstacle polytope (a wedge), a GF target, a region the mission names but does not ask to
#: visit infinitely often (F home), and a region the mission does not name at all.
MIXED_TOML = """
name = "mixed"
specification = "G !obstacle & GF t1 & F home"
duration = 20.0
[workspace]
lower = [0.0, 0.0, 0.0]
upper = [40.0, 30.0, 10.0]
[[regions]]
name = "o1"
lower = [10.0, 10.0, 0.0]
upper = [14.0, 20.0, 10.0]
labels = ["obstacle"]
[[regions]]
name = "wedge"
kind = "polytope"
labels = ["obstacle"]
A = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]
b = [-24.0, -4.0, 36.0, 0.0, 6.0]
[[regions]]
name = "t1"
lower = [30.0, 20.0, 2.0]
upper = [36.0, 26.0, 8.0]
[[regions]]
name = "home"
lower = [2.0, 22.0, 1.0]
upper = [8.0, 28.0, 4.0]
[[regions]]
name = "parking"
lower = [2.0, 2.0, 0.0]
upper = [6.0, 6.0, 3.0]
[start]
position = [5.0, 12.0, 5.0]
[disturbance]
bound = 30.0
[[disturbance.wind]]
kind = "gust"
start = 5.0
end = 12.0
direction = [-1.0, 0.0, 0.0]
amplitude = 30.0
rise = 1.0
"""


def mixed_scenario(**changes):
    raw = tomllib.loads(MIXED_TOML)
    raw.update(changes)
    return scenario_mod.from_dict(raw, source="mixed")


def paper_scenario():
    return scenario_mod.builtin()


def synthetic_trace(n=2001, duration=20.0, *, h0_floor=0.0143, start=(5.0, 12.0, 5.0),
                    end=(33.0, 23.0, 5.0), dip_at=0.37, seed=0, active_every=7):
    """A made-up flight with the arrays of docs/formats.md's trace.npz.

    h0 stays between ``h0_floor`` (reached exactly once, at fraction ``dip_at`` of the flight)
    and 3.8; the filter is "active" on every ``active_every``-th sample.
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)
    s = (t / duration)[:, None]
    ref = (1 - s) * np.asarray(start) + s * np.asarray(end)
    pos = ref + 0.2 * np.sin(np.stack([t, 1.3 * t, 0.7 * t], axis=1))
    h0 = 3.8 - 0.5 * np.sin(t) ** 2
    k = int(round(dip_at * (n - 1)))
    h0[k] = h0_floor
    h0[max(k - 1, 0)] = h0_floor + 0.3
    h1 = 5.7 - 0.4 * np.cos(t)
    un = np.tile([49.05, 0.0, 0.0, 0.0], (n, 1)) + 0.01 * rng.standard_normal((n, 4))
    u = un.copy()
    status = np.zeros(n, np.int32)
    status[::active_every] = 1
    u[status == 1, 0] += 0.5
    d = np.zeros((n, 3))
    d[(t > 5) & (t < 12), 0] = -30.0
    mode = np.minimum((t // 5).astype(np.int32), 3)
    return SimpleNamespace(
        t=t, position=pos, velocity=np.zeros((n, 3)), euler=np.zeros((n, 3)), omega=np.zeros((n, 3)),
        reference=ref, h0=h0, h1=h1, u_nominal=un, u=u, disturbance=d, abstract_state=mode,
        filter_status=status, slack=np.zeros(n))


def nominal_of(trace, low=-5.2):
    """The "nominal tracker alone" flight: the same path pushed out, h0 down to ``low``."""
    h0 = np.asarray(trace.h0).copy()
    h0[len(h0) // 3: len(h0) // 2] = low
    return SimpleNamespace(**{**vars(trace), "h0": h0,
                              "position": np.asarray(trace.position) + [0.0, 2.5, 0.0]})
