"""``barrierplan run`` with an empty persistent compilation cache against a warm one (issue #14, item 3).

    .venv/bin/python benchmarks/bench_cold.py [--repeats N] [--no-log] [--strict] [SCENARIO]

Runs the whole ``barrierplan run --quiet`` (the built-in paper scenario unless a TOML is given)
as a child process, alternating cold (a fresh, empty ``BARRIERPLAN_JAX_CACHE``, the variable
``barrierplan._jax`` points JAX's persistent cache at) and warm (one cache directory filled by
an untimed first run), ``--repeats`` times each. Prints wall and CPU seconds (the child's
user + system time) per run, the medians, cold / warm by wall and by CPU, the target
(cold <= 1.5 x warm, measured on a quiet machine, i.e. by wall; CPU is printed beside it)
and PASS/FAIL, and the load average before and after. Each run also prints its planning and
first flight's wall seconds from summary.json: the flight waits for the loop's compilation,
so a cold flight as short as a warm one means the loop was compiled ahead, during planning.

Then, unless ``--no-log``, one more cold and one more warm run with ``JAX_LOG_COMPILES=1``
(not timed into the medians: the log costs a little): JAX's log is parsed into one row per
compiled function (how many compilations, their XLA compile, tracing and lowering seconds,
persistent-cache hits), so that what is compiled, and what it costs, is printed.

Exits 0 unless ``--strict`` is given and the target is missed.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import os
import re
import statistics
import sys
import tempfile

from timing import print_load, run_process

TARGET = 1.5

#: JAX's log lines (jax 0.4.36 - 0.10: pjit.py, pxla.py, compiler.py), name and seconds.
_LOG = {
    "compile": re.compile(r"Finished XLA compilation of (\S+) in ([0-9.e+-]+) sec"),
    "trace": re.compile(r"Finished tracing \+? ?(?:transforming )?(\S+) for (?:pjit|jit) in ([0-9.e+-]+) sec"),
    "lower": re.compile(r"Finished jaxpr to MLIR module conversion (\S+) in ([0-9.e+-]+) sec"),
    "hit": re.compile(r"Persistent compilation cache hit for '([^']+)'"),
}


@dataclasses.dataclass(frozen=True)
class Run:
    """One child ``barrierplan run``: wall and CPU seconds, its stderr (JAX's log), its stage timings."""

    wall: float
    cpu: float
    stderr: str
    stages: dict

    def stage_line(self) -> str:
        """Planning and the first flight's wall s (summary.json's ``timings_s``); the flight includes
        waiting for the loop's compilation, so cold ~ warm there means it was compiled ahead."""
        t = self.stages
        return f"plan {t.get('plan_and_synthesize', float('nan')):5.1f} s, fly {t.get('simulate', float('nan')):5.1f} s"


def run_once(cache_dir: str, out_root: str, scenario: str | None, log: bool = False) -> Run:
    """Run ``barrierplan run --quiet`` in a fresh process with ``cache_dir`` as JAX's cache."""
    env = dict(os.environ, BARRIERPLAN_JAX_CACHE=cache_dir)
    env.pop("JAX_LOG_COMPILES", None)
    if log:
        env["JAX_LOG_COMPILES"] = "1"
    exe = os.path.join(os.path.dirname(sys.executable), "barrierplan")
    out = tempfile.mkdtemp(prefix="out_", dir=out_root)
    cmd = [exe, "run", "--quiet", "--out", out] + ([scenario] if scenario else [])
    proc, wall, cpu = run_process(cmd, env=env)
    if proc.returncode != 0:
        raise SystemExit(f"barrierplan run exited {proc.returncode}: {proc.stderr[-2000:]}")
    with open(os.path.join(out, "summary.json")) as f:
        stages = json.load(f).get("timings_s", {})
    return Run(wall, cpu, proc.stderr, stages)


def compile_table(stderr: str) -> dict:
    """Per function name: {"n": compilations, "compile": s, "trace": s, "lower": s, "hits": n}."""
    rows = collections.defaultdict(lambda: dict(n=0, compile=0.0, trace=0.0, lower=0.0, hits=0))
    for line in stderr.splitlines():
        for kind, pat in _LOG.items():
            m = pat.search(line)
            if m is None:
                continue
            # "jit(f)" in the compile/lower lines, "jit_f" in the cache's, "f" in the tracing line
            name = re.sub(r"^jit\((.*)\)$|^jit_(.*)$", lambda g: g.group(1) or g.group(2), m.group(1))
            row = rows[name]
            if kind == "hit":
                row["hits"] += 1
            else:
                row[kind] += float(m.group(2))
                row["n"] += kind == "compile"
    return dict(rows)


def print_table(title: str, table: dict, top: int = 12) -> None:
    """The ``top`` functions by compile + lowering time, then the total of the rest."""
    total_n = sum(r["n"] for r in table.values())
    total = sum(r["compile"] + r["lower"] + r["trace"] for r in table.values())
    print(f"{title}: {total_n} XLA compilations of {len(table)} distinct functions, "
          f"{total:.2f} s in tracing + lowering + compiling (as JAX logs it)")
    order = sorted(table.items(), key=lambda kv: -(kv[1]["compile"] + kv[1]["lower"]))
    print(f"  {'function':<34} {'n':>4} {'compile s':>9} {'lower s':>8} {'trace s':>8} {'hits':>5}")
    for name, r in order[:top]:
        print(f"  {name[:34]:<34} {r['n']:>4} {r['compile']:>9.2f} {r['lower']:>8.2f} "
              f"{r['trace']:>8.2f} {r['hits']:>5}")
    rest = order[top:]
    if rest:
        print(f"  {'(the other ' + str(len(rest)) + ')':<34} {sum(r['n'] for _, r in rest):>4} "
              f"{sum(r['compile'] for _, r in rest):>9.2f} {sum(r['lower'] for _, r in rest):>8.2f} "
              f"{sum(r['trace'] for _, r in rest):>8.2f} {sum(r['hits'] for _, r in rest):>5}")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", help="scenario TOML (default: the built-in one)")
    ap.add_argument("--repeats", type=int, default=3, help="cold and warm runs each (default 3)")
    ap.add_argument("--no-log", action="store_true", help="skip the JAX_LOG_COMPILES runs")
    ap.add_argument("--strict", action="store_true", help="exit 1 when the target is missed")
    ap.add_argument("--keep-log", metavar="DIR", help="write the two runs' JAX logs into DIR")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    print_load("before")
    with tempfile.TemporaryDirectory(prefix="bench_cold_") as root:
        warm_cache = os.path.join(root, "warm")
        first = run_once(warm_cache, root, args.scenario)
        print(f"first run (fills the warm cache, not counted): {first.wall:.1f} s wall, {first.cpu:.1f} s CPU")
        cold, warm = [], []
        for i in range(args.repeats):
            c = run_once(os.path.join(root, f"cold{i}"), root, args.scenario)
            w = run_once(warm_cache, root, args.scenario)
            cold.append(c)
            warm.append(w)
            print(f"  cold {i + 1}: {c.wall:5.1f} s wall, {c.cpu:5.1f} s CPU ({c.stage_line()})    "
                  f"warm {i + 1}: {w.wall:5.1f} s wall, {w.cpu:5.1f} s CPU ({w.stage_line()})", flush=True)
        med = {k: statistics.median(getattr(r, f) for r in rs)
               for k, rs, f in (("cw", cold, "wall"), ("cc", cold, "cpu"),
                                ("ww", warm, "wall"), ("wc", warm, "cpu"))}
        by_wall, by_cpu = med["cw"] / med["ww"], med["cc"] / med["wc"]
        print(f"median cold {med['cw']:.1f} s wall / {med['cc']:.1f} s CPU, "
              f"warm {med['ww']:.1f} s wall / {med['wc']:.1f} s CPU")
        verdict = "PASS" if by_wall <= TARGET else "FAIL"
        print(f"cold / warm: {by_wall:.2f}x by wall (target <= {TARGET}x on a quiet machine: {verdict}), "
              f"{by_cpu:.2f}x by CPU")
        print_load("after timed runs")
        if not args.no_log:
            for which, cache in (("cold", os.path.join(root, "coldlog")), ("warm", warm_cache)):
                log = run_once(cache, root, args.scenario, True).stderr
                print_table(f"{which}, JAX_LOG_COMPILES=1", compile_table(log))
                if args.keep_log:
                    os.makedirs(args.keep_log, exist_ok=True)
                    with open(os.path.join(args.keep_log, f"{which}.log"), "w") as f:
                        f.write(log)
    print_load("after")
    return 1 if args.strict and verdict == "FAIL" else 0


if __name__ == "__main__":
    sys.exit(main())
