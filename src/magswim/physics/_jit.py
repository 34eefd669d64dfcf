"""The compilation decorator shared by all of magswim's compiled code (:func:`njit`).

Kernels are written once, as scalar functions of floats, and compiled with numba
(``cache=True``: compiled code is kept on disk between processes, in :func:`cache_dir`). Both engines
and the post-processing call these same compiled functions, so the physics has
one source. ``MAGSWIM_NO_JIT=1`` runs them, the engine's loop and the pipeline as plain Python
(for debugging; as numba's own ``NUMBA_DISABLE_JIT=1`` does).
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path
from typing import Iterable

import numba

_DISABLED = os.environ.get("MAGSWIM_NO_JIT", "") == "1"
#: False under ``MAGSWIM_NO_JIT=1`` (the kernels below run as plain Python) or numba's own
#: ``NUMBA_DISABLE_JIT=1`` (numba then returns the plain functions)
JIT_ENABLED = not _DISABLED and not numba.config.DISABLE_JIT

#: the packages whose modules hold compiled code (their sources key the on-disk cache)
COMPILED_PACKAGES = ("physics", "engine", "analysis")


def source_key(root: Path | None = None) -> str:
    """A hash of the source of every module with compiled code under ``root`` (the installed
    package by default): 16 hex digits."""
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    h = hashlib.sha256()
    for sub in COMPILED_PACKAGES:
        for f in sorted((root / sub).glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> str:
    """Where numba keeps magswim's compiled code: ``magswim-<source key>`` under
    ``$NUMBA_CACHE_DIR``, else under ``$MAGSWIM_CACHE_DIR/numba``, else under the user cache
    folder. numba stamps a cached function with its own file only, so a kernel compiled with a
    callee from another module would keep the old callee after that module alone changed (an
    editable install after a ``git pull``, say): keyed by every compiled module's source, any
    change starts a fresh cache."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(cache_base(), "numba")
    return os.path.join(base, "magswim-" + _installed_key())


@functools.cache
def _installed_key() -> str:
    """:func:`source_key` of the installed package, worked out once (every decoration asks)."""
    return source_key()


def cache_base() -> str:
    """magswim's cache folder: ``$MAGSWIM_CACHE_DIR``, else the user cache folder (platformdirs:
    ~/.cache/magswim on Linux); compiled code and magnet tables live below it."""
    base = os.environ.get("MAGSWIM_CACHE_DIR")
    if base:
        return base
    import platformdirs

    return platformdirs.user_cache_dir("magswim", appauthor=False)


# ------------------------------------------------------------------ is it in the disk cache?
# Read the index file the way numba's own look-up does (``numba.core.caching.IndexDataCacheFile``:
# one ``<function>-<line>.pyXY.nbi`` per function, stamped with the numba version and the source
# file's mtime and size, that maps ``(signature, target machine, bytecode hash)`` to a data file),
# without compiling or loading anything. Fail-safe: whenever the answer is not certain (a numba
# version whose cache internals differ, a plain Python function under ``MAGSWIM_NO_JIT=1`` or
# ``NUMBA_DISABLE_JIT=1``, an unreadable cache), the answer is "no compile needed".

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


def njit(**options):
    """``numba.njit(cache=True, nogil=True, **options)``, caching in :func:`cache_dir`; the plain
    function under ``MAGSWIM_NO_JIT=1``. Every compiled function of magswim is made by it.

    numba picks a function's cache folder when the function is decorated, from its
    ``config.CACHE_DIR``; and it reads its configuration from the environment again at the next
    compile after any change of the environment, which resets ``CACHE_DIR`` to
    ``$NUMBA_CACHE_DIR`` (or to none: the ``__pycache__`` beside the source). So the folder is set
    again at each decoration: a module imported after the program changed its environment still
    caches in magswim's source-keyed folder."""
    def decorate(fn):
        if _DISABLED:
            return fn
        numba.config.CACHE_DIR = cache_dir()
        return numba.njit(cache=True, nogil=True, **options)(fn)

    return decorate


def kernel(fn):
    """Compile ``fn`` in nopython mode (cached to disk)."""
    return njit()(fn)


def inline_kernel(fn):
    """A kernel inlined into its callers when they are compiled (numba IR inlining): for the
    small dispatch kernels in the right-hand side, where a call would cost more than the work."""
    return njit(inline="always")(fn)
