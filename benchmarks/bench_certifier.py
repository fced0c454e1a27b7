"""The leg certifier's compile and per-leg time, each measurement in a fresh process (issue #14, item 3).

    .venv/bin/python benchmarks/bench_certifier.py [--repeats N] [--src DIR ...]

Each measurement is a child Python process with a fresh, empty ``BARRIERPLAN_JAX_CACHE`` and
``JAX_LOG_COMPILES=1``: it certifies one leg of the built-in (paper) scenario's closed loop,
which compiles the certifier's check ``jit(_check)``, then certifies the same leg with ten
other seeds (a warm check each: the seed is an argument of the compiled check, so nothing is
compiled again). Printed per run: ``jit(_check)``'s XLA compile, tracing and lowering seconds
as JAX logs them, the first leg's wall and CPU seconds (all of it), and the median warm leg
in ms; then the medians, and the load average before and after.

``--src`` (repeatable) puts that directory first on the children's ``PYTHONPATH`` (e.g. an
older checkout's ``src``), and the runs alternate between the given trees, ``--repeats``
rounds: an A/B on the same machine in the same minutes. Without it the children import
barrierplan as installed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import sys
import tempfile

from timing import print_load, run_process

_CHILD = r"""
import json, math, resource, time
from barrierplan.barriers.verify import CertifierSettings, certify_leg
from barrierplan.scenario import builtin

def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime

loop = builtin().closed_loop()
a, b = (0.0, 0.0, 5.0), (12.0, -5.0, 6.0)
t0, c0 = time.perf_counter(), cpu()
certify_leg(loop, a, b, 14.0)
first_wall, first_cpu = time.perf_counter() - t0, cpu() - c0
warm = []
for seed in range(1, 11):
    t0 = time.perf_counter()
    certify_leg(loop, a, b, 14.0, CertifierSettings(seed=seed))
    warm.append(time.perf_counter() - t0)
warm.sort()
print(json.dumps({"first_wall": first_wall, "first_cpu": first_cpu, "warm_ms": 1e3 * warm[len(warm) // 2]}))
"""

_LOG = {
    "compile": re.compile(r"Finished XLA compilation of jit\(_check\) in ([0-9.e+-]+) sec"),
    "trace": re.compile(r"Finished tracing \+? ?(?:transforming )?_check for (?:pjit|jit) in ([0-9.e+-]+) sec"),
    "lower": re.compile(r"Finished jaxpr to MLIR module conversion jit\(_check\) in ([0-9.e+-]+) sec"),
}


def measure(src: str | None) -> dict:
    """One fresh child process: the check's compile from JAX's log, the first and warm legs."""
    cache = tempfile.mkdtemp(prefix="bench_certifier_cache_")
    env = dict(os.environ, BARRIERPLAN_JAX_CACHE=cache, JAX_LOG_COMPILES="1", JAX_ENABLE_X64="1")
    if src:
        env["PYTHONPATH"] = os.pathsep.join([os.path.abspath(src)] + [p for p in [env.get("PYTHONPATH")] if p])
    try:
        proc, _, _ = run_process([sys.executable, "-c", _CHILD], env=env, timeout=600)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    if proc is None or proc.returncode != 0:
        raise SystemExit(f"certifier child failed: {'' if proc is None else proc.stderr[-2000:]}")
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, pattern in _LOG.items():
        found = pattern.findall(proc.stderr)
        row[name] = sum(float(v) for v in found) if found else float("nan")
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=2, help="rounds (one run per tree each); default 2")
    ap.add_argument("--src", action="append", default=None,
                    help="a source tree to put first on PYTHONPATH (repeat to alternate between trees)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        raise SystemExit("--repeats must be >= 1")
    trees = args.src or [None]
    print_load("before")
    rows: dict = {t: [] for t in trees}
    for _ in range(args.repeats):
        for tree in trees:
            r = measure(tree)
            rows[tree].append(r)
            print(f"  {tree or 'installed':24s} jit(_check) compile {r['compile']:.3f} s, trace {r['trace']:.3f} s, "
                  f"lower {r['lower']:.3f} s; first leg {r['first_wall']:.3f} s wall, {r['first_cpu']:.3f} s CPU; "
                  f"warm leg {r['warm_ms']:.2f} ms", flush=True)
    for tree, rs in rows.items():
        med = {k: statistics.median(r[k] for r in rs) for k in ("compile", "first_wall", "warm_ms")}
        print(f"median {tree or 'installed'}: compile {med['compile']:.3f} s, first leg {med['first_wall']:.3f} s, "
              f"warm leg {med['warm_ms']:.2f} ms ({len(rs)} runs)")
    print_load("after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
