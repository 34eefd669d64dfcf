"""Integration engines: one contract, two implementations.

An engine is an ``advance`` function with the contract of :func:`magswim.engine._loop.advance`
(integrate the hybrid model over an interval, locating every mode switch, sampling the dense
output, recording events) plus a name and a description. The pipeline that turns intervals
into a steady state, a C_c and outputs is written once, above the engines
(:mod:`magswim.analysis.pipeline`):

* ``"fast"`` (the default): the compiled segment and event loop over the named steppers of
  :data:`STEPPERS` (Dormand-Prince 5(4); Radau IIA in the resting contact phase), run by the
  compiled pipeline;
* ``"reference"``: scipy's ``solve_ivp`` (RK45), run by the same pipeline through the Python
  interpreter: an independent check of the integration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import _loop, reference
from ._common import state_scales
from ._loop import N_REC, STEPPERS, Rec
from .status import MESSAGES, NAMES, Status, describe


@dataclass(frozen=True)
class Engine:
    name: str
    method: str  # what integrates, in words
    advance: Callable  # the contract of magswim.engine._loop.advance
    compiled: bool  # True: the pipeline runs compiled around it
    steppers: dict | None = None  # stepper name -> what it adds to ``method`` (None: steppers ignored)

    def handle(self, meanwhile=None):
        """The integrator as the pipeline takes it (its last argument): for the compiled engine
        the address of the compiled loop (:func:`magswim.engine._loop.handle`, which runs
        ``meanwhile``, the caller's own compiling, beside the loop's), else ``advance``."""
        return _loop.handle(meanwhile) if self.compiled else self.advance

    def describe(self, stepper: str) -> str:
        """The method in words with ``stepper`` (a key of :data:`STEPPERS`, or "quasi_static")."""
        if stepper == "quasi_static":
            return "Radau IIA (5) throughout (quasi-static regime), " + self.method.partition(", ")[2]
        return self.method + (self.steppers or {}).get(stepper, "")


ENGINES = {
    "fast": Engine("fast", "RK45 (Dormand-Prince 5(4)), compiled", _loop.advance, True,
                   {"radau": " + Radau IIA (5) in the resting contact phase", "dopri5": ""}),
    "reference": Engine("reference", "RK45 (Dormand-Prince 5(4)), scipy solve_ivp", reference.advance, False),
}


def get_engine(name: str) -> Engine:
    """The engine called ``name``."""
    from ..errors import DesignError

    try:
        return ENGINES[name]
    except KeyError:
        raise DesignError("solver.engine", name, "one of " + ", ".join(repr(k) for k in ENGINES)) from None


@dataclass
class Interval:
    """What :func:`integrate` returns: one ``advance`` over [t0, t1] (SI)."""

    code: int  # Status
    y: np.ndarray  # the state reached
    t: float  # the time reached (t1, or earlier when a terminal event stopped the run)
    contact: int
    h: int
    events: np.ndarray  # (n, 4): t, kind, z, z'
    samples: np.ndarray  # (len(sample_times), 2): z, z'
    rec: np.ndarray  # the Rec layout

    @property
    def status(self) -> str:
        return NAMES[Status(self.code)]

    @property
    def stopped(self) -> bool:
        return bool(self.rec[Rec.STOPPED])

    def __getitem__(self, field: Rec) -> float:
        return float(self.rec[field])


def integrate(engine, p, y0, contact, h, t0, t1, rtol, sample_times=None, stop_on_penetration=False,
              stepper="radau", event_rows=4096) -> Interval:
    """One ``advance`` of ``engine`` (a name or an :class:`Engine`) from (t0, y0) in mode
    (contact, h) to t1, with atol = rtol * the pipeline's state scales."""
    from ..physics import model as m

    eng = get_engine(engine) if isinstance(engine, str) else engine
    p = np.ascontiguousarray(p, dtype=float)
    st = np.zeros(0) if sample_times is None else np.ascontiguousarray(sample_times, dtype=float)
    atol = rtol * state_scales(p)
    samples = np.full((st.shape[0], 2), np.nan)
    y_out = np.empty(m.N_STATE)
    rec = np.zeros(N_REC)
    while True:
        ev = np.empty((event_rows, 4))
        code = int(eng.advance(p, np.asarray(y0, dtype=float), int(contact), int(h), float(t0), float(t1), float(rtol),
                               atol, st, bool(stop_on_penetration), ev, samples, y_out, rec, _loop.stepper_code(stepper)))
        n = int(rec[Rec.N_EVENTS])
        if n <= event_rows:
            break
        event_rows = 2 * n
    return Interval(code, y_out, float(rec[Rec.T]), int(rec[Rec.CONTACT]), int(rec[Rec.H]), ev[:n].copy(), samples,
                    rec.copy())


def entry_points() -> list:
    """The engine's top-level compiled functions (to tell whether compiling is needed)."""
    return [_loop.advance]


__all__ = ["ENGINES", "Engine", "Interval", "integrate", "MESSAGES", "NAMES", "N_REC", "Rec", "STEPPERS", "Status", "describe",
           "entry_points", "get_engine"]
