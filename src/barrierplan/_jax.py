"""Import JAX configured the way barrierplan needs it: float64, CPU, persistent compile cache.

Every module that uses JAX imports it from here (``from barrierplan._jax import jax, jnp``) so
that the configuration happens once, before any array is made. Modules that must start fast
(the ``ltl`` and ``synth`` commands) never import this.
"""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

jax.config.update("jax_enable_x64", True)

_cache = os.environ.get(
    "BARRIERPLAN_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "barrierplan", "jax")
)
if _cache:
    try:
        os.makedirs(_cache, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", _cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    except OSError:  # a read-only home: compile every time rather than fail
        pass

__all__ = ["jax", "jnp"]
