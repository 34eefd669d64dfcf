"""Unit handling: one pint registry for the package, and parsing of user values.

Values are stored in SI everywhere inside magswim. Users may write ``"20 mm"``,
``"1.76 MPa"``, a pint ``Quantity`` or a plain number, which is taken as SI.
"""

from __future__ import annotations

import math
import numbers

import pint

ureg = pint.UnitRegistry()
Q_ = ureg.Quantity

# Names of dimensions used in error messages, keyed by SI unit string.
_DIMENSION_NAMES = {
    "m": "a length",
    "Pa": "a pressure (Young's modulus)",
    "kg/m^3": "a density",
    "kg": "a mass",
    "A*m^2": "a magnetic dipole moment",
    "Hz": "a frequency",
    "m^2/s": "a kinematic viscosity",
    "N*s/m": "a damping coefficient",
    "N*m": "a torque",
    "V": "a voltage",
    "C": "an electric charge (battery capacity)",
    "rad": "an angle",
    "s": "a time",
    "N": "a force",
    "T": "a magnetic flux density",
    "": "a dimensionless number",
}


def dimension_name(si_unit: str) -> str:
    return _DIMENSION_NAMES.get(si_unit, f"a quantity in {si_unit}")


def parse_quantity(value, si_unit: str, field: str, example: str | None = None) -> float:
    """Return ``value`` converted to the SI unit ``si_unit`` as a float.

    Raises :class:`magswim.errors.DesignError` naming ``field`` when the value is
    not a number, has the wrong dimension, or is NaN/infinite.
    """
    from .errors import DesignError

    example = example or (f"a number in {si_unit}" if si_unit else "a number")
    allowed = f"{dimension_name(si_unit)} (e.g. '{example}', or a plain number in {si_unit or 'SI'})"
    if isinstance(value, bool):
        raise DesignError(field, value, allowed)
    if isinstance(value, numbers.Real):
        out = float(value)
    elif isinstance(value, (str, pint.Quantity)):
        if isinstance(value, str) and not any(ch.isdigit() for ch in value):
            raise DesignError(field, value, allowed, hint="a number is needed (a bare unit is not a value)")
        try:
            q = Q_(value) if isinstance(value, str) else value
        except Exception as exc:  # pint raises many kinds of errors on bad strings
            raise DesignError(field, value, allowed, hint=f"could not parse it ({type(exc).__name__})") from None
        if not isinstance(q, pint.Quantity):  # a bare number in a string
            out = float(q)
        else:
            try:
                out = float(q.to(si_unit if si_unit else "dimensionless").magnitude)
            except pint.DimensionalityError:
                raise DesignError(
                    field, value, allowed, hint=f"it has units of {q.dimensionality}"
                ) from None
    else:
        raise DesignError(field, value, allowed)
    if not math.isfinite(out):
        raise DesignError(field, value, "a finite number (not NaN or infinity)")
    return out


def format_quantity(value_si: float, si_unit: str, display_unit: str) -> str:
    """Format an SI value in ``display_unit``, losslessly when possible.

    Returns the display form (e.g. ``"20 mm"``) when parsing it back gives exactly
    the same float, otherwise the SI value with ``repr`` precision.
    """
    if not si_unit:
        return repr(float(value_si))
    if display_unit and display_unit != si_unit:
        mag = Q_(value_si, si_unit).to(display_unit).magnitude
        for cand in (f"{mag:.12g}", repr(float(mag))):
            text = f"{cand} {display_unit}"
            try:
                back = float(Q_(text).to(si_unit).magnitude)
            except Exception:
                continue
            if back == value_si:
                return text
    return f"{float(value_si)!r} {si_unit}"


def pretty(value_si: float, si_unit: str, display_unit: str, digits: int = 4) -> str:
    """A short human form for tables, e.g. ``'18.41 mm'``."""
    if not si_unit:
        return f"{value_si:.{digits}g}"
    unit = display_unit or si_unit
    mag = Q_(value_si, si_unit).to(unit).magnitude if unit != si_unit else value_si
    return f"{mag:.{digits}g} {unit}"
