"""Whether numba still has to compile the engine, so the CLI can say so before it goes quiet.

The compiled kernels use ``numba.njit(cache=True)``: the first run compiles them (tens of
seconds) and writes them to numba's on-disk cache; later runs load them in well under a
second. :func:`needs_compile` looks at that cache *without* compiling or loading anything,
reading the index file the same way numba's own look-up does
(``numba.core.caching.IndexDataCacheFile``: one ``<function>-<line>.pyXY.nbi`` per function,
stamped with the numba version and the source file's mtime and size, that maps
``(signature, target machine, bytecode hash)`` to a data file).

Everything here is fail-safe: whenever the answer is not certain (a numba version whose
cache internals differ, a plain Python function under ``MAGSWIM_NO_JIT=1`` or
``NUMBA_DISABLE_JIT=1``, an unreadable cache), it says "no compile needed", so the user
never sees a false notice. The price is a missing notice in those rare cases.

This module imports nothing heavy; numba is only touched through the dispatchers passed in.
"""

from __future__ import annotations

import os
from typing import Callable, Iterable

#: rough cold-compile time of the engine, shown in the notice (34.5 s for a first `magswim
#: simulate` on one 2-core development machine, 47-60 s on another, numba 0.68)
ENGINE_COMPILE_SECONDS = 50

NOTICE = ("compiling the engine (once, about {seconds} s; "
          "later runs load it from the disk cache) ...")


def _index_needs_compile(dispatcher) -> bool:
    """True only when ``dispatcher`` certainly has no usable on-disk cache entry.

    Raises on anything unexpected; :func:`needs_compile` turns that into ``False``.
    """
    if getattr(dispatcher, "overloads", None):
        return False  # already compiled (or loaded) in this process
    cache = getattr(dispatcher, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:
        return False  # not a caching dispatcher (NullCache), or unknown internals: cannot tell
    if not getattr(cache, "_enabled", True):
        return False
    index_path = cache_file._index_path
    if not os.path.isfile(index_path):
        return True  # never compiled with this numba/Python into this cache directory
    # numba's own reading of the index: {} when the numba version or the source stamp differ
    overloads = cache_file._load_index()
    if not overloads:
        return True
    codegen = dispatcher.targetctx.codegen()
    for key, data_name in overloads.items():
        # the key numba would compute for this signature on this machine, with this bytecode
        if cache._index_key(key[0], codegen) == key and os.path.isfile(cache_file._data_path(data_name)):
            return False
    return True  # entries exist, but none for this machine or for the current code


def needs_compile(dispatchers: Iterable) -> bool:
    """Whether any of ``dispatchers`` (made by ``numba.njit(cache=True)``) has no usable
    on-disk cache entry yet, i.e. whether calling it will compile. ``False`` when unsure."""
    for d in dispatchers:
        try:
            if _index_needs_compile(d):
                return True
        except Exception:  # noqa: BLE001 - internals of another numba version: stay quiet
            continue
    return False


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
