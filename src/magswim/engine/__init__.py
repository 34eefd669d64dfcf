"""Integration engines. ``get_engine(name, rtol)`` returns one by name."""

from __future__ import annotations

from .base import Advance, Engine, EngineStats
from .fast import FastEngine
from .reference import ReferenceEngine

ENGINES = {"fast": FastEngine, "reference": ReferenceEngine}


def get_engine(name: str, rtol: float) -> Engine:
    from ..errors import DesignError

    try:
        cls = ENGINES[name]
    except KeyError:
        raise DesignError("solver.engine", name, "one of " + ", ".join(repr(k) for k in ENGINES)) from None
    return cls(rtol)


__all__ = ["Advance", "Engine", "EngineStats", "ReferenceEngine", "FastEngine", "ENGINES", "get_engine"]
