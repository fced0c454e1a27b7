"""The CBF-QP safety filter: hand cases, KKT certificates, and daqp as the reference solver."""

from ctypes import c_int

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from barrierplan._jax import jax, jnp
from barrierplan.controllers.safety_filter import (
    FilterStatus,
    InputBounds,
    filter_input,
    qp_weights,
    solve_qp,
)

daqp = pytest.importorskip("daqp")

_filter = jax.jit(filter_input)
_filter_box = jax.jit(lambda u, a, c, lf, lo, hi: filter_input(u, a, c, lambda_f=lf, bounds=InputBounds(lo, hi)))
_solve = jax.jit(solve_qp)


def _daqp(w, u_nom, A, c, lo=None, hi=None):
    n, k = len(w), len(c)
    H = np.diag(2.0 * w)
    f = -2.0 * w * u_nom
    if lo is None:
        bu, bl, sense = np.full(k, 1e30), np.asarray(c, float), np.zeros(k, dtype=c_int)
    else:
        bu = np.concatenate([hi, np.full(k, 1e30)])
        bl = np.concatenate([lo, c])
        sense = np.zeros(n + k, dtype=c_int)
    x, _, flag, _ = daqp.solve(H, f, np.asarray(A, float), bu, bl, sense, primal_tol=1e-12)
    return x, flag


def test_inactive_keeps_the_nominal_input():
    r = _filter(jnp.array([50.0, 0.1, 0, 0]), jnp.array([1.0, 0, 0, 0]), 10.0)
    assert int(r.status) == FilterStatus.INACTIVE and np.asarray(r.u).tolist() == [50.0, 0.1, 0, 0]
    assert float(r.slack) == 0.0


def test_active_is_the_projection_in_the_weighted_metric():
    # min 4 (f - 0)^2 + |tau|^2 s.t. f + tau_1 >= 5: (f, tau_1) = (1, 4)
    r = filter_input(jnp.zeros(4), jnp.array([1.0, 1.0, 0, 0]), 5.0, lambda_f=4.0)
    np.testing.assert_allclose(np.asarray(r.u), [1.0, 4.0, 0.0, 0.0], atol=1e-14)
    assert int(r.status) == FilterStatus.ACTIVE


def test_degenerate_point_is_reported_not_nan():
    r = _filter(jnp.array([49.05, 0, 0, 0]), jnp.zeros(4), 3.0)
    assert int(r.status) == FilterStatus.DEGENERATE and float(r.slack) == 3.0
    assert np.all(np.isfinite(np.asarray(r.u))) and np.asarray(r.u).tolist() == [49.05, 0, 0, 0]
    # degenerate but satisfied: nothing to do
    assert int(_filter(jnp.zeros(4), jnp.zeros(4), -1.0).status) == FilterStatus.INACTIVE


def test_infeasible_box_gives_the_best_effort_and_the_slack():
    lo, hi = jnp.array([0.0, -1, -1, -1]), jnp.array([10.0, 1, 1, 1])
    r = _filter_box(jnp.array([5.0, 0, 0, 0]), jnp.array([1.0, 1.0, 0, 0]), 20.0, 1.0, lo, hi)
    assert int(r.status) == FilterStatus.INFEASIBLE
    np.testing.assert_allclose(np.asarray(r.u), [10.0, 1.0, 0.0, 0.0])
    assert float(r.slack) == pytest.approx(9.0)


problems = st.tuples(
    st.lists(st.floats(-3, 3), min_size=4, max_size=4),  # u_nom
    st.lists(st.floats(-2, 2), min_size=4, max_size=4),  # a
    st.floats(-3, 6),  # c
    st.floats(0.01, 100.0),  # lambda_f
)


