"""Many designs at once: ``simulate_many(designs)`` -> one ``xarray.Dataset``.

One entry per design along the ``design`` dimension, every scalar output as a
variable, and a ``status``/``message`` per design: a failing design never sinks
the batch. The motor's limits and the plausibility warnings are recorded per design too:
integer flags ``motor_stalled``, ``over_max_frequency``, ``torque_over_stall`` (1/0, -1
unknown) and the text ``warnings`` (:func:`warning_variables`).

Designs whose ``solver.engine`` is "fast" (the default) are solved by the compiled pipeline
in blocks (:func:`magswim.analysis.pipeline.solve_batch`: C_c rule when 'auto', each design
starting from its neighbour's C_c, periodic steady state, window, scalars), in parallel on
threads (the compiled code releases the GIL).
Designs that ask for the "reference" engine are solved one by one with
:func:`magswim.simulate` (in a process pool when ``n_workers`` > 1).

Every design field that differs between the designs is a coordinate along ``design``, named by
its dotted path (``ds["drive.frequency"]``, with ``units``), so ``ds.swap_dims(design=
"drive.frequency")`` or ``ds.where(ds["flap.length"] > 0.02)`` work; a name that differs is the
coordinate ``design_name``.

The ``ds.magswim`` accessor (registered by this module; :func:`simulate_many`,
:func:`magswim.studies.sweep.sweep` and ``load_sweep`` return Datasets that have it) gives every
variable and coordinate by a name that works as an attribute, dots replaced by underscores:
``ds.magswim.drive_frequency`` is ``ds["drive.frequency"]``, ``ds.magswim.thrust_total_N`` is
``ds["thrust_total_N"]``; ``ds.magswim["drive.frequency"]`` takes either spelling, and
``ds.magswim.varied`` names the varied fields.
"""

from __future__ import annotations

import difflib
import numbers
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Iterable, Sequence

import numpy as np
import xarray as xr

from .analysis.outputs import SCALARS
from .design import Design

_SCALAR_NAMES = list(SCALARS)
_SCALAR_INDEX = {k: j for j, k in enumerate(_SCALAR_NAMES)}


def _solve_one(design: Design) -> tuple[dict, str, str]:
    from .api import simulate

    try:
        r = simulate(design)
        return r.scalars, r.status, r.message
    except Exception as exc:  # one failing design must not sink the batch
        return {}, "failed", f"{type(exc).__name__}: {exc}"


