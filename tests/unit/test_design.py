"""Design objects and files: validation, messages, round trips."""

import math

import pytest

import magswim
from magswim import DesignError, DesignFileError, load_design, save_design
from magswim.design import Design, update_design_file


def test_example_has_every_paper_value(prototype):
    d = prototype
    assert d.flap.length == pytest.approx(0.020)
    assert d.flap.youngs_modulus == pytest.approx(1.76e6)
    assert d.magnets.dipole_moment == pytest.approx(9.11e-3)
    assert d.rotor.n_magnets == 4
    assert d.fluid.drag_coefficient == pytest.approx(0.3)
    assert d.derived.rest_position == pytest.approx(5.045e-3 + 3.2e-3)
    assert d.derived.magnet_position == pytest.approx(0.020 - 3.18e-3 / 2)


def test_example_equals_defaults_where_the_file_states_defaults(prototype):
    # the example writes the derived-by-default values out explicitly; they must be what the rules give
    default = Design()
    for k, v in vars(default.derived).items():
        w = getattr(prototype.derived, k)
        assert w == pytest.approx(v, rel=1e-12) if isinstance(v, float) else w == v, k


def test_round_trip(tmp_path, prototype):
    path = save_design(prototype, tmp_path / "d.toml")
    assert load_design(path) == prototype
    odd = prototype.with_changes({"flap.length": 0.1 + 0.2, "magnets.orientation": [1, -1, 1, -1]})
    assert load_design(save_design(odd, tmp_path / "e.toml")) == odd


def test_with_changes_is_a_copy(prototype):
    d2 = prototype.with_changes({"flap.length": "25 mm", "flap.magnet_position": "23.41 mm"})
    assert d2.flap.length == pytest.approx(0.025)
    assert prototype.flap.length == pytest.approx(0.020)
    assert d2.derived.stiffness < prototype.derived.stiffness


@pytest.mark.parametrize(
    "changes, field, words",
    [
        ({"flap.lenght": "20 mm"}, "flap.lenght", "did you mean 'length'"),
        ({"flap.length": "20 kg"}, "flap.length", "a length"),
        ({"flap.length": "-2 mm"}, "flap.length", ">= 0.0001"),
        ({"flap.width": 0}, "flap.width", ">= 1e-05"),
        ({"flap.magnet_position": "25 mm"}, "flap.magnet_position", "flap.length - magnets.length/2"),
        ({"rotor.closest_distance": "1 mm"}, "rotor.closest_distance", "overlap"),
        ({"drive.frequency": 0}, "drive.frequency", ">= 0.01"),
        ({"drive.frequency": "-4 Hz"}, "drive.frequency", ">= 0.01"),
        ({"drive.frequency": float("nan")}, "drive.frequency", "finite"),
        ({"rotor.n_magnets": 12}, "rotor.n_magnets", "do not overlap"),
        ({"rotor.n_magnets": 2.5}, "rotor.n_magnets", "integer"),
        ({"magnets.orientation": "repulsve"}, "magnets.orientation", "did you mean 'repulsive'"),
        ({"magnets.orientation": [1, -1]}, "magnets.orientation", "4 signs"),
        ({"thrust.sign": "lighthil"}, "thrust.sign", "did you mean 'lighthill'"),
        ({"contact.damping": "fast"}, "contact.damping", "'auto' or"),
        ({"fluid.density": "1 g"}, "fluid.density", "a density"),
    ],
)
def test_clear_errors(prototype, changes, field, words):
    with pytest.raises(DesignError) as info:
        prototype.with_changes(changes)
    err = info.value
    assert err.field == field
    assert words in str(err)
    assert "instead received" in str(err)


def test_unknown_section_in_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[flapp]\nlength = "20 mm"\n')
    with pytest.raises(DesignError, match="did you mean 'flap'"):
        load_design(p)


