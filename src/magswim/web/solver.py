"""The studio's solves, in a worker process of their own.

The app's process holds the robot links (each a thread, and a digital twin's thread for "sim"),
the websockets and the event loop; a solve there would wait for the interpreter lock behind all
of them. So each design update is solved in a worker process (``spawn``ed, so that no thread of
the server is copied into it) and comes back as JSON bytes, ready to send. A worker that dies
(a crash in compiled code) or takes longer than :data:`TIMEOUT_S` is replaced, and the browser
is told so in one line. ``processes=0`` solves in the server's thread pool instead (tests, and
machines where a second process is not wanted).
"""

from __future__ import annotations

import asyncio
import atexit
import concurrent.futures as cf
import json
import multiprocessing as mp
import threading

from starlette.concurrency import run_in_threadpool

from ..errors import MagswimError

#: the longest a design update may take in the worker [s] (the solver bounds keep it far below)
TIMEOUT_S = 60.0


class SolverError(MagswimError, RuntimeError):
    """The solver process failed (it is restarted); the message says what to do."""


def _finite(v):
    if isinstance(v, float):
        return v if v == v and v not in (float("inf"), float("-inf")) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def json_bytes(content) -> bytes:
    """Compact JSON; NaN and infinities (never expected) become null instead of invalid JSON."""
    try:
        text = json.dumps(content, ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    except ValueError:
        text = json.dumps(_finite(content), ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    return text.encode("utf-8")


def evaluate_json(values, name, with_animation: bool) -> bytes:
    """:func:`magswim.web.studio.evaluate` as JSON bytes; a magswim error comes back as a
    :class:`~magswim.web.studio.FormError` with its message (it pickles whatever its type)."""
    from .studio import FormError, evaluate

    try:
        return json_bytes(evaluate(values, name, with_animation))
    except MagswimError as exc:
        raise FormError(str(exc)) from None


def compare_json(a, b) -> bytes:
    from .studio import FormError, evaluate

    try:
        return json_bytes({"a": evaluate(*a, False), "b": evaluate(*b, False)})
    except MagswimError as exc:
        raise FormError(str(exc)) from None


def _worker_init(parent: int) -> None:
    """In each worker: end when the app's process is gone (even one that was killed), so that no
    worker outlives its server."""
    import os
    import time

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(0)
            time.sleep(1.0)

    threading.Thread(target=watch, name="magswim-solver-watch", daemon=True).start()


def _warm() -> bool:
    """Load the compiled engine in the worker (its first solve), before any browser waits for it."""
    import warnings

    from ..errors import MagswimWarning
    from .studio import Design, evaluate, form_values

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagswimWarning)
        form = form_values(Design(name="warm-up"))
        evaluate({p: v["exact"] for p, v in form["values"].items()}, "warm-up", True)
    return True


class Solver:
    """Runs the studio's solves: in one worker process (``processes=1``, the default) or in the
    server's thread pool (``processes=0``)."""

    def __init__(self, processes: int = 1):
        if isinstance(processes, bool) or processes not in (0, 1, 2):
            raise SolverError(f"solver processes: must be 0, 1 or 2; instead received {processes!r}")
        self.processes = processes
        self._pool: cf.ProcessPoolExecutor | None = None
        self._lock = threading.RLock()
        self._busy = 0  # jobs submitted and not finished
        atexit.register(self.close)

    def _get(self) -> cf.ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                import os

                self._pool = cf.ProcessPoolExecutor(self.processes, mp_context=mp.get_context("spawn"),
                                                    initializer=_worker_init, initargs=(os.getpid(),))
                self._track(self._pool.submit(_warm))
            return self._pool

    def _track(self, fut) -> None:
        with self._lock:
            self._busy += 1

        def done(_f):
            with self._lock:
                self._busy -= 1

        fut.add_done_callback(done)

    def warm(self) -> None:
        if self.processes:
            self._get()

    def _replace(self, pool) -> None:
        with self._lock:
            if self._pool is pool:
                self._pool = None
        _stop(pool)

    async def run(self, fn, *args) -> bytes:
        if not self.processes:
            return await run_in_threadpool(fn, *args)
        pool = self._get()
        try:
            cfut = pool.submit(fn, *args)
            self._track(cfut)
            return await asyncio.wait_for(asyncio.wrap_future(cfut), TIMEOUT_S)
        except cf.process.BrokenProcessPool:
            self._replace(pool)
            raise SolverError("the solver process stopped unexpectedly; it was restarted: try again") from None
        except asyncio.TimeoutError:
            self._replace(pool)
            raise SolverError(f"the solve took longer than {TIMEOUT_S:g} s and was stopped; the solver was "
                              "restarted (lower solver.max_steps or solver.samples_per_period)") from None

    def close(self) -> None:
        """Stop the worker (a solve under way is abandoned) and wait for it to go."""
        with self._lock:
            pool, self._pool = self._pool, None
            busy = self._busy
        if pool is None:
            return
        if busy:
            _stop(pool)
        else:
            pool.shutdown(wait=True)  # idle: the worker is told to go, and goes


def _stop(pool) -> None:
    """End a pool's workers now (a stuck or busy worker is terminated, not waited for)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.terminate()
        except Exception:  # noqa: BLE001 - it may be gone already
            pass
    for p in procs:
        try:
            p.join(timeout=5)
        except Exception:  # noqa: BLE001
            pass
