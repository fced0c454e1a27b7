"""The hybrid controller (Theorem 1) against a plain-Python reading of its rules, on random tables and label sequences."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan.controllers.hybrid import build_supervisor


@dataclass(frozen=True)
class Box:
    lower: tuple
    upper: tuple
    labels: tuple
    kind: str = "box"


BOXES = [Box((0, 0, 0), (4, 4, 4), ("a",)), Box((10, 0, 0), (14, 4, 4), ("b",)),
         Box((3, 3, 3), (12, 4, 4), ("c",)), Box((20, 20, 0), (24, 24, 4), ("obstacle",))]
# points inside: only a; only b; a and c; b and c; only c; the obstacle; nothing
POINTS = np.array([(1, 1, 1), (13, 1, 1), (3.5, 3.5, 3.5), (11, 3.5, 3.5), (7, 3.5, 3.5), (22, 22, 2),
                   (30, 30, 10)], float)
PROPS = sorted({p for b in BOXES for p in b.labels})


def labels_at(r):
    return frozenset(p for b in BOXES if all(b.lower[i] <= r[i] <= b.upper[i] for i in range(3)) for p in b.labels)


ALL_SETS = sorted({labels_at(r) for r in POINTS}, key=sorted)


def random_tables(rng, n_states=6, n_inputs=3, n_memory=3, gaps=0.1):
    states = [f"s{i}" for i in range(n_states)]
    inputs = [f"u{i}" for i in range(n_inputs)]
    memory = [f"m{i}" for i in range(n_memory)]
    transitions = [[s, u, states[rng.integers(n_states)]] for s in states for u in inputs if rng.random() > gaps]
    labels = {s: [sorted(ls) for ls in ALL_SETS if rng.random() > 2 * gaps] or [[]] for s in states}
    system = {"states": states, "inputs": inputs, "transitions": transitions, "labels": labels,
              "initial": [states[0]]}
    decide = [[m, s, inputs[rng.integers(n_inputs)], memory[rng.integers(n_memory)]]
              for m in memory for s in states if rng.random() > gaps]
    observe = [[m, sorted(ls), memory[rng.integers(n_memory)]] for m in memory for ls in ALL_SETS
               if rng.random() > gaps]
    policy = {"memory": memory, "initial_memory": memory[0], "decide": decide, "observe": observe}
    legs = {"r_from": rng.uniform(0, 20, (n_states, 3)), "r_to": rng.uniform(0, 20, (n_states, 3)),
            "duration": rng.uniform(0.02, 0.2, n_states)}
    return system, legs, policy


def ref_reference(r_from, r_to, t0, T, t):
    s = 1.0 if T <= 0 else min(max((t - t0) / T, 0.0), 1.0)
    tp = s ** 4 * (35 + s * (-84 + s * (70 - 20 * s)))
    return np.asarray(r_from) * (1 - tp) + tp * np.asarray(r_to)


class Reference:
    """Theorem 1's controller read literally, on the JSON forms (names, dicts, sets): no tables, no jnp."""

    def __init__(self, system, legs, policy):
        self.states = system["states"]
        self.succ = {(s, u): t for s, u, t in system["transitions"]}
        self.allowed = {s: {frozenset(ls) for ls in sets} for s, sets in system["labels"].items()}
        self.decide = {(m, s): (u, m2) for m, s, u, m2 in policy["decide"]}
        self.observe_ = {(m, frozenset(ls)): m2 for m, ls, m2 in policy["observe"]}
        self.known = set().union(*self.allowed.values()) | {ls for _, ls in self.observe_}
        self.legs = legs
        self.fault = False
        self.last = "unseen"
        self.enter(system["initial"][0], policy["initial_memory"], 0.0, None)
        if self.fault:
            p = ref_reference(*self.leg(), 0.0)
            self.frozen = (p, p, 0.0, 0.0)

    def enter(self, s, m, t, label):
        self.state, self.t0, self.memory = s, t, m
        dec = self.decide.get((m, s))
        if dec is None or (s, dec[0]) not in self.succ:
            self.fault, self.next = True, None
            return
        self.next, m = self.succ[(s, dec[0])], dec[1]
        if label is not None:
            if (m, label) not in self.observe_:
                self.fault = True
                return
            m = self.observe_[(m, label)]
        self.memory = m

    def leg(self):
        i = self.states.index(self.state)
        return self.legs["r_from"][i], self.legs["r_to"][i], self.t0, self.legs["duration"][i]

    def step(self, t, r):
        if self.fault:
            return self.frozen, -(self.states.index(self.state) + 1)
        label = labels_at(r)
        known = label in self.known
        done = self.next is not None and t - self.t0 >= self.leg()[3] - 1e-9
        if done:
            self.enter(self.next, self.memory, t, label if known else None)
            self.fault |= not known
        elif label != self.last:
            if not known or (self.memory, label) not in self.observe_:
                self.fault = True
            else:
                self.memory = self.observe_[(self.memory, label)]
        if done or label != self.last:
            self.last = label
            self.fault |= not known or label not in self.allowed[self.state]
            if self.fault:
                p = ref_reference(*self.leg(), t)
                self.frozen = (p, p, t, 0.0)
                return self.frozen, -(self.states.index(self.state) + 1)
        return self.leg(), self.states.index(self.state)


