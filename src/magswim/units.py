"""Unit handling: one pint registry for the package, and parsing of user values.

Values are stored in SI everywhere inside magswim. Users may write ``"20 mm"``,
``"1.76 MPa"``, a pint ``Quantity`` or a plain number, which is taken as SI.
"""

from __future__ import annotations

import math
import numbers
import re

import pint

ureg = pint.UnitRegistry()
ureg.define("rev = revolution")  # as users of the robot write spindle speeds (rev/s; rpm is pint's)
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


#: the longest value string accepted (checked before anything parses it)
MAX_VALUE_CHARS = 100

# A value is a number and an optional unit, nothing else: no arithmetic is evaluated. The number
# is read by float(); the unit is a product/quotient of unit names with small integer powers
# ("mm", "kg/m^3", "A*m^2", "N s/m", "1/min"), and only then handed to pint.
_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d{1,3})?"
_NAME = r"[A-Za-z\u00b5\u03bc\u03a9\u00b0]{1,24}(?:\s*(?:\^|\*\*)\s*[+-]?\d{1,2})?"
_UNIT = rf"(?:1\s*/\s*)?{_NAME}(?:\s*[*/\u00b7]\s*{_NAME}|\s+{_NAME})*"
_VALUE = re.compile(rf"\s*({_NUMBER})\s*({_UNIT})?\s*")

#: units of a rotational speed: for a frequency field they count revolutions (240 rpm = 4 Hz,
#: 25.13 rad/s = 4 Hz, 4 rev/s = 4 Hz), not radians per second
_ANGLE_UNITS = {"radian", "degree", "revolution", "rev", "turn", "revolutions_per_minute", "revolutions_per_second",
                "arcminute", "arcsecond", "gradian", "cycle"}


def dimension_name(si_unit: str) -> str:
    return _DIMENSION_NAMES.get(si_unit, f"a quantity in {si_unit}")


def parse_quantity(value, si_unit: str, field: str, example: str | None = None) -> float:
    """Return ``value`` converted to the SI unit ``si_unit`` as a float.

    Raises :class:`magswim.errors.DesignError` naming ``field`` when the value is
    not a number, has the wrong dimension, or is NaN/infinite.
    """
    from .errors import DesignError

    example = example or (f"a number in {si_unit}" if si_unit else "a number")
    allowed = (f"{dimension_name(si_unit)} (e.g. '{example}'; a plain number is read in SI units, {si_unit})"
               if si_unit else f"{dimension_name(si_unit)} (e.g. '{example}')")
    if isinstance(value, bool):
        raise DesignError(field, value, allowed)
    if isinstance(value, numbers.Real):
        out = float(value)
    elif isinstance(value, (str, pint.Quantity)):
        if isinstance(value, str):
            q = _parse_text(value, field, allowed)
        else:
            q = value
        if not isinstance(q, pint.Quantity):  # a bare number in a string
            out = float(q)
        else:
            try:
                out = _to_si(q, si_unit)
            except pint.DimensionalityError:
                raise DesignError(
                    field, value, allowed, hint=f"it has units of {q.dimensionality}"
                ) from None
            except (OverflowError, ZeroDivisionError, ValueError):
                raise DesignError(field, value, allowed, hint="it is out of the range of numbers") from None
    else:
        raise DesignError(field, value, allowed)
    if not math.isfinite(out):
        raise DesignError(field, value, "a finite number (not NaN or infinity)")
    return out


def is_plain_number(raw) -> bool:
    """A number without a unit: a real number (not a bool), or a short string holding only a number."""
    if isinstance(raw, bool):
        return False
    if isinstance(raw, numbers.Real):
        return True
    if isinstance(raw, str) and len(raw) <= MAX_VALUE_CHARS:
        try:
            float(raw.strip())
            return True
        except ValueError:
            return False
    return False


def plain_number_hint(raw, si_unit: str, display: str) -> str:
    """For a value given as a plain number (:func:`is_plain_number`): the reminder that it was read
    in SI units, with the spelling that would give ``display``; else ''."""
    if not is_plain_number(raw) or not si_unit or display == si_unit:
        return ""
    return f" (a plain number is read in SI units, {si_unit}: for {float(raw):g} {display} write '{float(raw):g} {display}')"


def _parse_text(text: str, field: str, allowed: str):
    """A number (float) or a pint Quantity from a value string, by the grammar above."""
    from .errors import DesignError

    if len(text) > MAX_VALUE_CHARS:
        raise DesignError(field, text, allowed, hint=f"a value is at most {MAX_VALUE_CHARS} characters")
    if text.strip().lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise DesignError(field, text, "a finite number (not NaN or infinity)")
    if not any(ch.isdigit() for ch in text):
        raise DesignError(field, text, allowed, hint="a number is needed, and this has no digits")
    match = _VALUE.fullmatch(text)
    if match is None:
        raise DesignError(field, text, allowed, hint="write a number with an optional unit, e.g. '20.5 mm' "
                          "(a decimal point, no arithmetic, no thousands separators)")
    number, unit = float(match.group(1)), match.group(2)
    if not math.isfinite(number):
        raise DesignError(field, text, "a finite number (not NaN or infinity)")
    if not unit:
        return number
    try:
        return Q_(number, ureg.parse_units(unit.replace("\u00b7", "*")))
    except Exception as exc:  # pint raises several kinds of errors for unknown units
        raise DesignError(field, text, allowed, hint=f"unknown unit {unit!r} ({type(exc).__name__})") from None


def _to_si(q, si_unit: str) -> float:
    """The magnitude of ``q`` in ``si_unit``; a rotational speed given for a frequency counts
    revolutions per second."""
    if si_unit == "Hz" and any(name in _ANGLE_UNITS for name, _power in q.unit_items()):
        return float(q.to("revolution/s").magnitude)
    return float(q.to(si_unit if si_unit else "dimensionless").magnitude)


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
