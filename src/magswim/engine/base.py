"""The interface every integration engine implements.

An engine advances the hybrid model (see :mod:`magswim.physics.model`) from one
time to another, locating every mode switch, and reports what happened. The
periodic-steady-state driver (:mod:`magswim.analysis.steady`) is shared by all
engines, so they differ only in how they integrate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Advance:
    """What one call to :meth:`Engine.advance` returns."""

    y: np.ndarray  # state at t1, shape (N_STATE,)
    contact: int
    h: int
    t: float  # time reached (t1, or earlier if stopped by a penetration event)
    events: list  # [(t, kind, z, zd)] in time order
    samples: np.ndarray | None  # (len(sample_times), 2): z, z' at the requested times
    zmin: float  # smallest z reached in the interval
    zmax: float  # largest z reached
    zdmin: float
    zdmax: float
    stopped: bool = False  # a terminal penetration event ended the interval
    nfev: int = 0
    nsteps: int = 0
    nrejected: int = 0
    status: str = "ok"
    message: str = ""


@dataclass
class EngineStats:
    nfev: int = 0
    nsteps: int = 0
    nrejected: int = 0
    nevents: int = 0
    extra: dict = field(default_factory=dict)

    def add(self, adv: Advance) -> None:
        self.nfev += adv.nfev
        self.nsteps += adv.nsteps
        self.nrejected += adv.nrejected
        self.nevents += len(adv.events)


class Engine:
    """Abstract engine. Concrete engines implement :meth:`advance`."""

    name = "abstract"

    def __init__(self, rtol: float = 1e-8):
        self.rtol = rtol

    def advance(self, p, y, contact, h, t0, t1, sample_times=None, stop_on_penetration=False) -> Advance:
        raise NotImplementedError


def state_scales(p) -> np.ndarray:
    """Absolute-tolerance scales of the state components (atol_i = rtol * scale_i)."""
    from ..physics import model as m

    z0 = p[m.P_Z0]
    w = p[m.P_OMEGA] * p[m.P_NM]
    energy = p[m.P_KB] * z0 * z0
    scales = np.array([z0, z0 * w, energy, energy, energy, (z0 * w) ** 2 / w, energy, energy, energy])
    return scales
