"""Many designs at once: ``simulate_many(designs)`` -> one ``xarray.Dataset``.

One entry per design along the ``design`` dimension, every scalar output as a
variable, and a ``status``/``message`` per design: a failing design never sinks
the batch. Designs are solved in parallel on local cores.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Iterable, Sequence

import numpy as np
import xarray as xr

from .analysis.outputs import SCALARS
from .design import Design


def _solve_one(design: Design) -> tuple[dict, str, str]:
    from .api import simulate

    try:
        r = simulate(design)
        return r.scalars, r.status, r.message
    except Exception as exc:  # one failing design must not sink the batch
        return {}, "failed", f"{type(exc).__name__}: {exc}"


def simulate_many(designs: Sequence[Design] | Iterable[Design], *, n_workers: int | None = None,
                  progress: Callable[[int], None] | None = None) -> xr.Dataset:
    """Solve every design; returns scalars per design (``design`` dimension).

    ``n_workers``: processes to use (default: all cores; 1 = in this process).
    ``progress``: called with the number of designs finished so far.
    """
    designs = list(designs)
    n = len(designs)
    n_workers = n_workers or os.cpu_count() or 1
    results: list = [None] * n
    if n_workers == 1 or n <= 1:
        for i, d in enumerate(designs):
            results[i] = _solve_one(d)
            if progress:
                progress(i + 1)
    else:
        with ProcessPoolExecutor(max_workers=n_workers) as pool:
            for i, res in enumerate(pool.map(_solve_one, designs, chunksize=max(1, n // (4 * n_workers)))):
                results[i] = res
                if progress:
                    progress(i + 1)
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
