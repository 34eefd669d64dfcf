"""Sweeps started from the studio: :func:`magswim.studies.sweep.sweep` in a background thread,
written into ``DATA/sweeps/``, its progress pushed to the browser over a websocket.

At most :data:`~magswim.web.limits.MAX_SWEEPS_RUNNING` run at once and each has at most
:data:`~magswim.web.limits.MAX_SWEEP_POINTS` points, checked before it starts (the plan is
parsed by the core, :func:`magswim.studies.plans.plan_from_options`, whose errors are the
CLI's). The sweep solves on one core (``n_workers=1``), so that the app stays responsive.
"""

from __future__ import annotations

import math
import secrets
import threading
import time
from typing import Any, Callable

import numpy as np

from ..errors import MagswimError
from . import limits as L
from .studio import FormError, build, factor, pretty_unit

#: outputs drawn against the varied field (name, label, SI unit, display unit)
CURVES = (("thrust_total_N", "mean thrust, all flaps", "N", "mN"),
          ("energy_per_revolution_robot_J", "absorbed energy / revolution, robot", "J", "mJ"),
          ("peak_torque_moving_Nm", "peak MR torque, flap moving", "N*m", "mN*m"),
          ("peak_torque_frozen_Nm", "peak MR torque, flap frozen", "N*m", "mN*m"),
          ("beats_per_minute", "beats per minute", "1/min", "1/min"),
          ("amplitude_m", "flap-magnet amplitude (peak-peak)", "m", "mm"))


class SweepRefused(MagswimError, ValueError):
    """A sweep the app does not start (too large, one already running, a bad spec)."""


def count_values(text: str) -> int:
    """How many values the grid spec ``text`` ('path=start:stop:step' or 'path=a,b,c') makes,
    found before the values are made (a tiny step would make millions); a malformed spec gets
    the core's own error from :func:`magswim.studies.plans.parse_vary`."""
    from ..studies import plans

    path, eq, rhs = text.partition("=")
    if eq and rhs.count(":") == 2:
        spec = plans.numeric_spec(path.strip())
        start, stop, step = (plans._number(path.strip(), spec, p, "--vary") for p in rhs.split(":"))
        if step != 0 and math.isfinite(step) and (stop - start) * step >= 0:
            span = (stop - start) / step
            return int(min(math.floor(span + 1e-9), 1e12)) + 1 if math.isfinite(span) else 10**12
    elif eq and ":" not in rhs:
        return rhs.count(",") + 1
    return len(plans.parse_vary(text.strip()).values)


class Job:
    def __init__(self, jid: str, session_id: str, design, vary: list[str], path):
        self.id, self.session_id, self.design, self.vary, self.path = jid, session_id, design, vary, path
        self.done, self.total = 0, 0
        self.state = "queued"  # queued, running, done, failed
        self.error = ""
        self.started = time.time()
        self.finished: float | None = None
        self.curves: dict | None = None
        #: points per status (ok, invalid, ...) of the finished sweep, and the first invalid point's message
        self.status_counts: dict[str, int] | None = None
        self.first_invalid = ""
        self._listeners: list[Callable[[dict], None]] = []
        self._lock = threading.Lock()

    def snapshot(self) -> dict:
        return {"id": self.id, "state": self.state, "done": self.done, "total": self.total, "error": self.error,
                "vary": self.vary, "design": self.design.name, "file": self.path.name if self.path else None,
                "seconds": round((self.finished or time.time()) - self.started, 2),
                "status_counts": self.status_counts, "first_invalid": self.first_invalid}

    def listen(self, callback: Callable[[dict], None]) -> Callable[[], None]:
        with self._lock:
            self._listeners.append(callback)

        def stop():
            with self._lock:
                if callback in self._listeners:
                    self._listeners.remove(callback)
        return stop

    def _emit(self) -> None:
        snap = self.snapshot()
        with self._lock:
            listeners = list(self._listeners)
        for cb in listeners:
            try:
                cb(snap)
            except Exception:  # a closed socket's callback must not stop the sweep
                pass


