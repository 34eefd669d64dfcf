"""Bounded parsing of values: a number with an optional unit, nothing evaluated, checked before
the unit library sees it; rotational speeds as frequencies."""

import pytest

import magswim
from magswim.errors import QUOTE_CHARS, DesignError
from magswim.units import MAX_VALUE_CHARS, parse_quantity


@pytest.mark.parametrize("text, unit, si", [
    ("20 mm", "m", 0.02), ("1.76 MPa", "Pa", 1.76e6), ("7.5e-05 A*m^2", "A*m^2", 7.5e-5),
    ("1000 kg/m^3", "kg/m^3", 1000.0), ("4.22 N*s/m", "N*s/m", 4.22), ("4.22 N s/m", "N*s/m", 4.22),
    ("5.2Hz", "Hz", 5.2), ("-0.5 rad", "rad", -0.5), (".5 mm", "m", 5e-4), ("30", "m", 30.0),
])
def test_numbers_with_units_parse(text, unit, si):
    assert parse_quantity(text, unit, "x") == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize("text", ["240 rpm", "4 rev/s", "25.132741228718345 rad/s", "4 Hz", "1440 deg/s"])
def test_a_spindle_speed_counts_revolutions(text):
    """rpm, rev/s, rad/s and deg/s give the spindle frequency in revolutions per second (pint
    alone would turn 240 rpm into 25.13 Hz, taking a revolution as 2 pi)."""
    assert parse_quantity(text, "Hz", "drive.frequency") == pytest.approx(4.0, rel=1e-12)
    assert magswim.Design().with_changes({"drive.frequency": text}).drive.frequency == pytest.approx(4.0, rel=1e-12)


@pytest.mark.parametrize("text, why", [
    ("10**10**10 g", "arithmetic"), ("(10**10)**(10**10) MPa", "arithmetic"), ("9**9**9 mm", "arithmetic"),
    ("2*3 mm", "arithmetic"), ("20,5 mm", "decimal comma"), ("0.96.5.1 g", "two decimal points"),
    ("2_000 mm", "digit separator"), ("20\x00 mm", "NUL"), ("20 mm\u202e", "bidi control"),
    ("20\u200b mm", "zero-width space"), ("1e400 mm", "overflow"), ("mm", "no number"),
    ("20 furlongs_per_fortnight_x", "unknown unit"),
])
def test_anything_else_is_refused_with_the_field_named(text, why):
    with pytest.raises(DesignError, match=r"^flap\.length: must be "):
        parse_quantity(text, "m", "flap.length")


def test_long_values_are_refused_at_once_and_quoted_short():
    """The length is checked before anything parses the value (how fast that is:
    benchmarks/parsing.py)."""
    huge = "9" * 1_000_000
    with pytest.raises(DesignError) as err:
        magswim.Design().with_changes({"flap.length": huge})
    msg = str(err.value)
    assert f"at most {MAX_VALUE_CHARS} characters" in msg and "1,000,000 characters" in msg
    assert len(msg) < 400 and msg.count("9") < QUOTE_CHARS + 5


def test_a_deeply_nested_value_is_described_not_recursed():
    nested = []
    for _ in range(100_000):
        nested = [nested]
    with pytest.raises(DesignError) as err:
        magswim.Design().with_changes({"flap.length": nested})
    assert "flap.length" in str(err.value) and len(str(err.value)) < 400


def test_a_huge_integer_is_quoted_by_its_size():
    with pytest.raises(DesignError) as err:
        magswim.Design().with_changes({"rotor.n_magnets": 10**5000})
    assert "rotor.n_magnets" in str(err.value) and "bits" in str(err.value)


def test_the_rule_precision_has_a_floor():
    with pytest.raises(DesignError, match="contact.damping_precision"):
        magswim.Design().with_changes({"contact.damping_precision": 1e-16})
