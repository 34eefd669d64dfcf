"""Integration engines. ``get_engine(name, rtol)`` returns one by name."""

from __future__ import annotations

from .base import Advance, Engine, EngineStats
from .reference import ReferenceEngine

ENGINES = {"reference": ReferenceEngine}


def get_engine(name: str, rtol: float) -> Engine:
    from ..errors import DesignError

    try:
        cls = ENGINES[name]
    except KeyError:
        raise DesignError("solver.engine", name, "one of " + ", ".join(repr(k) for k in ENGINES)) from None
    return cls(rtol)


__all__ = ["Advance", "Engine", "EngineStats", "ReferenceEngine", "ENGINES", "get_engine"]
