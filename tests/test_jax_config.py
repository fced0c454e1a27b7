"""barrierplan._jax: float64, the persistent compilation cache, and XLA's one-thread CPU pool."""

import os
import subprocess
import sys

import pytest


def test_jax_is_configured_once_for_every_module(tmp_path):
    code = ("from barrierplan._jax import jax, jnp, XLA_POOL\n"
            "import os\n"
            "print(jax.config.jax_enable_x64, jax.config.jax_compilation_cache_dir, XLA_POOL,\n"
            "      len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else 1)\n")
    env = dict(os.environ, BARRIERPLAN_JAX_CACHE=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True).stdout.split()
    assert out[0] == "True"
    assert out[1] == str(tmp_path / "cache") and (tmp_path / "cache").is_dir()
    ncores_seen = int(out[3])
    # the pool is made under a one-core mask, and the process keeps every core afterwards
    assert ncores_seen == (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)
    if ncores_seen > 1:
        assert out[2] == "1"


def test_options_if_known_drops_only_an_unknown_option_and_only_once():
    import jax
    import numpy as np

    from barrierplan._jax import OptionsIfKnown, jnp

    f = OptionsIfKnown(lambda x: x * 3.0, {"xla_cpu_no_such_option_here": True})
    f.compile(jax.ShapeDtypeStruct((2,), jnp.float64))  # compiling ahead falls back too
    assert len(f.jits) == 1
    np.testing.assert_array_equal(np.asarray(f(jnp.arange(2.0))), [0.0, 3.0])
    known = OptionsIfKnown(lambda x: x + 1.0, {"xla_cpu_use_fusion_emitters": False})
    assert float(known(jnp.float64(1.0))) == 2.0 and len(known.jits) == 2  # kept

    def broken(x):
        raise jax.errors.JaxRuntimeError("INTERNAL: something else went wrong")

    g = OptionsIfKnown(broken, {"xla_cpu_no_such_option_here": True})
    with pytest.raises(jax.errors.JaxRuntimeError, match="something else"):
        g(jnp.float64(1.0))
    assert len(g.jits) == 2  # any other error is the caller's, and nothing is dropped
