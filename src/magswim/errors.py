"""Exceptions raised by magswim. Every message names the field, the value and what is allowed."""

from __future__ import annotations


class MagswimError(Exception):
    """Base class of every error magswim raises on purpose."""


class MagswimWarning(UserWarning):
    """Something the user should know, that does not stop the work (e.g. a value outside the
    plausible range of its field)."""


class MagswimNote(MagswimWarning):
    """A lighter warning: what magswim assumed for the user (e.g. the tables a design file left
    out, which take their defaults)."""


#: the most characters of a received value an error message quotes
QUOTE_CHARS = 60


def _quote(value) -> str:
    """repr of a received value, cut to a short prefix (a value can be a megabyte long, or nested
    a thousand levels deep)."""
    try:
        text = repr(value) if not isinstance(value, str) else repr(value[: QUOTE_CHARS + 1])
    except RecursionError:
        return f"<a {type(value).__name__} nested too deep to show>"
    except ValueError:  # an int too long to print (Python limits int -> str to 4300 digits)
        return f"<an integer of {value.bit_length():,} bits>" if isinstance(value, int) else f"<a {type(value).__name__}>"
    if len(text) > QUOTE_CHARS:
        size = f"{len(value):,} characters" if isinstance(value, str) else type(value).__name__
        return f"{text[:QUOTE_CHARS]}... ({size})"
    return text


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
        msg = f"{field}: must be {allowed}; instead received {_quote(value)}"
        if hint:
            msg += f". {hint}"
        super().__init__(msg)


class DesignFileError(MagswimError, ValueError):
    """A design file cannot be read (syntax error, wrong structure)."""


class SimulationError(MagswimError, RuntimeError):
    """The integration failed (the result object carries the solver message)."""
