"""The compilation decorator shared by every physics kernel.

Kernels are written once, as scalar functions of floats, and compiled with numba
(``cache=True``: compiled code is kept on disk between processes). Both engines
and the post-processing call these same compiled functions, so the physics has
one source. ``MAGSWIM_NO_JIT=1`` runs them as plain Python (for debugging).
"""

from __future__ import annotations

import os

import numba

_DISABLED = os.environ.get("MAGSWIM_NO_JIT", "") == "1"


def kernel(fn):
    """Compile ``fn`` in nopython mode (cached to disk)."""
    if _DISABLED:
        return fn
    return numba.njit(cache=True, nogil=True)(fn)


def parallel_kernel(fn):
    """Compile ``fn`` with numba's parallel loops (``prange``), cached to disk."""
    if _DISABLED:
        return fn
    return numba.njit(cache=True, nogil=True, parallel=True)(fn)


def inline_kernel(fn):
    """A kernel inlined into its callers when they are compiled (numba IR inlining): for the
    small dispatch kernels in the right-hand side, where a call would cost more than the work."""
    if _DISABLED:
        return fn
    return numba.njit(cache=True, nogil=True, inline="always")(fn)
