"""Exceptions raised by magswim. Every message names the field, the value and what is allowed."""

from __future__ import annotations


class MagswimError(Exception):
    """Base class of every error magswim raises on purpose."""


class DesignError(MagswimError, ValueError):
    """A design value is invalid.

    Attributes
    ----------
    field : str
        Dotted path of the offending field, e.g. ``"flap.length"``.
    value : object
        The value that was received.
    allowed : str
        Human-readable description of what is allowed.
    """

    def __init__(self, field: str, value, allowed: str, hint: str = ""):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.hint = hint
        msg = f"{field}: must be {allowed}; instead received {value!r}"
        if hint:
            msg += f". {hint}"
        super().__init__(msg)


class DesignFileError(MagswimError, ValueError):
    """A design file cannot be read (syntax error, wrong structure)."""


class SimulationError(MagswimError, RuntimeError):
    """The integration failed (the result object carries the solver message)."""
