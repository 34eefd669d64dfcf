"""The paper's rule for the contact damping C_c (Sec. III-A6).

"C_c is increased until the no-penetration condition is obtained", while
dissipating as little as possible: the smallest C_c (to ``contact.damping_precision``)
for which the flap magnet never goes more than ``contact.penetration_tolerance``
below the wall z0 during the whole run. Penetration falls monotonically as C_c
grows, so a bracketing search (doubling, then geometric bisection) needs few
solves, and each failing solve stops at the first penetration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..physics import model as m
from .steady import run_periodic


@dataclass(frozen=True)
class ContactRule:
    damping: float  # chosen C_c [N s/m]
    penetration: float  # penetration below z0 it leaves [m]
    solves: int  # number of runs used
    inactive: bool  # True when no C_c is needed (the flap never penetrates)
    history: tuple = field(default=())  # ((C_c, passed), ...)


def _penetrates(design, engine, phase0, cc):
    p = m.pack_parameters(design, cc, phase0)
    run = run_periodic(design, engine, p, stop_on_penetration=True, with_window=False)
    z0 = p[m.P_Z0]
    pen = max(0.0, z0 - run.zmin_run)
    return run.status in ("stopped", "penetrated"), pen, run


def choose_contact_damping(design, engine, phase0: float) -> ContactRule:
    """Apply the paper's rule; returns the chosen C_c and the penetration it leaves."""
    d = design.derived
    prec = design.contact.damping_precision
    # a physical first guess: stop a flap arriving at ~ the stroke speed within the band
    v = max(design.fluid.reference_stroke, d.contact_band) / (d.tau_m / 2)
    c0 = d.equivalent_mass * v / d.contact_band
    history = []
    solves = 0
    lo, hi = None, None
    pen_hi = None
    c = c0
    for _ in range(60):
        solves += 1
        fail, pen, _run = _penetrates(design, engine, phase0, c)
        history.append((c, not fail))
        if fail:
            lo = c
            if hi is not None:
                break
            c *= 4.0
        else:
            hi, pen_hi = c, pen
            if lo is not None:
                break
            if c < c0 * 1e-4:
                return ContactRule(c, pen, solves, True, tuple(history))
            c /= 4.0
    if hi is None:
        raise RuntimeError(f"contact.damping: no C_c up to {c:g} N s/m prevents penetration")
    while hi / lo > 1.0 + prec:
        c = math.sqrt(lo * hi)
        solves += 1
        fail, pen, _run = _penetrates(design, engine, phase0, c)
        history.append((c, not fail))
        if fail:
            lo = c
        else:
            hi, pen_hi = c, pen
    return ContactRule(hi, pen_hi, solves, False, tuple(history))