def _fast_rows(designs: list[Design], idx: list[int], results: list, n_workers: int,
               progress: Callable[[int], None] | None, done: list[int]) -> None:
    """Solve designs[idx] with the compiled batch; fill results[i] (its scalars: the packed row).

    One :func:`~magswim.analysis.pipeline.solve_batch` for the whole batch (in chunks when
    ``progress`` is asked for). Describing a chunk in this thread while the next one is solved
    was tried, with the earlier ``prange`` kernel, and was slower: the blocks are split among
    the threads in advance, and a thread that the Python work preempts holds up the whole chunk."""
    from .analysis import pipeline as pl
    from .analysis.outputs import N_SC
    from .engine import get_engine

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
    threads = max(1, min(n_workers, os.cpu_count() or 1))
    chunk = len(good) if progress is None else max(4 * threads, -(-len(good) // 20))
    # the integrator's handle (the engine contract, as pl.solve takes it; 0: an example int handle)
    adv = get_engine("fast").handle(lambda: pl.compile_for(pl.solve_block, P, Q, pl.EVENT_ROWS, SC_, ST, True, 0, 0, 0))
    for a in range(0, len(good), chunk):
        b = min(len(good), a + chunk)
        pl.solve_batch(P[a:b], Q[a:b], pl.EVENT_ROWS, SC_[a:b], ST[a:b], True, adv=adv, threads=threads)
        for k in range(a, b):
            i = good[k]
            st = ST[k]
            if int(st[pl.Stats.STATUS]) == int(pl.Status.TOO_MANY_EVENTS) and st[pl.Stats.N_EVENTS] > pl.EVENT_ROWS:
                s = pl.solve(designs[i], "fast")  # the shared event buffer was too small: alone
                results[i] = (s.scalars, s.status, s.message)
                continue
            status, message = pl.describe_stats(int(st[pl.Stats.STATUS]), st, designs[i].solver)
            results[i] = (SC_[k], status, pl.support_note(designs[i], message))
        done[0] += b - a
        if progress:
            progress(done[0])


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
    return results_to_dataset(results, designs)


def _scalar_matrix(scalars: Sequence) -> np.ndarray:
    """(designs, scalars) in the order of :data:`SCALARS`, NaN where a design has no value: from
    packed rows (:class:`magswim.analysis.outputs.SC`) or mappings of name -> value."""
    m = np.full((len(scalars), len(_SCALAR_NAMES)), np.nan)
    for i, sc in enumerate(scalars):
        if isinstance(sc, np.ndarray):
            m[i] = sc
        else:
            for key, v in sc.items():
                j = _SCALAR_INDEX.get(key)
                if j is not None:
                    m[i, j] = float(v)
    return m


def results_to_dataset(results: list[tuple], designs: Sequence[Design] | None = None) -> xr.Dataset:
    """The batch Dataset of ``(scalars, status, message)`` per design (scalars: a mapping of name
    -> value, or the pipeline's packed row); with ``designs``, the fields that differ between them
    are coordinates along ``design`` (see :func:`varied_fields`), and the warning variables
    (:func:`warning_variables`)."""
    per_design = _scalar_matrix([r[0] for r in results])
    columns = per_design.T.copy()  # one contiguous array per variable
    data = {key: ("design", columns[j], {"units": unit, "long_name": desc})
            for j, (key, (unit, desc)) in enumerate(SCALARS.items())}
    data["status"] = ("design", np.array([r[1] for r in results], dtype=object))
    data["message"] = ("design", np.array([r[2] for r in results], dtype=object))
    if designs:
        data.update(warning_variables(designs, per_design))
    coords = {"design": np.arange(len(results))}
    for path, values in varied_fields(designs or []).items():
        coords["design_name" if path == "name" else path] = ("design", *_coordinate(path, values))
    return xr.Dataset(data, coords=coords)


def warning_variables(designs: Sequence[Design | None], scalars: Sequence) -> dict:
    """The per-design warning variables (``(dims, values, attrs)`` along ``design``): the flags of
    :data:`magswim.analysis.limits.FLAGS` (``motor_stalled``, ``over_max_frequency``,
    ``torque_over_stall``: 1 yes, 0 no, -1 unknown: an invalid design, or a solve that gave no
    torque) and ``warnings``, every warning of the design joined by ``" | "`` (its plausibility
    warnings, then the motor's: :func:`magswim.analysis.limits.warnings_of`). ``scalars``: per
    design a mapping of name -> value or a packed row (:class:`magswim.analysis.outputs.SC`)."""
    from .analysis import limits

    n = len(designs)
    flag = {k: np.full(n, limits.UNKNOWN, dtype=np.int8) for k in limits.FLAGS}  # netCDF's byte
    text = np.full(n, "", dtype=object)
    cols = [_SCALAR_INDEX[k] for k in limits.MOTOR_INPUTS]
    memo: dict = {}  # section objects shared by the designs -> their plausibility warnings
    for i, (d, sc) in enumerate(zip(designs, scalars)):
        if d is None:
            continue
        if isinstance(sc, np.ndarray):
            sc = dict(zip(limits.MOTOR_INPUTS, sc[cols].tolist()))
        check = limits.motor_check(d, sc)
        for k, v in limits.flags(check).items():
            flag[k][i] = v
        text[i] = WARNING_SEPARATOR.join(limits.design_warnings(d, memo) + check.warnings)
    out = {k: ("design", flag[k], {"long_name": meaning, "flag_values": "1 yes, 0 no, -1 unknown"})
           for k, (_attr, meaning) in limits.FLAGS.items()}
    out["warnings"] = ("design", text, {"long_name": "every warning of the point (plausibility, motor), "
                                                     f"joined by {WARNING_SEPARATOR!r}"})
    return out


#: joins the warnings of one design in the ``warnings`` variable of a batch or sweep
WARNING_SEPARATOR = " | "


def varied_fields(designs: Sequence[Design]) -> dict[str, list]:
    """Dotted path -> the values, one per design, of every design field that is not the same in
    all ``designs`` (``"name"`` when the names differ)."""
    from .design import SECTIONS

    designs = list(designs)
    out: dict[str, list] = {}
    if len(designs) < 2:
        return out
    if any(d.name != designs[0].name for d in designs):
        out["name"] = [d.name for d in designs]
    for section, cls in SECTIONS.items():
        secs = [getattr(d, section) for d in designs]
        first = secs[0]
        if all(s is first or s == first for s in secs):
            continue
        for key in cls.specs():
            vals = [getattr(s, key) for s in secs]
            if any(v != vals[0] for v in vals):
                out[f"{section}.{key}"] = vals
    return out


def _coordinate(path: str, values: list) -> tuple[np.ndarray, dict]:
    """Values (numbers when every value is one; text otherwise, e.g. 'auto') and attributes."""
    if path == "name":
        return np.array(values, dtype=object), {"long_name": "design name"}
    from .design import spec_of

    spec = spec_of(path)
    attrs = {"units": spec.unit or "1", "long_name": spec.doc, "design_field": path}
    real = [isinstance(v, numbers.Real) and not isinstance(v, bool) for v in values]
    if all(real):
        ints = spec.kind == "int" and all(isinstance(v, numbers.Integral) for v in values)
        return np.array(values, dtype=np.int64 if ints else float), attrs
    text = [v if isinstance(v, str) else repr(list(v) if isinstance(v, tuple) else v) for v in values]
    return np.array(text, dtype=object), attrs


# --------------------------------------------------------------------------- ds.magswim
def attribute_name(name: str) -> str:
    """The attribute spelling of a variable or coordinate name: dots become underscores."""
    return str(name).replace(".", "_")


@xr.register_dataset_accessor("magswim")
class MagswimAccessor:
    """``ds.magswim``: the variables and coordinates of a magswim Dataset by names that work as
    attributes (and tab-complete): dots of a design-field path become underscores.

    ``ds.magswim.drive_frequency`` is ``ds["drive.frequency"]``; ``ds.magswim.thrust_total_N`` is
    ``ds["thrust_total_N"]``; ``ds.magswim["drive.frequency"]`` and
    ``ds.magswim["drive_frequency"]`` both work. ``ds.magswim.varied``: the varied design fields
    (coordinates with a ``design_field`` attribute); ``ds.magswim.names``: attribute name ->
    variable name. The Dataset itself is unchanged: its names stay the dotted paths.
    """

    def __init__(self, ds: xr.Dataset):
        self._ds = ds

    @property
    def names(self) -> dict[str, str]:
        """Attribute name -> name in the Dataset, for every variable and coordinate (an exact
        name wins over a spelling made by replacing dots)."""
        out: dict[str, str] = {}
        for name in [*self._ds.variables]:
            out.setdefault(attribute_name(name), str(name))
        for name in self._ds.variables:
            if str(name).isidentifier():
                out[str(name)] = str(name)
        return out

    @property
    def varied(self) -> tuple[str, ...]:
        """The varied design fields (dotted paths), in the Dataset's order."""
        return tuple(str(k) for k, v in self._ds.coords.items() if "design_field" in v.attrs)

    def __getitem__(self, key: str) -> xr.DataArray:
        if key in self._ds.variables:
            return self._ds[key]
        names = self.names
        if key in names:
            return self._ds[names[key]]
        raise KeyError(self._unknown(key))

    def __getattr__(self, name: str) -> xr.DataArray:
        if name.startswith("_"):
            raise AttributeError(name)
        names = self.names
        if name in names:
            return self._ds[names[name]]
        raise AttributeError(self._unknown(name))

    def _unknown(self, key: str) -> str:
        names = self.names
        low = str(key).lower()
        close = [k for k in names if low and low in k.lower()]
        close += [k for k in difflib.get_close_matches(str(key), list(names), n=3, cutoff=0.5) if k not in close]
        msg = f"this Dataset has no variable or coordinate {key!r}"
        msg += ("; did you mean " + ", ".join(repr(k) for k in close[:4]) + "?") if close else "."
        return msg + " All names: ds.magswim.names (or list(ds.variables))"

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.names))


__all__ = ["MagswimAccessor", "WARNING_SEPARATOR", "attribute_name", "results_to_dataset", "simulate_many", "varied_fields",
           "warning_variables"]