def test_malformed_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[flap\nlength = "20 mm"\n')
    with pytest.raises(DesignFileError, match="not valid TOML"):
        load_design(p)


def test_missing_file(tmp_path):
    with pytest.raises(DesignFileError, match="no such design file"):
        load_design(tmp_path / "nope.toml")


def test_plain_numbers_are_si(tmp_path):
    p = tmp_path / "si.toml"
    p.write_text("[flap]\nlength = 0.02\nmagnet_position = 0.01841\n")
    d = load_design(p)
    assert d.flap.length == 0.02


def test_update_keeps_comments_and_validates(tmp_path, example_path):
    p = tmp_path / "d.toml"
    p.write_text(example_path.read_text())
    new = update_design_file(p, {"fluid.drag_coefficient": 0.35}, note="test calibration 2026-01-01")
    text = p.read_text()
    assert "# paper Sec. IV: PDMS Sylgard 184" in text
    assert "test calibration 2026-01-01" in text
    assert load_design(p) == new
    before = p.read_text()
    with pytest.raises(DesignError):
        update_design_file(p, {"flap.length": "-1 mm"})
    assert p.read_text() == before


def test_derived_values(prototype):
    d = prototype.derived
    f = prototype.flap
    inertia = f.width * f.thickness**3 / 12
    assert d.second_moment == pytest.approx(inertia)
    assert d.stiffness == pytest.approx(3 * f.youngs_modulus * inertia / d.magnet_position**3)
    mb = f.density * f.width * f.thickness * f.length
    assert d.equivalent_mass == pytest.approx(prototype.magnets.mass + 33 / 140 * mb)
    assert d.virtual_thickness == pytest.approx((1.5e-3 + 15e-3) / 2)
    assert d.contact_band == pytest.approx(f.thickness / 10)
    assert math.isclose(d.omega, 2 * math.pi * 4.0)


# ------------------------------------------------------------------ physical admission (bounded input)
@pytest.mark.parametrize("changes,field,words", [
    ({"solver.rtol": 1e-300}, "solver.rtol", ">= 1e-12"),
    ({"solver.steady_tolerance": 1e-300}, "solver.steady_tolerance", ">= 1e-12"),
    ({"contact.damping_precision": 5e-324}, "contact.damping_precision", ">= 1e-06"),
    ({"fluid.drag_coefficient": 1e6}, "fluid.drag_coefficient", "<= 100"),
    ({"flap.youngs_modulus": "1e6 GPa"}, "flap.youngs_modulus", "<= 1e+12"),
    ({"magnets.dipole_moment": 2.2e-308}, "magnets.dipole_moment", ">= 1e-09"),
    ({"fluid.density": 1.8e19}, "fluid.density", "<= 20000"),
    ({"drive.frequency": "1e-6 Hz"}, "drive.frequency", ">= 0.01"),
    ({"rotor.closest_distance": 1e30}, "rotor.closest_distance", "<= 0.5"),
    ({"flap.thickness": 123456789}, "flap.thickness", "<= 0.1"),
    ({"flap.thickness": "25 mm"}, "flap.thickness", "<= flap.length"),
    ({"magnets.length": "30 mm"}, "magnets.length", "<= flap.length"),
    ({"flap.magnet_position": "1 mm"}, "flap.magnet_position", "between magnets.length/2"),
    ({"body.n_flaps": 64}, "body.n_flaps", "do not fit"),
    ({"solver.samples_per_period": 100_000, "solver.average_cycles": 1000}, "solver.samples_per_period", "10,000,000"),
])
def test_physical_admission_limits(changes, field, words):
    """Values outside the range where the lumped model means something are refused where the design
    is built, naming the field, the value and the range."""
    with pytest.raises(DesignError) as err:
        magswim.Design().with_changes(changes)
    assert err.value.field == field
    assert words in str(err.value)


def test_every_numeric_field_has_finite_bounds():
    """Every quantity field is bounded on both sides, so no admitted value is absurd."""
    for path, spec in magswim.Design.numeric_fields().items():
        assert spec.lo is not None and spec.hi is not None, path
        assert math.isfinite(spec.lo) and math.isfinite(spec.hi), path


def test_failed_update_leaves_the_design_file_byte_for_byte(tmp_path, monkeypatch):
    """A calibration --write whose value the design refuses, or whose write fails on disk, leaves
    the file as it was and no temporary file beside it."""
    from pathlib import Path

    path = tmp_path / "d.toml"
    save_design(magswim.Design(), path)
    path.write_text("# my notes\n" + path.read_text())
    before = path.read_bytes()
    with pytest.raises(DesignError):
        update_design_file(path, {"magnets.dipole_moment": 1e3})  # above the admission limit
    assert path.read_bytes() == before

    def fail(self, target):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "replace", fail)
    with pytest.raises(DesignFileError, match="unchanged"):
        update_design_file(path, {"magnets.dipole_moment": 8e-3})
    assert path.read_bytes() == before
    assert not list(tmp_path.glob("*.tmp"))
