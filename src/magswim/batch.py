"""Many designs at once: ``simulate_many(designs)`` -> one ``xarray.Dataset``.

One entry per design along the ``design`` dimension, every scalar output as a
variable, and a ``status``/``message`` per design: a failing design never sinks
the batch.

Designs whose ``solver.engine`` is "fast" (the default) are solved in one
compiled call (:func:`magswim.analysis.pipeline.solve_batch`: C_c rule when
'auto', each design starting from its neighbour's C_c, periodic steady state, window,
scalars), in parallel on numba threads.
Designs that ask for the "reference" engine are solved one by one with
:func:`magswim.simulate` (in a process pool when ``n_workers`` > 1).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Iterable, Sequence

import numpy as np
import xarray as xr

from .analysis.outputs import SCALARS
from .design import Design

_SCALAR_NAMES = list(SCALARS)


def _solve_one(design: Design) -> tuple[dict, str, str]:
    from .api import simulate

    try:
        r = simulate(design)
        return r.scalars, r.status, r.message
    except Exception as exc:  # one failing design must not sink the batch
        return {}, "failed", f"{type(exc).__name__}: {exc}"


def _fast_rows(designs: list[Design], idx: list[int], results: list, n_workers: int,
               progress: Callable[[int], None] | None, done: list[int]) -> None:
    """Solve designs[idx] with the compiled batch; fill results[i]."""
    import numba

    from .analysis import pipeline as pl
    from .analysis.outputs import N_SC, scalars_from_row

    rows = []
    good = []
    for i in idx:
        try:
            rows.append((pl.parameters(designs[i]), pl.settings(designs[i])))
            good.append(i)
        except Exception as exc:  # bad design: report it, keep the others
            results[i] = ({}, "failed", f"{type(exc).__name__}: {exc}")
            done[0] += 1
    if not good:
        return
    width = max(r[0].shape[0] for r in rows)
    P = np.zeros((len(good), width))
    for k, (p, _q) in enumerate(rows):
        P[k, :p.shape[0]] = p
    Q = np.array([q for _p, q in rows])
    SC_ = np.full((len(good), N_SC), np.nan)
    ST = np.zeros((len(good), pl.N_STATS))
    threads = max(1, min(n_workers, numba.config.NUMBA_NUM_THREADS))
    chunk = len(good) if progress is None else max(4 * threads, -(-len(good) // 20))
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(threads)
        for a in range(0, len(good), chunk):
            b = min(len(good), a + chunk)
            if threads == 1:
                pl.solve_batch_serial(P[a:b], Q[a:b], pl.EVENT_ROWS, SC_[a:b], ST[a:b], True)
            else:
                pl.solve_batch(P[a:b], Q[a:b], pl.EVENT_ROWS, SC_[a:b], ST[a:b], True, 4 * threads)
            for k in range(a, b):
                i = good[k]
                st = ST[k]
                if int(st[pl.Stats.STATUS]) == int(pl.Status.TOO_MANY_EVENTS) and st[pl.Stats.N_EVENTS] > pl.EVENT_ROWS:
                    s = pl.solve(designs[i], "fast")  # the shared event buffer was too small: alone
                    results[i] = (s.scalars, s.status, s.message)
                    continue
                results[i] = (scalars_from_row(SC_[k]),
                              *pl.describe_stats(int(st[pl.Stats.STATUS]), st, designs[i].solver))
            done[0] += b - a
            if progress:
                progress(done[0])
    finally:
        numba.set_num_threads(old)


def simulate_many(designs: Sequence[Design] | Iterable[Design], *, n_workers: int | None = None,
                  progress: Callable[[int], None] | None = None) -> xr.Dataset:
    """Solve every design; returns scalars per design (``design`` dimension).

    ``n_workers``: threads (fast engine) or processes (reference engine) to use
    (default: all cores; 1 = in this thread). ``progress``: called with the number of
    designs finished so far (after each chunk).
    """
    designs = list(designs)
    n = len(designs)
    n_workers = n_workers or os.cpu_count() or 1
    results: list = [None] * n
    fast = [i for i, d in enumerate(designs) if getattr(d.solver, "engine", "fast") == "fast"]
    slow = [i for i, d in enumerate(designs) if getattr(d.solver, "engine", "fast") != "fast"]
    done = [0]
    if fast:
        _fast_rows(designs, fast, results, n_workers, progress, done)
    if slow:
        if n_workers == 1 or len(slow) <= 1:
            for i in slow:
                results[i] = _solve_one(designs[i])
                done[0] += 1
                if progress:
                    progress(done[0])
        else:
            with ProcessPoolExecutor(max_workers=n_workers) as pool:
                chunks = max(1, len(slow) // (4 * n_workers))
                for i, res in zip(slow, pool.map(_solve_one, [designs[i] for i in slow], chunksize=chunks)):
                    results[i] = res
                    done[0] += 1
                    if progress:
                        progress(done[0])
    return results_to_dataset(results)


def results_to_dataset(results: list[tuple[dict, str, str]]) -> xr.Dataset:
    n = len(results)
    data = {}
    for key, (unit, desc) in SCALARS.items():
        arr = np.full(n, np.nan)
        for i, (sc, _st, _msg) in enumerate(results):
            if key in sc:
                arr[i] = float(sc[key])
        data[key] = ("design", arr, {"units": unit, "long_name": desc})
    data["status"] = ("design", np.array([r[1] for r in results], dtype=object))
    data["message"] = ("design", np.array([r[2] for r in results], dtype=object))
    return xr.Dataset(data, coords={"design": np.arange(n)})