@settings(max_examples=60, deadline=None)
@given(problems)
def test_one_constraint_satisfies_kkt_and_matches_daqp(p):
    u_nom, a, c, lf = (np.asarray(v, float) for v in p)
    if np.abs(a).max() < 1e-3:
        return
    r = _filter(jnp.asarray(u_nom), jnp.asarray(a), float(c), lambda_f=float(lf))
    u, lam = np.asarray(r.u), float(r.multiplier)
    w = np.asarray(qp_weights(float(lf)))
    # KKT: feasibility, stationarity 2 W (u - u*) = lam a, lam >= 0, complementarity
    assert a @ u >= c - 1e-9
    np.testing.assert_allclose(2 * w * (u - u_nom), lam * a, atol=1e-9)
    # complementarity at the problem's scale: with a small lambda_f the multiplier reaches
    # ~1e7, and a @ u - c is then a rounding error of order 1e-15 (found by hypothesis)
    assert lam >= 0 and abs(lam * (a @ u - c)) < 1e-8 * max(1.0, lam)
    x, flag = _daqp(w, u_nom, a[None, :], [c])
    assert flag == 1
    np.testing.assert_allclose(u, x, atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(problems, st.floats(0.1, 3.0))
def test_one_constraint_with_box_matches_daqp(p, half):
    u_nom, a, c, lf = (np.asarray(v, float) for v in p)
    lo, hi = -half * np.ones(4), half * np.ones(4)
    r = _filter_box(jnp.asarray(u_nom), jnp.asarray(a), float(c), float(lf), jnp.asarray(lo), jnp.asarray(hi))
    u = np.asarray(r.u)
    assert np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12) and np.all(np.isfinite(u))
    x, flag = _daqp(np.asarray(qp_weights(float(lf))), u_nom, a[None, :], [c], lo, hi)
    if flag == 1:
        assert int(r.status) in (FilterStatus.INACTIVE, FilterStatus.ACTIVE)
        np.testing.assert_allclose(u, x, atol=1e-8)
    else:
        assert int(r.status) in (FilterStatus.INFEASIBLE, FilterStatus.DEGENERATE)
        assert float(r.slack) > 0


@pytest.mark.parametrize("k,box", [(1, True), (3, True), (6, True), (3, False)])
def test_active_set_solver_matches_daqp(k, box):
    rng = np.random.default_rng(100 * k + box)
    for _ in range(60):
        _check_against_daqp(rng, k, box)


def _check_against_daqp(rng, k, box):
    w = rng.uniform(0.2, 5.0, 4)
    u_nom = rng.normal(size=4) * 2
    A = rng.normal(size=(k, 4))
    c = rng.normal(size=k) + 0.5
    lo, hi = (-3 * np.ones(4), 3 * np.ones(4)) if box else (None, None)
    r = _solve(jnp.asarray(u_nom), jnp.asarray(w), jnp.asarray(A), jnp.asarray(c),
               None if lo is None else jnp.asarray(lo), None if hi is None else jnp.asarray(hi))
    x, flag = _daqp(w, u_nom, A, c, lo, hi)
    u, lam = np.asarray(r.u), np.asarray(r.multiplier)
    if flag == 1:
        assert int(r.status) in (FilterStatus.INACTIVE, FilterStatus.ACTIVE)
        np.testing.assert_allclose(u, x, atol=1e-8)
        # KKT over every row (A, then lower, then upper)
        N = np.vstack([A] + ([np.eye(4), -np.eye(4)] if box else []))
        b = np.concatenate([c] + ([lo, -hi] if box else []))
        assert np.all(N @ u >= b - 1e-9) and np.all(lam >= -1e-12)
        np.testing.assert_allclose(2 * w * (u - u_nom), N.T @ lam, atol=1e-8)
        assert np.abs(lam * (N @ u - b)).max() < 1e-8
    else:
        assert int(r.status) == FilterStatus.INFEASIBLE and float(r.slack) > 0


def test_filter_vmaps_like_a_loop():
    rng = np.random.default_rng(1)
    U, A, C = rng.normal(size=(50, 4)), rng.normal(size=(50, 4)), rng.normal(size=50)
    batch = jax.vmap(lambda u, a, c: filter_input(u, a, c))(U, A, C)
    for i in range(0, 50, 7):
        one = _filter(jnp.asarray(U[i]), jnp.asarray(A[i]), float(C[i]))
        np.testing.assert_allclose(np.asarray(batch.u[i]), np.asarray(one.u), atol=1e-14)


def test_bounds_validation():
    from barrierplan.errors import ScenarioError

    with pytest.raises(ScenarioError, match="input_bounds"):
        InputBounds(lower=(0, 0, 0, 0), upper=(-1, 1, 1, 1))