def fly_both(system, legs, policy, times, points):
    sup, index = build_supervisor(system, legs, policy, BOXES)
    step = jax.jit(sup.step)
    carry = sup.init()
    ref = Reference(system, legs, policy)
    rows = []
    for t, r in zip(times, points):
        carry, leg, mode = step(carry, jnp.asarray(t), jnp.concatenate([jnp.asarray(r), jnp.zeros(9)]))
        (a, b, t0, T), ref_mode = ref.step(t, r)
        rows.append((int(mode), ref_mode))
        assert int(mode) == ref_mode, f"t={t}: mode {int(mode)} vs reference {ref_mode}"
        assert np.allclose(leg.r_from, a, atol=1e-12) and np.allclose(leg.r_to, b, atol=1e-12)
        assert float(leg.t_start) == pytest.approx(t0, abs=1e-12)
        assert float(leg.duration) == pytest.approx(T, abs=1e-12)
        if ref_mode >= 0:
            assert index["memory"][int(carry["memory"])] == ref.memory
    return rows


@pytest.mark.parametrize("seed", range(12))
def test_matches_the_literal_reading_on_random_tables(seed):
    rng = np.random.default_rng(seed)
    system, legs, policy = random_tables(rng, gaps=0.0 if seed < 4 else 0.1)
    n = 400
    times = np.cumsum(rng.choice([0.001, 0.01, 0.03], n))
    # dwell on a point for a few steps, then jump: label sets change at random times
    points = POINTS[np.repeat(rng.integers(len(POINTS), size=n // 4), 4)]
    rows = fly_both(system, legs, policy, times, points)
    if seed < 4:  # a policy without gaps, every label set allowed in some state: transitions happen
        assert len({m for m, _ in rows}) > 1


@pytest.mark.parametrize("seed", [0, 5])
def test_loop_form_steps_exactly_as_the_whole_tables(seed, monkeypatch):
    # The loop reads the tables cut into pieces (loop_form); here pieces of 32 bytes, so that
    # nearly every table is cut into several: each step must give the same carry, leg, mode.
    import barrierplan.controllers.hybrid as H

    monkeypatch.setattr(H, "_PIECE_BYTES", 32)
    rng = np.random.default_rng(seed)
    system, legs, policy = random_tables(rng, gaps=0.0 if seed < 4 else 0.1)
    sup, _ = build_supervisor(system, legs, policy, BOXES)
    cut = sup.loop_form()
    assert sum(isinstance(getattr(cut, f), H._Rows) and len(getattr(cut, f).pieces) > 1
               for f in H._TABLES) >= 4
    step, cut_step = jax.jit(sup.step), jax.jit(cut.step)
    whole, pieces = sup.init(), cut.init()
    times = np.cumsum(rng.choice([0.001, 0.01, 0.03], 300))
    points = POINTS[np.repeat(rng.integers(len(POINTS), size=75), 4)]
    modes = set()
    for t, r in zip(times, points):
        x = jnp.concatenate([jnp.asarray(r), jnp.zeros(9)])
        whole, leg, mode = step(whole, jnp.asarray(t), x)
        pieces, cut_leg, cut_mode = cut_step(pieces, jnp.asarray(t), x)
        for a, b in zip(jax.tree_util.tree_leaves((whole, leg, mode)),
                        jax.tree_util.tree_leaves((pieces, cut_leg, cut_mode))):
            assert np.array_equal(np.asarray(a), np.asarray(b))
        modes.add(int(mode))
    assert len(modes) > 1


def test_a_fault_holds_the_reference_where_it_was():
    rng = np.random.default_rng(3)
    system, legs, policy = random_tables(rng, gaps=0.0)
    system["labels"] = {s: [["a"]] for s in system["states"]}  # only "a" allowed anywhere
    times = np.arange(1, 41) * 0.005
    points = np.array([POINTS[0]] * 20 + [POINTS[4]] * 20)  # then "c" alone: a fault
    sup, _ = build_supervisor(system, legs, policy, BOXES)
    carry, held = sup.init(), []
    for t, r in zip(times, points):
        carry, leg, mode = sup.step(carry, jnp.asarray(t), jnp.concatenate([jnp.asarray(r), jnp.zeros(9)]))
        if int(mode) < 0:
            held.append((np.asarray(leg.r_from), float(leg.t_start), float(leg.duration)))
    assert len(held) == 20
    assert all(np.array_equal(h[0], held[0][0]) and h[1] == held[0][1] and h[2] == 0.0 for h in held)
    assert held[0][1] == pytest.approx(times[20])
    fly_both(system, legs, policy, times, points)


def test_batched_steps_match_single_steps():
    rng = np.random.default_rng(7)
    system, legs, policy = random_tables(rng, gaps=0.05)
    sup, _ = build_supervisor(system, legs, policy, BOXES)
    B, n = 5, 120
    pts = POINTS[rng.integers(len(POINTS), size=(B, n))]
    times = np.cumsum(rng.choice([0.001, 0.02], n))
    vstep = jax.jit(jax.vmap(sup.step, in_axes=(0, None, 0)))
    carry = jax.tree_util.tree_map(lambda a: jnp.stack([a] * B), sup.init())
    singles = [sup.init() for _ in range(B)]
    step = jax.jit(sup.step)
    for k, t in enumerate(times):
        x = jnp.concatenate([jnp.asarray(pts[:, k]), jnp.zeros((B, 9))], axis=1)
        carry, _, modes = vstep(carry, jnp.asarray(t), x)
        for b in range(B):
            singles[b], _, m = step(singles[b], jnp.asarray(t), x[b])
            assert int(m) == int(modes[b])


def test_batched_event_rule_gives_each_runs_own_carry():
    """The batched event rule (look-ups only when some run has an event) equals run-by-run
    stepping on every carry leaf and leg, with the tables shared or batched per run."""
    rng = np.random.default_rng(17)  # two runs fault mid-way (at updates 11 and 33), two never
    system, legs, policy = random_tables(rng, gaps=0.05)
    sup, _ = build_supervisor(system, legs, policy, BOXES)
    B, n = 4, 80
    pts = POINTS[rng.integers(len(POINTS), size=(B, n))]
    times = np.cumsum(rng.choice([0.001, 0.02], n))
    sups = jax.tree_util.tree_map(lambda a: jnp.stack([a] * B), sup)
    shared = jax.jit(jax.vmap(sup.step, in_axes=(0, None, 0)))
    batched = jax.jit(jax.vmap(lambda s, c, t, x: s.step(c, t, x), in_axes=(0, 0, None, 0)))
    step = jax.jit(sup.step)
    init = sup.init()
    c_shared = c_batched = jax.tree_util.tree_map(lambda a: jnp.stack([a] * B), init)
    singles = [init] * B
    for k, t in enumerate(times):
        x = jnp.concatenate([jnp.asarray(pts[:, k]), jnp.zeros((B, 9))], axis=1)
        c_shared, _, _ = shared(c_shared, jnp.asarray(t), x)
        c_batched, _, _ = batched(sups, c_batched, jnp.asarray(t), x)
        singles = [step(singles[b], jnp.asarray(t), x[b])[0] for b in range(B)]
        for b in range(B):
            for got in (c_shared, c_batched):
                for a, e in zip(jax.tree_util.tree_leaves(got), jax.tree_util.tree_leaves(singles[b])):
                    np.testing.assert_array_equal(np.asarray(a)[b], np.asarray(e))
    # a faulted run's carry must stay put while other runs' events fire
    faulted = [bool(c["fault"]) for c in singles]
    assert any(faulted) and not all(faulted), faulted


def test_label_bits_are_an_or_over_overlapping_boxes():
    rng = np.random.default_rng(0)
    system, legs, policy = random_tables(rng)
    sup, index = build_supervisor(system, legs, policy, BOXES)
    for r in POINTS:
        bits = int(sup._bits(jnp.asarray(r)))
        props = {p for k, p in enumerate(index["propositions"]) if bits >> k & 1}
        assert props == set(labels_at(r)), r
    assert not math.isnan(float(sup.duration[0]))
