r"""Several ``jax.random`` draws in one pass, bit for bit the values of the separate calls.

The leg certifier draws eight arrays of different shapes from eight keys. Drawn one by
one, each call compiled a threefry hash loop of its own shape on the CPU (XLA compiles a
``while`` body per shape): a fifth of the certifier's compile time, in every process
with an empty compilation cache.

With partitionable threefry (JAX's default, ``jax_threefry_partitionable``) the bits of an
element of ``jax.random.bits(key, shape)`` depend only on the key and the element's flat
index. So a draw of any shape is the beginning of one long draw of its key, and the long
draws of all the keys are one batched hash: :func:`uniform_draws`. Without that flag the
draws are made one by one. :func:`scaled` and :func:`standard_normal` then map them as
``jax.random.uniform``'s ``minval``/``maxval`` and ``jax.random.normal`` do.
"""

from __future__ import annotations

import math

import numpy as np

from barrierplan._jax import jax, jnp
from barrierplan.errors import ScenarioError

__all__ = ["uniform_draws", "scaled", "standard_normal"]

# 1.0's bit pattern: 52 random mantissa bits under it give a float in [1, 2)
_ONE_BITS = np.array(1.0).view(np.uint64)
# jax.random.normal draws its uniform in (-1, 1): the smallest float above -1 to 1
_NORMAL_LOW = float(np.nextafter(-1.0, 0.0))


def uniform_draws(keys, shapes) -> tuple:
    """Return ``jax.random.uniform(key, shape)`` (float64 in [0, 1)) for each key and shape, at once.

    Parameters
    ----------
    keys : sequence of PRNG keys
        One key per draw (``jax.random.PRNGKey`` / ``split`` keys).
    shapes : sequence of tuples of int
        The draws' shapes, one per key.

    Returns
    -------
    tuple of arrays
        The draws, each the given shape, equal bit for bit to the separate calls.

    Raises
    ------
    barrierplan.errors.ScenarioError
        Not one shape per key.

    Examples
    --------
    >>> ks = jax.random.split(jax.random.PRNGKey(0), 2)
    >>> a, b = uniform_draws(ks, ((4,), (2, 3)))
    >>> bool((a == jax.random.uniform(ks[0], (4,))).all() & (b == jax.random.uniform(ks[1], (2, 3))).all())
    True
    """
    keys, shapes = list(keys), [tuple(s) for s in shapes]
    if len(keys) != len(shapes):
        raise ScenarioError(f"uniform_draws: {len(keys)} keys for {len(shapes)} shapes")
    if not jax.config.jax_threefry_partitionable:
        return tuple(jax.random.uniform(k, s, jnp.float64) for k, s in zip(keys, shapes, strict=True))
    size = max(math.prod(s) for s in shapes)
    bits = jax.vmap(lambda key: jax.random.bits(key, (size,), jnp.uint64))(jnp.stack(keys))
    # jax.random.uniform's map of 64 bits to [0, 1)
    unit = jax.lax.bitcast_convert_type((bits >> jnp.uint64(12)) | jnp.uint64(_ONE_BITS), jnp.float64) - 1.0
    return tuple(unit[i, :math.prod(s)].reshape(s) for i, s in enumerate(shapes))


def scaled(u, minval, maxval):
    """Return ``jax.random.uniform``'s values in [minval, maxval) from its [0, 1) draw ``u``.

    Parameters
    ----------
    u : array
        A draw of :func:`uniform_draws`.
    minval, maxval : float or scalar array
        The interval, in the caller's units.

    Returns
    -------
    array
        ``max(minval, u (maxval - minval) + minval)``, as ``jax.random.uniform`` computes it.
    """
    lo = jnp.asarray(minval, jnp.float64)
    hi = jnp.asarray(maxval, jnp.float64)
    return jax.lax.max(lo, u * (hi - lo) + lo)


def standard_normal(u):
    r"""Return ``jax.random.normal``'s values from the [0, 1) draw ``u`` of the same key and shape.

    Parameters
    ----------
    u : array
        A draw of :func:`uniform_draws`.

    Returns
    -------
    array
        :math:`\sqrt 2\,\mathrm{erf}^{-1}(v)` with v the draw moved to (−1, 1), as
        ``jax.random.normal`` computes it.
    """
    return np.sqrt(2.0) * jax.lax.erf_inv(scaled(u, _NORMAL_LOW, 1.0))