class SweepManager:
    def __init__(self, data):
        self.data = data
        self.jobs: dict[str, Job] = {}
        self._lock = threading.Lock()

    def running(self) -> int:
        return sum(1 for j in self.jobs.values() if j.state in ("queued", "running"))

    def start(self, session_id: str, values: dict, name: str, vary, magnet_at_tip: bool = False) -> Job:
        from ..studies.plans import plan_from_options

        if not isinstance(vary, list) or not vary or len(vary) > L.MAX_VARY:
            raise SweepRefused(f"vary: must be a list of 1 to {L.MAX_VARY} specs such as 'drive.frequency=2Hz:6Hz:0.5Hz'")
        for v in vary:
            if not isinstance(v, str) or len(v) > L.MAX_VARY_CHARS:
                raise SweepRefused(f"vary: each spec must be text of at most {L.MAX_VARY_CHARS} characters")
        design, errors, _w, general = build(values, name)
        if design is None:
            raise FormError(next(iter(errors.values()), None) or (general[0] if general else "the design is invalid"))
        n = 1
        for v in vary:
            n *= count_values(v)
        if n > L.MAX_SWEEP_POINTS:
            raise SweepRefused(f"vary: the web app runs sweeps of at most {L.MAX_SWEEP_POINTS:,} points; instead "
                               f"received {n:,} (use 'magswim sweep' for more)")
        plan = plan_from_options([v.strip() for v in vary], magnet_at_tip=bool(magnet_at_tip))
        if plan.n_points > L.MAX_SWEEP_POINTS:
            raise SweepRefused(f"vary: the web app runs sweeps of at most {L.MAX_SWEEP_POINTS:,} points; instead "
                               f"received {plan.n_points:,} (use 'magswim sweep' for more)")
        with self._lock:
            if self.running() >= L.MAX_SWEEPS_RUNNING:
                raise SweepRefused("a sweep is already running: wait for it to finish")
            stamp = time.strftime("%Y%m%d-%H%M%S")
            jid = secrets.token_hex(8)
            path = self.data.path("sweeps", f"{design.name}-{stamp}-{jid[:4]}", ".nc")
            job = Job(jid, session_id, design, list(vary), path)
            job.total = plan.n_points
            self.jobs[jid] = job
            self._forget_old()
        threading.Thread(target=self._run, args=(job, plan), name=f"magswim-sweep-{jid}", daemon=True).start()
        return job

    def _forget_old(self) -> None:
        done = [j for j in self.jobs.values() if j.state in ("done", "failed")]
        for j in sorted(done, key=lambda j: j.started)[: max(0, len(self.jobs) - L.MAX_SWEEPS_LISTED)]:
            self.jobs.pop(j.id, None)

    def _run(self, job: Job, plan) -> None:
        import warnings

        from ..errors import MagswimWarning
        from ..studies.sweep import sweep

        job.state = "running"
        job._emit()
        last = [0.0]

        def progress(done, total):
            job.done, job.total = int(done), int(total)
            now = time.monotonic()
            if now - last[0] > 0.05 or done >= total:
                last[0] = now
                job._emit()

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", MagswimWarning)
                ds = sweep(job.design, plan, out=job.path, n_workers=1, progress=progress)
            job.curves = curves(ds, plan)
            job.status_counts, job.first_invalid = point_statuses(ds, plan)
            job.state = "done"
        except MagswimError as exc:
            job.state, job.error = "failed", str(exc)
        except Exception as exc:  # noqa: BLE001 - said to the browser in one line, never a traceback
            job.state, job.error = "failed", f"the sweep failed ({type(exc).__name__}); see the server's log"
            import logging

            logging.getLogger("magswim.web").exception("sweep %s failed", job.id)
        job.finished = time.time()
        job._emit()

    def get(self, jid: str) -> Job | None:
        return self.jobs.get(jid) if isinstance(jid, str) and len(jid) <= 40 else None


def point_statuses(ds, plan) -> tuple[dict[str, int], str]:
    """({status: points} of a sweep, from its ``status_counts``; the first invalid point's
    message, with where it is), so that points the sweep could not solve are said, not just
    missing from the curves."""
    import json

    from ..design import spec_of

    status = np.ravel(np.asarray(ds["status"].values).astype(str))
    try:
        counts = {str(k): int(v) for k, v in json.loads(ds.attrs["status_counts"]).items()}
    except (KeyError, TypeError, ValueError):
        values, n = np.unique(status, return_counts=True)
        counts = {str(k): int(v) for k, v in zip(values, n)}
    bad = [i for i, st in enumerate(status) if st == "invalid"] or [i for i, st in enumerate(status) if st != "ok"]
    if not bad:
        return counts, ""
    shape = ds["status"].shape
    index = np.unravel_index(bad[0], shape)
    where = []
    for dim, i in zip(ds["status"].dims, index):
        v = float(ds[dim].values[i])
        try:
            spec = spec_of(dim)
            disp = spec.display or spec.unit
            where.append(f"{dim} = {v * factor(spec.unit, disp):.4g} {pretty_unit(disp)}".strip())
        except Exception:  # noqa: BLE001 - a coordinate that is not a design field
            where.append(f"{dim} = {v:.4g}")
    message = str(np.ravel(ds["message"].values)[bad[0]]) if "message" in ds else ""
    return counts, f"{status[bad[0]]} at {', '.join(where)}: {message}".strip()


def _num(values, scale=1.0) -> list:
    return [None if not math.isfinite(float(v)) else float(f"{float(v) * scale:.6g}") for v in np.ravel(values)]


def curves(ds, plan) -> dict:
    """The sweep's outputs against its first varied field, one line per value of the second."""
    from ..design import spec_of

    paths = list(plan.paths)
    x = paths[0]
    spec = spec_of(x)
    disp = spec.display or spec.unit
    xs = np.asarray(ds[x].values)
    xscale = factor(spec.unit, disp)
    out: dict[str, Any] = {"x": x, "x_label": f"{x} [{pretty_unit(disp)}]" if disp else x,
                           "x_values": _num(xs, xscale), "lines": [], "outputs": []}
    for name, label, unit, display in CURVES:
        out["outputs"].append({"name": name, "label": f"{label} [{pretty_unit(display)}]"})
    if len(paths) == 1:
        groups = [("", {})]
    else:
        y = paths[1]
        ys = spec_of(y)
        ydisp = ys.display or ys.unit
        yscale = factor(ys.unit, ydisp)
        groups = [(f"{y} = {float(v) * yscale:.4g} {pretty_unit(ydisp)}".strip(), {y: i})
                  for i, v in enumerate(np.asarray(ds[y].values))]
    for label, sel in groups:
        sub = ds.isel(sel) if sel else ds
        line = {"label": label, "status": [str(s) for s in np.ravel(sub["status"].values)]}
        for name, _label, unit, display in CURVES:
            scale = factor(unit, display)
            line[name] = _num(sub[name].values, scale)
        out["lines"].append(line)
    return out
