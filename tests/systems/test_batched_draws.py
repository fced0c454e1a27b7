"""Batched draws are bit for bit jax.random's separate ones (the leg certifier's samples depend on it)."""

import math

import numpy as np
import pytest

from barrierplan._jax import jax, jnp
from barrierplan.systems.draws import scaled, standard_normal, uniform_draws

SHAPES = ((7,), (7, 3), (7, 1), (5, 2), (1,), (4, 3, 2))


@pytest.mark.parametrize("seed", [0, 1, 12345])
def test_batched_draws_equal_the_separate_calls_exactly(seed):
    keys = jax.random.split(jax.random.PRNGKey(seed), len(SHAPES))
    got = jax.jit(lambda ks: uniform_draws(ks, SHAPES))(keys)
    for k, s, u in zip(keys, SHAPES, got, strict=True):
        np.testing.assert_array_equal(np.asarray(u), np.asarray(jax.random.uniform(k, s)))
        np.testing.assert_array_equal(np.asarray(standard_normal(u)), np.asarray(jax.random.normal(k, s)))
        # bounds as the certifier passes them: traced scalars
        lo, hi = jnp.asarray(-math.radians(45.0)), jnp.asarray(math.radians(45.0))
        np.testing.assert_array_equal(np.asarray(jax.jit(scaled)(u, lo, hi)),
                                      np.asarray(jax.random.uniform(k, s, minval=lo, maxval=hi)))


def test_draws_of_different_keys_differ_and_lie_in_the_unit_interval():
    a, b = uniform_draws(jax.random.split(jax.random.PRNGKey(3), 2), ((1000,), (1000,)))
    assert not np.array_equal(np.asarray(a), np.asarray(b))
    assert 0.0 <= float(a.min()) and float(a.max()) < 1.0


def test_without_partitionable_threefry_the_draws_are_still_jax_randoms():
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    with jax.threefry_partitionable(False):
        got = uniform_draws(keys, ((6,), (3, 2)))
        want = [jax.random.uniform(k, s) for k, s in zip(keys, ((6,), (3, 2)), strict=True)]
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(np.asarray(g), np.asarray(w))


def test_one_key_per_shape():
    with pytest.raises(ValueError, match="2 keys for 1 shapes"):
        uniform_draws(jax.random.split(jax.random.PRNGKey(0), 2), ((3,),))
