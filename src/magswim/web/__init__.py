"""``magswim app``: a local web app on the core package and :mod:`magswim.operator`.

Two parts (docs/app.md): the **design studio** (a form made from the design schema, live
results as you type, Figs. 6-8, the flap animation, comparisons, sweeps, downloads) and the
**operator console** (the paper's PC interface: connect to the robot or its digital twin, set the
speed, watch the telemetry beside the model's predictions, alarms, session logs and replays).

``create_app(data)`` (:mod:`magswim.web.app`) builds the ASGI app; it reads and writes files only
in the data folder ``data`` (:mod:`magswim.web.files`) and serves only those and its own static
files. FastAPI and uvicorn are imported only here, never by ``import magswim``.
"""

from __future__ import annotations


def create_app(*args, **kwargs):
    """The web app (see :func:`magswim.web.app.create_app`)."""
    from .app import create_app as make

    return make(*args, **kwargs)


__all__ = ["create_app"]
