"""barrierplan._jax: float64, the persistent compilation cache, and XLA's one-thread CPU pool."""

import os
import subprocess
import sys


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
