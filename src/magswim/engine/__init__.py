"""Integration engines. ``get_engine(name, rtol)`` returns one by name."""

from __future__ import annotations

from .base import Advance, Engine, EngineStats
from .fast import FastEngine
from .reference import ReferenceEngine

ENGINES = {"fast": FastEngine, "reference": ReferenceEngine}


def get_engine(name: str, rtol: float, **options) -> Engine:
    """The engine ``name`` with relative tolerance ``rtol``; ``options`` go to the fast engine
    (``stiff``, ``shooting``) and are ignored by the reference."""
    from ..errors import DesignError

    try:
        cls = ENGINES[name]
    except KeyError:
        raise DesignError("solver.engine", name, "one of " + ", ".join(repr(k) for k in ENGINES)) from None
    if cls is FastEngine:
        return cls(rtol, **options)
    return cls(rtol)


def engine_for(design) -> Engine:
    """The engine a design's solver section asks for."""
    sol = design.solver
    return get_engine(sol.engine, sol.rtol, stiff=sol.stiff_contact)


__all__ = ["Advance", "Engine", "EngineStats", "ReferenceEngine", "FastEngine", "ENGINES", "get_engine", "engine_for"]
