"""How many torch threads a process should use: no more than the cores nobody else is using.

torch's intra-op pool spins on every core it was given; where another process already keeps a
core busy, its threads fight for that core and wait on each other at every op, which slows a
DCoG job many times over. So a process takes the cores it may run on, minus the ones other
processes keep busy (the 1-minute load average, read before this process starts working), divided
among its own workers; never less than one.
"""

from __future__ import annotations

import os


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS has it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def busy_cores() -> int:
    """Cores other processes keep busy: the 1-minute load average, rounded (0 where unknown)."""
    try:
        return int(round(os.getloadavg()[0]))
    except (AttributeError, OSError):
        return 0


#: Threads a DCoG job can use: its ops are too small to split across threads (a second thread
#: makes a job slower, not faster), so a job takes one and spare cores go to other jobs (the
#: service's workers, the data engine's and benchmark's processes).
DCOG_THREADS = 1


def free_threads(workers: int = 1, cores: int | None = None, busy: int | None = None, most: int | None = None) -> int:
    """Threads per worker so that workers x threads fits in the free cores (at least 1, at most ``most``)."""
    cores = usable_cores() if cores is None else cores
    busy = busy_cores() if busy is None else busy
    n = max(1, (cores - min(busy, cores - 1)) // max(1, workers))
    return n if most is None else max(1, min(n, most))
