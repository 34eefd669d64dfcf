"""Unit tests of magswim.studies.calibration and the ``magswim calibrate`` commands.

Synthetic data with known answers: forces made from eq. (11) with a chosen m~ and
seeded noise, amplitudes from an analytic stand-in for the model, deflections
from independently written equilibrium equations.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.constants import mu_0

import magswim
from magswim.studies import calibration as cal
from magswim.studies.calibration import CalibrationError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "paper-prototype.toml"
K = 6 * mu_0 / (4 * math.pi)  # eq. (11)


def eq11(m, d):
    return K * m**2 / np.asarray(d) ** 4


@pytest.fixture
def design_file(tmp_path):
    p = tmp_path / "robot.toml"
    shutil.copy(EXAMPLE, p)
    return p


def write_csv(path, text):
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------ dipole fit
def test_exact_data_recovers_the_moment_exactly():
    d = np.geomspace(3.2e-3, 25e-3, 12)
    for w in cal.WEIGHTINGS:
        fit = cal.fit_dipole_moment(d, eq11(0.0123, d), weighting=w)
        assert fit.moment == pytest.approx(0.0123, rel=1e-12)
        assert fit.interval[1] - fit.interval[0] < 1e-10


def test_points_below_min_distance_are_left_out():
    d = np.concatenate([[1.0e-3, 2.0e-3, 3.0e-3], np.geomspace(3.2e-3, 20e-3, 8)])
    f = eq11(0.01, d)
    f[:3] *= 100.0  # nonsense close in: must not matter
    fit = cal.fit_dipole_moment(d, f, min_distance="3.2 mm")
    assert fit.moment == pytest.approx(0.01, rel=1e-12)
    assert fit.n_points == 8 and fit.excluded_distance.size == 3
    assert fit.min_distance == pytest.approx(3.2e-3)


@pytest.mark.parametrize("weighting", ["relative", "absolute"])
def test_noisy_data_true_value_inside_interval_at_the_stated_rate(weighting):
    """Over many seeded data sets the 95% interval holds the true m~ about 95% of the time."""
    m_true = 0.0123
    d = np.geomspace(3.2e-3, 30e-3, 20)
    f0 = eq11(m_true, d)
    hits, trials = 0, 400
    for seed in range(trials):
        rng = np.random.default_rng(seed)
        if weighting == "relative":
            f = f0 * np.exp(rng.normal(0.0, 0.05, d.size))  # 5% multiplicative noise
        else:
            f = f0 + rng.normal(0.0, 0.02 * f0.max(), d.size)  # additive noise
        fit = cal.fit_dipole_moment(d, f, weighting=weighting)
        hits += fit.interval[0] <= m_true <= fit.interval[1]
        if seed == 0:
            assert fit.moment == pytest.approx(m_true, rel=0.05)
            assert fit.interval[0] < fit.moment < fit.interval[1]
    assert 0.91 <= hits / trials <= 0.985


def test_relative_residuals_and_absolute_residuals():
    d = np.geomspace(4e-3, 20e-3, 6)
    f = eq11(0.01, d) * np.array([1.1, 0.9, 1.1, 0.9, 1.1, 0.9])
    rel = cal.fit_dipole_moment(d, f, weighting="relative")
    np.testing.assert_allclose(rel.residuals, f / rel.fitted - 1)
    ab = cal.fit_dipole_moment(d, f, weighting="absolute")
    np.testing.assert_allclose(ab.residuals, f - ab.fitted)
    # the absolute fit is ruled by the closest point (1.1 x): m~ above the relative fit's
    assert ab.moment > rel.moment


def test_too_few_points_rejected():
    d = np.array([2e-3, 3e-3, 4e-3, 5e-3])
    with pytest.raises(CalibrationError, match=r"at least 3 points .* instead received 2"):
        cal.fit_dipole_moment(d, eq11(0.01, d), min_distance=3.5e-3)


def test_all_distances_below_min_distance_rejected():
    d = np.array([1.8e-3, 2.2e-3, 2.6e-3, 3.0e-3])
    with pytest.raises(CalibrationError, match=r"no data point at a distance >= 3.2 mm"):
        cal.fit_dipole_moment(d, eq11(0.01, d))


@pytest.mark.parametrize(
    "d, f, kwargs, pattern",
    [
        ([4e-3, 5e-3, 6e-3], [0.1, -0.05, 0.02], {}, r"force_N: must be > 0"),
        ([4e-3, 5e-3, float("nan")], [0.1, 0.05, 0.02], {}, r"distance_m: must be finite"),
        ([4e-3, 5e-3, 6e-3], [0.1, 0.05], {}, r"same length"),
        ([4e-3, 0.0, 6e-3], [0.1, 0.05, 0.02], {}, r"distance_m: must be > 0"),
        ([4e-3, 5e-3, 6e-3], [0.1, 0.05, 0.02], {"weighting": "log"}, r"weighting: must be one of"),
        ([4e-3, 5e-3, 6e-3], [0.1, 0.05, 0.02], {"confidence": 95}, r"confidence: must be a number in \(0, 1\)"),
        ([4e-3, 5e-3, 6e-3], [0.1, 0.05, 0.02], {"min_distance": "3 kg"}, r"min_distance"),
    ],
)
def test_bad_fit_arguments(d, f, kwargs, pattern):
    with pytest.raises(magswim.MagswimError, match=pattern):
        cal.fit_dipole_moment(d, f, **kwargs)


# ------------------------------------------------------------------ CSV
def test_csv_with_units_in_the_header(tmp_path):
    d_mm = np.geomspace(3.2, 20, 8)
    f_mN = eq11(0.0111, d_mm * 1e-3) * 1e3
    rows = "\n".join(f"{float(a)!r},{float(b)!r},x" for a, b in zip(d_mm, f_mN))
    p = write_csv(tmp_path / "m.csv", f"# bench, 2024\n# gauss meter\ndistance [mm],force [mN],note\n{rows}\n\n")
    t = cal.read_force_table(p)
    np.testing.assert_allclose(t.distance, d_mm * 1e-3, rtol=1e-15)
    np.testing.assert_allclose(t.force, f_mN * 1e-3, rtol=1e-15)
    assert t.comments == ("bench, 2024", "gauss meter") and t.distance_unit == "mm" and t.force_unit == "mN"
    assert cal.fit_force_table(t).moment == pytest.approx(0.0111, rel=1e-12)


def test_csv_units_from_arguments_and_other_spellings(tmp_path):
    p = write_csv(tmp_path / "m.csv", "delta,F\n4,0.2\n5,0.1\n6,0.05\n")
    t = cal.read_force_table(p, distance_unit="mm", force_unit="N")
    np.testing.assert_allclose(t.distance, [4e-3, 5e-3, 6e-3])
    p2 = write_csv(tmp_path / "m2.csv", "centre distance (cm),repulsion force (N)\n0.4,0.2\n0.5,0.1\n")
    np.testing.assert_allclose(cal.read_force_table(p2).distance, [4e-3, 5e-3])
    # the same unit given twice is fine
    p3 = write_csv(tmp_path / "m3.csv", "distance [mm],force [N]\n4,0.2\n")
    assert cal.read_force_table(p3, distance_unit="millimeter").distance[0] == pytest.approx(4e-3)


@pytest.mark.parametrize(
    "text, kwargs, pattern",
    [
        ("distance [mm],weight [N]\n4,0.2\n", {}, r"no force column; the header has columns \['distance \[mm\]', 'weight \[N\]'\]"),
        ("x [mm],force [N]\n4,0.2\n", {}, r"no distance column"),
        ("distance,force [N]\n4,0.2\n", {}, r"the distance column 'distance' has no unit.*--distance-unit"),
        ("distance [parsecs-ish],force [N]\n4,0.2\n", {}, r"the distance unit 'parsecs-ish' \(in the header\) must be a length unit"),
        ("distance [kg],force [N]\n4,0.2\n", {}, r"the distance unit 'kg' .* must be a length unit.*\[mass\]"),
        ("distance [mm],force [mm]\n4,0.2\n", {}, r"the force unit 'mm' .* must be a force unit"),
        ("distance [mm],force [N]\n4,0.2\n5,nan\n", {}, r"line 3: the force must be a finite number; instead received 'nan'"),
        ("distance [mm],force [N]\n4,0.2\n,0.1\n", {}, r"line 3: the distance must be a number; instead received ''"),
        ("distance [mm],force [N]\n4,0.2\n5,abc\n", {}, r"line 3: the force must be a number; instead received 'abc'"),
        ("distance [mm],force [N]\n4,0.2\n5\n", {}, r"line 3: 1 value\(s\), expected at least 2"),
        ("4,0.2\n5,0.1\n", {}, r"the first line is numbers, not a header"),
        ("# only comments\n", {}, r"no header line"),
        ("distance [mm],force [N]\n", {}, r"a header but no data rows"),
        ("distance [mm],force [N]\n4,0.2\n", {"distance_unit": "m"}, r"disagrees with distance_unit"),
    ],
)
def test_malformed_csv_gives_clear_errors(tmp_path, text, kwargs, pattern):
    p = write_csv(tmp_path / "bad.csv", text)
    with pytest.raises(CalibrationError, match=pattern) as info:
        cal.read_force_table(p, **kwargs)
    assert "bad.csv" in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(CalibrationError, match="no such data file"):
        cal.read_force_table(tmp_path / "nope.csv")


# ------------------------------------------------------------------ writing the design file
def test_write_to_design_keeps_comments_and_records_source(design_file, tmp_path):
    d = np.geomspace(3.2e-3, 20e-3, 10)
    p = write_csv(tmp_path / "bench.csv", "distance [m],force [N]\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(d, eq11(0.0101234567, d))))
    before = design_file.read_text()
    fit = cal.fit_force_table(cal.read_force_table(p))
    new = fit.write_to_design(design_file)
    after = design_file.read_text()
    assert new.magnets.dipole_moment == pytest.approx(0.01012, rel=1e-12)  # 4 significant digits
    assert magswim.load_design(design_file).magnets.dipole_moment == pytest.approx(0.01012, rel=1e-12)
    changed = [(a, b) for a, b in zip(before.splitlines(), after.splitlines()) if a != b]
    assert len(changed) == 1 and changed[0][0].startswith("dipole_moment")
    line = changed[0][1]
    assert "bench.csv" in line and re.search(r"\d{4}-\d{2}-\d{2}", line) and "CI" in line
    # every other comment of the file survives
    for a in before.splitlines():
        if a.lstrip().startswith("#"):
            assert a in after


# ------------------------------------------------------------------ C_d from an amplitude
def fake_simulator(a0=8e-3, tip=1.13, calls=None):
    """A(C_d) = a0 / sqrt(1 + C_d): a monotone stand-in for the model with a known inverse."""

    def simulate(design, frequency=None, engine=None):
        cd = design.fluid.drag_coefficient
        if calls is not None:
            calls.append((cd, frequency))
        a = a0 / math.sqrt(1 + cd)
        return SimpleNamespace(status="ok", message="", scalars={"amplitude_m": a, "tip_amplitude_m": tip * a})

    return simulate


def test_calibrate_drag_recovers_a_known_coefficient():
    design = magswim.load_design(EXAMPLE)
    calls = []
    a_meas = 8e-3 / math.sqrt(1 + 0.42)
    r = cal.calibrate_drag(design, "4 Hz", a_meas, simulate=fake_simulator(calls=calls), amplitude_uncertainty="0.05 mm")
    assert r.drag_coefficient == pytest.approx(0.42, rel=1e-3)
    exact_slope = -0.5 * 8e-3 * (1 + 0.42) ** -1.5
    assert r.sensitivity == pytest.approx(exact_slope, rel=1e-3)
    assert r.interval[0] < 0.42 < r.interval[1]
    assert (r.interval[1] - r.interval[0]) / 2 == pytest.approx(0.05e-3 / abs(exact_slope), rel=1e-3)
    assert all(f == 4.0 for _, f in calls)
    assert r.solves == len(calls) <= 16
    assert r.previous == 0.3 and r.measured == "magnet"
    assert r.design_changes() == {"fluid.drag_coefficient": pytest.approx(0.42, rel=1e-3)}


def test_calibrate_drag_tip_amplitude_uses_the_tip_output():
    design = magswim.load_design(EXAMPLE)
    a_tip = 1.13 * 8e-3 / math.sqrt(1 + 1.5)
    r = cal.calibrate_drag(design, 4.0, a_tip, measured="tip", simulate=fake_simulator())
    assert r.drag_coefficient == pytest.approx(1.5, rel=1e-3)
    assert r.scalar_key == "tip_amplitude_m"


def test_calibrate_drag_out_of_reach_and_bad_arguments():
    design = magswim.load_design(EXAMPLE)
    sim = fake_simulator()
    with pytest.raises(CalibrationError, match=r"amplitude: must lie between the model's amplitudes"):
        cal.calibrate_drag(design, 4.0, "9 mm", simulate=sim)
    with pytest.raises(CalibrationError, match=r"measured: must be one of"):
        cal.calibrate_drag(design, 4.0, "6 mm", measured="wall", simulate=sim)
    with pytest.raises(CalibrationError, match=r"bracket: must satisfy 0 < lo < hi"):
        cal.calibrate_drag(design, 4.0, "6 mm", bracket=(1.0, 0.5), simulate=sim)
    with pytest.raises(magswim.MagswimError, match=r"amplitude"):
        cal.calibrate_drag(design, 4.0, "6 Hz", simulate=sim)
    with pytest.raises(CalibrationError, match=r"frequency: must be > 0"):
        cal.calibrate_drag(design, 0.0, "6 mm", simulate=sim)


def test_calibrate_drag_reports_a_failed_solve():
    design = magswim.load_design(EXAMPLE)

    def broken(design, frequency=None, engine=None):
        return SimpleNamespace(status="penetrated", message="went through the wall", scalars={})

    with pytest.raises(CalibrationError, match=r"failed \(penetrated: went through the wall\)"):
        cal.calibrate_drag(design, 4.0, "6 mm", simulate=broken)


# ------------------------------------------------------------------ stiffness
def test_stiffness_pair_model_solves_the_stated_equilibrium():
    design = magswim.load_design(EXAMPLE)
    der = design.derived
    m = design.magnets.dipole_moment
    s = 3.2e-3
    chk = cal.stiffness_check(design, "5 mm", model="pair")
    d = chk.predicted_deflection
    # k_b d = 6 mu0/4pi m^2 / (s + d)^4, written independently here
    assert der.stiffness * d == pytest.approx(K * m * m / (s + d) ** 4, rel=1e-9)
    assert chk.ratio == pytest.approx(d / 5e-3)
    assert chk.effective_stiffness == pytest.approx(K * m * m / (s + 5e-3) ** 4 / 5e-3, rel=1e-9)


def test_stiffness_check_recovers_a_softer_beam():
    """Measurements from a beam with 0.9 E: the check says the model is stiff by 1/0.9 and finds 0.9 E."""
    design = magswim.load_design(EXAMPLE)
    soft = design.with_changes({"flap.youngs_modulus": 0.9 * design.flap.youngs_modulus})
    for model in cal.STIFFNESS_MODELS:
        truth = cal.stiffness_check(soft, "1 mm", model=model).predicted_deflection
        chk = cal.stiffness_check(design, truth, model=model)
        assert chk.ratio < 1
        assert chk.stiffness_ratio == pytest.approx(1 / 0.9, rel=1e-8)
        assert chk.equivalent_youngs_modulus == pytest.approx(0.9 * design.flap.youngs_modulus, rel=1e-8)


def test_stiffness_tip_and_separation():
    design = magswim.load_design(EXAMPLE)
    lam, length = design.derived.magnet_position, design.flap.length
    at_magnet = cal.stiffness_check(design, "5 mm")
    at_tip = cal.stiffness_check(design, "5 mm", at="tip")
    assert at_tip.predicted_deflection == pytest.approx(at_magnet.predicted_deflection * (1 + 1.5 * (length - lam) / lam), rel=1e-9)
    farther = cal.stiffness_check(design, "5 mm", separation="5 mm")
    assert farther.separation == 5e-3 and farther.predicted_deflection < at_magnet.predicted_deflection
    with pytest.raises(CalibrationError, match=r"separation: must be >= magnets.thickness"):
        cal.stiffness_check(design, "5 mm", separation="1 mm")
    with pytest.raises(CalibrationError, match=r"model: must be one of"):
        cal.stiffness_check(design, "5 mm", model="fem")
    with pytest.raises(CalibrationError, match=r"measured_deflection: must be > 0"):
        cal.stiffness_check(design, "-1 mm")
    attractive = design.with_changes({"magnets.orientation": "attractive"})
    with pytest.raises(CalibrationError, match=r"must repel"):
        cal.stiffness_check(attractive, "5 mm")


# ------------------------------------------------------------------ body drag
def test_body_drag_from_speed():
    design = magswim.load_design(EXAMPLE)
    r = cal.body_drag_from_speed(design, "4 Hz", "20 mm/s", thrust="1 mN")
    assert r.drag_coefficient == pytest.approx(2 * 1e-3 / (1000 * 0.015**2 * 0.02**2))
    assert r.design_changes() == {"body.drag_coefficient": pytest.approx(r.drag_coefficient, rel=1e-3)}
    fake = lambda design, frequency=None, engine=None: SimpleNamespace(status="ok", message="", scalars={"thrust_total_N": 2e-3})  # noqa: E731
    assert cal.body_drag_from_speed(design, 4.0, 0.02, simulate=fake).thrust == 2e-3


# ------------------------------------------------------------------ magnet tables: arguments
def test_magnet_table_argument_checks():
    assert cal._size3("3.18mm,3.18mm,1.59mm", "size") == pytest.approx((3.18e-3, 3.18e-3, 1.59e-3))
    assert cal._size3("3.18x3.18x1.59 mm", "size") == pytest.approx((3.18e-3, 3.18e-3, 1.59e-3))
    with pytest.raises(CalibrationError, match=r"size: must be three lengths"):
        cal._size3("3mm,3mm", "size")
    with pytest.raises(magswim.MagswimError, match=r"size"):
        cal._size3("3mm,3mm,1.5s", "size")
    with pytest.raises(CalibrationError, match=r"must exceed \(z_a \+ z_b\)/2 = 1.59 mm"):
        cal.magnet_force_table(distances=[1.5e-3, 3e-3])
    with pytest.raises(CalibrationError, match=r"stop \(--to\): must be > start"):
        cal.magnet_force_table(start="5mm", stop="4mm")


def test_magnet_table_csv_round_trip(tmp_path):
    table = cal.magnet_force_table(distances=[4e-3, 8e-3, 16e-3], cells=64)
    p = table.to_csv(tmp_path / "t.csv")
    back = cal.read_force_table(p)
    np.testing.assert_allclose(back.distance, table.distance, rtol=1e-6)
    np.testing.assert_allclose(back.force, table.force, rtol=1e-7)
    assert any("magpylib" in c for c in back.comments) and any("1.32 T" in c for c in back.comments)


# ------------------------------------------------------------------ reports
def test_every_result_writes_a_text_and_png_report(tmp_path):
    design = magswim.load_design(EXAMPLE)
    d = np.geomspace(2e-3, 20e-3, 12)
    results = {
        "magnet_calibration": cal.fit_dipole_moment(d, eq11(0.01, d) * (1 + 0.01 * np.sin(d * 1e3))),
        "drag_calibration": cal.calibrate_drag(design, 4.0, 6e-3, simulate=fake_simulator(), amplitude_uncertainty=1e-4),
        "stiffness_check": cal.stiffness_check(design, "5 mm"),
        "body_drag_calibration": cal.body_drag_from_speed(design, 4.0, 0.02, thrust=1e-3),
        "magnet_table": cal.magnet_force_table(distances=[3e-3, 6e-3], cells=16),
    }
    for stem, r in results.items():
        paths = r.report(tmp_path / "rep")
        assert paths["text"].name == f"{stem}.txt" and paths["png"].stat().st_size > 1000
        assert paths["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "magswim" in paths["text"].read_text()


# ------------------------------------------------------------------ CLI
def _cli(args):
    from typer.testing import CliRunner

    from magswim.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("distance [mm],force [N]\n4,0.2\n5,NaN\n6,0.05\n", r"line 3: the force must be a finite number"),
        ("distance [mm],pull [N]\n4,0.2\n5,0.1\n6,0.05\n", r"no force column"),
        ("distance [furlongs-per-kg],force [N]\n4,0.2\n5,0.1\n6,0.05\n", r"distance unit 'furlongs-per-kg'"),
        ("distance [mm],force [N]\n1,0.2\n2,0.1\n3,0.05\n", r"no data point at a distance >= 3.2 mm"),
    ],
)
def test_cli_bad_csv_exits_2_and_leaves_the_design_untouched(design_file, tmp_path, text, pattern):
    data = write_csv(tmp_path / "bad.csv", text)
    before = design_file.read_bytes()
    r = _cli(["calibrate", "magnet", data, "--design", design_file, "--write", "--report", tmp_path / "rep"])
    assert r.exit_code == 2
    assert "error:" in r.output and re.search(pattern, r.output.replace("\n", " "))
    assert design_file.read_bytes() == before


def test_cli_magnet_write_and_report(design_file, tmp_path):
    d = np.geomspace(2.0, 20.0, 15)
    rows = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(d, eq11(0.0105, d * 1e-3)))
    data = write_csv(tmp_path / "bench.csv", "distance,force\n" + rows)
    r = _cli(["calibrate", "magnet", data, "--design", design_file, "--write", "--report", tmp_path / "rep",
              "--distance-unit", "mm", "--force-unit", "N", "--min-distance", "3.2mm"])
    assert r.exit_code == 0, r.output
    assert "delta [mm]" in r.output  # printed literally, not eaten as markup
    assert magswim.load_design(design_file).magnets.dipole_moment == pytest.approx(0.0105, rel=1e-12)
    assert (tmp_path / "rep" / "magnet_calibration.png").exists()
    assert "# paper Sec. III-B1" not in design_file.read_text().split("dipole_moment")[1].splitlines()[0]


def test_cli_write_needs_a_design(tmp_path):
    data = write_csv(tmp_path / "m.csv", "distance [mm],force [N]\n4,0.2\n5,0.1\n6,0.05\n")
    r = _cli(["calibrate", "magnet", data, "--write", "--report", tmp_path / "rep"])
    assert r.exit_code == 2 and "--design" in r.output


def test_cli_stiffness_and_magnet_table(design_file, tmp_path):
    r = _cli(["calibrate", "stiffness", "--design", design_file, "--measured-deflection", "5.1mm",
              "--separation", "3.2mm", "--report", tmp_path / "rep"])
    assert r.exit_code == 0, r.output
    assert "ratio predicted/measured" in r.output
    out = tmp_path / "t" / "table.csv"
    r = _cli(["magnet-table", "--size", "3.18mm,3.18mm,1.59mm", "--remanence", "1.32T", "--from", "3mm",
              "--to", "6mm", "--points", "3", "--cells", "27", "--out", out])
    assert r.exit_code == 0, r.output
    assert cal.read_force_table(out).distance.size == 3 and out.with_suffix(".png").exists()
    r = _cli(["magnet-table", "--remanence", "1.32 mm", "--out", out])
    assert r.exit_code == 2 and "remanence" in r.output


def test_summary_of_a_long_table_lists_its_ends_not_every_row(tmp_path):
    """A 20,000-row table is fitted whole, but the summary (printed and written) stays short."""
    d = np.geomspace(3.2e-3, 20e-3, 20_000)
    m = 0.0111
    f = 6e-7 * m**2 / d**4 * (1 + 0.01 * np.sin(np.arange(d.size)))
    fit = cal.fit_dipole_moment(d, f, min_distance=3.2e-3)
    assert fit.n_points == 20_000
    assert fit.moment == pytest.approx(m, rel=1e-3)
    text = fit.summary()
    assert len(text.splitlines()) < 20 + cal.SUMMARY_ROWS
    assert "19,960 more rows, not shown" in text and "uses all 20,000" in text
