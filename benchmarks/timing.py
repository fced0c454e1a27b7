"""What every benchmark here shares: the load average, and wall + CPU time of each timed thing.

The machine has 2 shared cores: wall time includes waiting for a core, CPU time does not, so
every timed row prints both, and every benchmark prints the load average before and after.
CPU time of this process is ``time.process_time`` (all its threads); CPU time of a child
process is the ``RUSAGE_CHILDREN`` delta (user + system) across its run, which counts the
children this process waited for in between: the benchmarks run their children one at a time
(or all of a group at once, when the group's total is what is reported).
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import time


def load_average() -> str:
    try:
        return "load average {:.2f} {:.2f} {:.2f} (1, 5, 15 min)".format(*os.getloadavg())
    except OSError:
        return "load average n/a"


def print_load(when: str) -> None:
    """Print ``load average (WHEN): ...`` (call with "before" first and "after" last)."""
    print(f"{load_average()} ({when}); {os.cpu_count()} CPUs", flush=True)


def children_cpu() -> float:
    """User + system seconds of the children waited for so far."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


class Clock:
    """``with Clock() as c: ...`` then ``c.wall``, ``c.cpu`` (this process) and ``c.child_cpu``."""

    def __enter__(self):
        self._w, self._c, self._k = time.perf_counter(), time.process_time(), children_cpu()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self._w
        self.cpu = time.process_time() - self._c
        self.child_cpu = children_cpu() - self._k
        return False


def median_time(fn, repeats: int, setup=None):
    """Median wall and median CPU seconds of ``fn(*setup())`` over ``repeats`` calls.

    ``setup`` (untimed) builds fresh arguments for every repetition, so that no call reuses
    what an earlier one cached on its inputs. Returns (wall, cpu, result), the result being
    that of the repetition whose wall time is the median (the lower one of the middle two).
    """
    walls, cpus, outs = [], [], []
    for _ in range(repeats):
        args = setup() if setup is not None else ()
        with Clock() as c:
            outs.append(fn(*args))
        walls.append(c.wall)
        cpus.append(c.cpu)
    middle = sorted(range(repeats), key=walls.__getitem__)[(repeats - 1) // 2]
    return statistics.median(walls), statistics.median(cpus), outs[middle]


def run_process(cmd: list[str], timeout: float | None = None, **kwargs):
    """Run ``cmd`` as a child; return (CompletedProcess or None on timeout, wall s, child CPU s).

    The wall time is from just before the process is started until it has been waited for:
    process start-up, imports and exit are in it, as they are in a user's command.
    """
    with Clock() as c:
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                  check=False, **kwargs)
        except subprocess.TimeoutExpired:
            proc = None
    return proc, c.wall, c.child_cpu
