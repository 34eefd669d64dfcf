"""Whether numba still has to compile the engine, so the CLI can say so before it goes quiet.

The compiled kernels use ``numba.njit(cache=True)``: the first run compiles them (tens of
seconds) and writes them to numba's on-disk cache; later runs load them in well under a
second. :func:`needs_compile` (:func:`magswim.physics._jit.needs_compile`) looks at that cache
*without* compiling or loading anything.

Everything here is fail-safe: whenever the answer is not certain, it says "no compile needed",
so the user never sees a false notice. The price is a missing notice in those rare cases.
"""

from __future__ import annotations

from typing import Callable, Iterable

from .physics._jit import needs_compile

#: rough cold-compile time of the engine, shown in the notice (numba 0.68: 25-40 s on two cores,
#: the integrator compiled by a second process meanwhile; about 40 s on one)
ENGINE_COMPILE_SECONDS = 30

NOTICE = ("compiling the engine (once, about {seconds} s; "
          "later runs load it from the disk cache) ...")


def compile_notice(dispatchers: Iterable, echo: Callable[[str], object],
                   seconds: float = ENGINE_COMPILE_SECONDS) -> bool:
    """Call ``echo(message)`` when :func:`needs_compile` says the dispatchers will compile.

    Returns whether the notice was given. Never raises because of the cache check.
    """
    try:
        needed = needs_compile(list(dispatchers))
    except Exception:  # noqa: BLE001 - e.g. a failing iterable: no notice rather than a crash
        return False
    if needed:
        echo(NOTICE.format(seconds=f"{seconds:g}"))
    return needed


def engine_notice(echo: Callable[[str], object], engine: str | None = None) -> bool:
    """The compile notice for what ``simulate`` compiles (``magswim.api.entry_points()``: the
    pipeline and the engine's loop).

    Skipped (``False``) for the scipy ``reference`` engine, and when the entry points cannot be
    listed.
    """
    if engine == "reference":
        return False
    try:
        from magswim.api import entry_points

        dispatchers = entry_points()
    except Exception:  # noqa: BLE001 - a broken import surfaces later, with its real error
        return False
    return compile_notice(dispatchers, echo)
