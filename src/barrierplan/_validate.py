"""Boundary validation shared by parameter dataclasses (raise, never assert)."""

from __future__ import annotations

import numpy as np

from barrierplan.errors import ScenarioError


def finite_array(key: str, value, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a read-only float64 array, or raise ScenarioError naming ``key``.

    Parameters
    ----------
    key : str
        The scenario key or field the value came from, named in the error.
    value : array_like
        Numbers, in the unit of ``key``.
    shape : tuple of int, optional
        Required shape; None: any.

    Returns
    -------
    numpy.ndarray
        float64, read-only, every entry finite.

    Raises
    ------
    barrierplan.errors.ScenarioError
        ``value`` is not numbers, has another shape, or holds inf/NaN.
    """
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{key}: expected numbers, got {value!r}") from exc
    if shape is not None and arr.shape != shape:
        raise ScenarioError(f"{key}: expected shape {shape}, got {arr.shape} ({value!r})")
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{key}: every value must be finite, got {value!r}")
    arr.setflags(write=False)
    return arr


def finite_scalar(key: str, value) -> float:
    """Return ``value`` as a finite float, or raise ScenarioError naming ``key``.

    Parameters
    ----------
    key : str
        The scenario key or field the value came from, named in the error.
    value : float
        One number (a bool is refused), in the unit of ``key``.

    Returns
    -------
    float
        ``value``, finite.
    """
    if isinstance(value, bool):
        raise ScenarioError(f"{key}: expected a number, got {value!r}")
    arr = finite_array(key, value, ())
    return float(arr)


def positive(key: str, value) -> float:
    """Return a finite float > 0, or raise ScenarioError naming ``key``.

    Parameters
    ----------
    key : str
        The scenario key or field the value came from, named in the error.
    value : float
        One number, in the unit of ``key``.

    Returns
    -------
    float
        ``value``, finite and > 0.
    """
    v = finite_scalar(key, value)
    if not v > 0.0:
        raise ScenarioError(f"{key}: must be > 0, got {v!r}; give a positive value")
    return v


def nonnegative(key: str, value) -> float:
    """Return a finite float >= 0, or raise ScenarioError naming ``key``.

    Parameters
    ----------
    key : str
        The scenario key or field the value came from, named in the error.
    value : float
        One number, in the unit of ``key``.

    Returns
    -------
    float
        ``value``, finite and >= 0.
    """
    v = finite_scalar(key, value)
    if not v >= 0.0:
        raise ScenarioError(f"{key}: must be >= 0, got {v!r}")
    return v


def is_concrete(*values) -> bool:
    """True when no value is a JAX tracer (validation is skipped inside traces).

    Parameters
    ----------
    *values
        Field values of a parameter dataclass.

    Returns
    -------
    bool
        False inside ``jax.jit``/``jax.vmap`` (a value is a tracer).
    """
    from barrierplan._jax import jax

    return not any(isinstance(v, jax.core.Tracer) for v in values)
