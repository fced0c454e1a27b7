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


def _one_thread_pool():
    """Create XLA's CPU client with a one-thread pool, then give every thread all cores back.

    The loops are single-threaded, but XLA's thunk executor hands work between the threads
    of its pool, and on two cores that migrates a loop back and forth: ~50% slower (measured:
    8.9 vs 5.6 µs per closed-loop step). XLA sizes the pool from the CPU affinity at the
    time the client is created (jax-ml/jax#1539), so the client is created under a one-core
    mask. Compilation then uses one thread too (about 1 s more per cold compile), and each
    process (a campaign worker per core) keeps to one busy thread.
    ``BARRIERPLAN_XLA_THREADS=all`` keeps XLA's default pool. Returns the pool's size
    (1, or None when left alone).
    """
    if os.environ.get("BARRIERPLAN_XLA_THREADS", "1").strip().lower() == "all":
        return None
    if not hasattr(os, "sched_setaffinity") or not os.path.isdir("/proc/self/task"):
        return None
    try:
        cores = os.sched_getaffinity(0)
        if len(cores) < 2:
            return None
        os.sched_setaffinity(0, {min(cores)})
    except OSError:
        return None
    try:
        jnp.zeros(()).block_until_ready()  # creates the client and its pool
    finally:
        for tid in os.listdir("/proc/self/task"):
            try:
                os.sched_setaffinity(int(tid), cores)
            except OSError:  # the thread ended meanwhile
                pass
    return 1


#: XLA's CPU thread-pool size set here (1), or None when XLA's default was kept.
XLA_POOL = _one_thread_pool()


class OptionsIfKnown:
    """``jax.jit(fun, compiler_options=options[0])``, falling back along ``options`` to ``jax.jit(fun)`` when XLA rejects one.

    The options tuned here are XLA CPU's debug options, which come and go between jaxlib
    releases; an XLA that does not know one refuses the whole compilation ("No such compile
    option"). Each such refusal drops that set for the rest of the process and tries the
    next (then XLA's defaults): the same values to rounding, only slower or slower to compile.

    Parameters
    ----------
    fun : callable
        The function to jit.
    *options : dict
        XLA compiler option sets (``jax.jit``'s ``compiler_options``), the preferred first.
    **jit_kwargs
        Further ``jax.jit`` arguments (e.g. ``static_argnames``).

    Attributes
    ----------
    jits : list
        The jitted forms still to try: with each option set in turn, then without.

    Examples
    --------
    >>> f = OptionsIfKnown(lambda x: 2.0 * x, {"xla_cpu_no_such_option_here": True})
    >>> float(f(jnp.float64(1.5)))
    3.0
    >>> len(f.jits)
    1
    """

    def __init__(self, fun, *options: dict, **jit_kwargs):
        self.jits = [jax.jit(fun, compiler_options=o, **jit_kwargs) for o in options] + [jax.jit(fun, **jit_kwargs)]

    def __call__(self, *args, **kwargs):
        """Call the jitted function (compiling on first use, as ``jax.jit`` does)."""
        return self._first(lambda f: f(*args, **kwargs))

    def compile(self, *args, **kwargs):
        """Lower and compile for these arguments without running.

        Parameters
        ----------
        *args, **kwargs
            As for the call: arrays, or :class:`jax.ShapeDtypeStruct` for their shapes only.

        Returns
        -------
        jax.stages.Compiled
            The compiled computation.
        """
        return self._first(lambda f: f.lower(*args, **kwargs).compile())

    def _first(self, use):
        while True:
            try:
                return use(self.jits[0])
            except jax.errors.JaxRuntimeError as err:
                if len(self.jits) == 1 or "compile option" not in str(err):
                    raise
                del self.jits[0]  # this XLA does not know an option: its defaults from now on


__all__ = ["XLA_POOL", "OptionsIfKnown", "jax", "jnp"]
