"""The one table of status codes and messages, shared by the integrators, the pipeline,
the batch and the result (as scipy's ``MESSAGES`` dict serves every ``OdeSolver``).

A code is what the compiled code returns; :data:`NAMES` gives the result's ``status``
string and :data:`MESSAGES` the text (``str.format`` fields: ``cycle``, ``periods``,
``max_periods``, ``damping``, ``max_steps``, ``t``, ``z_mm``, ``zd``, ``rtol``).
"""

from __future__ import annotations

import functools
import string
from enum import IntEnum


class Status(IntEnum):
    OK = 0  # periodic steady state found (an interval: integrated to its end)
    NOT_PERIODIC = 1  # no periodic steady state within solver.max_periods
    PENETRATED = 2  # fell through the contact band (below z0 - delta_c)
    STOPPED = 3  # stopped at the first penetration beyond the tolerance (C_c search)
    STEP_FAILED = 4  # required step size below the spacing of floating-point numbers
    TOO_MANY_EVENTS = 5  # too many mode switches in one interval, or the event buffer is full
    NO_DAMPING = 6  # the C_c rule found no damping that prevents penetration
    BUDGET = 7  # the work budget solver.max_steps (steps + located events) is spent


#: the result's ``status`` for each code
NAMES = {
    Status.OK: "ok",
    Status.NOT_PERIODIC: "not_periodic",
    Status.PENETRATED: "penetrated",
    Status.STOPPED: "stopped",
    Status.STEP_FAILED: "failed",
    Status.TOO_MANY_EVENTS: "failed",
    Status.NO_DAMPING: "failed",
    Status.BUDGET: "budget",
}

#: the result's ``message`` for each code
MESSAGES = {
    Status.OK: "periodic steady state (cycle of {cycle} period(s)) after {periods} periods",
    Status.NOT_PERIODIC: "no periodic steady state within solver.max_periods = {max_periods}",
    Status.PENETRATED: "the flap magnet went through the wall (below z0 - delta_c): raise contact.damping",
    Status.STOPPED: "stopped at the first penetration beyond the tolerance",
    Status.STEP_FAILED: ("integration failed at t = {t:.6g} s (z = {z_mm:.6g} mm, z' = {zd:.4g} m/s) after {periods} "
                         "period(s): the step it needs is below the spacing of floating-point numbers; loosen "
                         "solver.rtol (now {rtol:g}), set contact.damping to a number, or check that the magnets are not "
                         "far stronger than the flap is stiff (magswim info shows both)"),
    Status.TOO_MANY_EVENTS: ("integration failed at t = {t:.6g} s (z = {z_mm:.6g} mm, z' = {zd:.4g} m/s) after {periods} "
                             "period(s): too many contact-mode switches (the flap chatters at the wall); set "
                             "contact.damping to a number (more damping ends the chatter) or loosen solver.rtol"),
    Status.NO_DAMPING: ("contact.damping: no C_c up to {damping:g} N s/m prevents penetration; "
                        "set contact.damping to a number, or check rotor.closest_distance and the magnets"),
    Status.BUDGET: ("work budget spent: solver.max_steps = {max_steps} steps and events used up in period {periods} "
                    "at t = {t:.6g} s; the flap's motion is finer than the budget allows: raise solver.max_steps, "
                    "or loosen solver.rtol or solver.steady_tolerance"),
}


#: the fields each message reads
FIELDS = {code: tuple(name for _text, name, _spec, _conv in string.Formatter().parse(text) if name)
          for code, text in MESSAGES.items()}

_DEFAULTS = {"cycle": 0, "periods": 0, "max_periods": "?", "damping": float("nan"), "max_steps": "?",
             "t": float("nan"), "z_mm": float("nan"), "zd": float("nan"), "rtol": float("nan")}


def describe(code: int, **fields) -> tuple[str, str]:
    """(status, message) for ``code`` with the message's fields filled in (each distinct message
    is formatted once: a batch of steady solves shares a handful)."""
    code = Status(int(code))
    return _describe(code, tuple(fields.get(k, _DEFAULTS[k]) for k in FIELDS[code]))


@functools.lru_cache(maxsize=4096)
def _describe(code: Status, values: tuple) -> tuple[str, str]:
    return NAMES[code], MESSAGES[code].format(**dict(zip(FIELDS[code], values)))
