"""Frozen dataclasses that are also JAX pytrees.

Parameters and profiles are frozen dataclasses (docs/design.md, "Style") whose array fields are pytree
leaves, so that they pass through ``jax.jit`` / ``jax.vmap`` and can be batched. Validation
happens in ``__post_init__`` when a user builds one; JAX rebuilds them with
:func:`object.__new__` (no validation), because inside a trace the leaves are tracers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from barrierplan._jax import jax


def pytree_dataclass(cls=None, *, static: tuple[str, ...] = ()) -> Callable:
    """Make ``cls`` a frozen dataclass registered as a JAX pytree.

    Parameters
    ----------
    cls : type
        The class to decorate.
    static : tuple of str
        Field names that are hashable metadata (part of the tree structure, not leaves).

    Returns
    -------
    type
        The frozen dataclass, registered with ``jax.tree_util``.
    """

    def wrap(klass):
        klass = dataclasses.dataclass(frozen=True, eq=False)(klass)
        names = [f.name for f in dataclasses.fields(klass)]
        for s in static:
            if s not in names:
                raise TypeError(f"{klass.__name__}: static field {s!r} is not a field")
        data = tuple(n for n in names if n not in static)
        meta = tuple(static)

        def flatten(obj):
            return [getattr(obj, n) for n in data], tuple(getattr(obj, n) for n in meta)

        def flatten_with_keys(obj):
            return (
                [(jax.tree_util.GetAttrKey(n), getattr(obj, n)) for n in data],
                tuple(getattr(obj, n) for n in meta),
            )

        def unflatten(aux, children):
            obj = object.__new__(klass)
            for n, v in zip(data, children):
                object.__setattr__(obj, n, v)
            for n, v in zip(meta, aux):
                object.__setattr__(obj, n, v)
            return obj

        jax.tree_util.register_pytree_with_keys(klass, flatten_with_keys, unflatten, flatten)
        return klass

    if cls is None:
        return wrap
    return wrap(cls)


def replace(obj, **changes):
    """Return a copy of a pytree dataclass with some fields changed (validated again).

    Parameters
    ----------
    obj : pytree dataclass
        The value to copy.
    **changes
        New values by field name.

    Returns
    -------
    same type as ``obj``
        The copy, validated by its ``__post_init__``.
    """
    return dataclasses.replace(obj, **changes)
