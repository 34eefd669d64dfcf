"""Timing helper shared by the benchmark scripts."""

from __future__ import annotations

import time


def best(fn, repeat):
    """(best wall time [s], the last return value) of ``repeat`` calls."""
    ts, out = [], None
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out
