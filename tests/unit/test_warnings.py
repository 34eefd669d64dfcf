"""Warnings as part of every answer: plausible ranges for every numeric field, a result's
warnings (plausibility and motor limits) in its exports, the CLI and per point in batches and
sweeps (which still resume over chunks written before the flags existed)."""

import json
import math
import warnings

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

import magswim
from magswim.analysis import limits
from magswim.batch import simulate_many
from magswim.cli import app
from magswim.design import Design
from magswim.design.fields import plausibility_warning
from magswim.design.schema import SECTIONS
from magswim.errors import DesignError
from magswim.result import load_result
from magswim.studies import sweep as S

runner = CliRunner()


def _numeric():
    for path, spec in Design.numeric_fields().items():
        yield path, spec


def _inside_hard(spec, v) -> bool:
    lo_ok = spec.lo is None or (v > spec.lo if spec.lo_open else v >= spec.lo)
    hi_ok = spec.hi is None or (v < spec.hi if spec.hi_open else v <= spec.hi)
    return lo_ok and hi_ok


# ------------------------------------------------------------------ plausible ranges
def test_every_numeric_field_has_a_plausible_range_inside_its_hard_limits():
    missing = [p for p, s in _numeric() if s.plausible is None]
    assert not missing, f"numeric fields without a plausible range: {missing}"
    for path, spec in _numeric():
        lo, hi = spec.plausible
        assert lo <= hi, path
        # the ends may touch a closed hard limit (an angle's whole range, a coefficient from 0)
        for v in (lo, hi):
            assert _inside_hard(spec, v) or (v == spec.lo and not spec.lo_open) or (v == spec.hi and not spec.hi_open), (
                path, v, spec.allowed())
            if v in (spec.lo, spec.hi):
                assert _inside_hard(spec, v), (path, v)
        assert spec.source, path  # each range is justified beside the field


def test_the_prototype_lies_inside_every_plausible_range(prototype):
    r = magswim.simulate(prototype)
    auto = {"drive.initial_phase": r.initial_phase_rad, "contact.damping": r.contact_damping_Ns_per_m}
    der = prototype.derived
    checked = 0
    for path, spec in _numeric():
        v = prototype.get(path)
        if v is None:  # derived by default: its derived value
            v = getattr(der, path.split(".")[1], None)
        elif v == "auto":
            v = auto[path]
        if v is None:
            continue  # not set and not derived (body.drag_coefficient: calibrated, not given)
        lo, hi = spec.plausible
        assert lo <= v <= hi, (path, v, spec.plausible)
        checked += 1
    assert checked >= 45  # every field but the few that are neither set nor derived here
    assert limits.plausibility_warnings(prototype) == ()
    assert not [w for w in r.warnings if "plausible" in w]


def test_loading_the_prototype_gives_no_plausibility_warning(example_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        magswim.load_design(example_path)


def _outside(spec):
    """Values outside the plausible range but admitted by the hard limits (none when they agree)."""
    lo, hi = spec.plausible
    out = []
    for v in (hi * 10 if hi > 0 else hi + 1, hi + abs(hi) * 0.5 + (1 if spec.kind == "int" else 0),
              lo / 10 if lo > 0 else lo - 1, lo - abs(lo) * 0.5 - (1 if spec.kind == "int" else 0)):
        v = int(v) if spec.kind == "int" else float(v)
        if not lo <= v <= hi and _inside_hard(spec, v):
            out.append(v)
    return out


def test_a_value_outside_warns_naming_the_field_the_value_and_the_range():
    from magswim.units import pretty

    built = 0
    for path, spec in _numeric():
        values = _outside(spec)
        if not values:
            assert spec.plausible == (spec.lo, spec.hi), path  # only a range equal to the hard limits
            continue
        for v in values:
            msg = plausibility_warning(path, v, v, spec)
            assert msg and msg.startswith(f"{path} = ") and "outside the plausible range" in msg, (path, v, msg)
            shown = str(v) if spec.kind == "int" else pretty(v, spec.unit, spec.display)
            assert shown in msg, (path, v, msg)
            lo, hi = spec.plausible
            assert (f"{lo}-{hi}" if spec.kind == "int" else "-") in msg
        # through the design: the warning names the field (unless a cross-field check refuses the value)
        try:
            with pytest.warns(magswim.MagswimWarning) as rec:
                Design().with_changes({path: values[0]})
        except DesignError:
            continue
        assert any(str(w.message).startswith(f"{path} = ") for w in rec), path
        built += 1
    assert built >= 40


def test_solver_settings_warn_as_settings_not_as_a_robot():
    with pytest.warns(magswim.MagswimWarning) as rec:
        Design().with_changes({"solver.rtol": 1e-3})
    msg = str(rec[0].message)
    assert "solver.rtol = 0.001" in msg and "1e-11-1e-05" in msg and "trustworthy results" in msg


# ------------------------------------------------------------------ the result carries its warnings
@pytest.fixture(scope="module")
def fast_result(prototype):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 12 Hz is plausible; nothing to see here but the motor
        return magswim.simulate(prototype, frequency="12 Hz")


def test_the_result_carries_motor_and_plausibility_warnings(prototype):
    with pytest.warns(magswim.MagswimWarning):
        odd = prototype.with_changes({"solver.samples_per_period": 40})
    r = magswim.simulate(odd)
    assert any(w.startswith("solver.samples_per_period = 40 ") for w in r.warnings)
    assert any(w.startswith("peak robot torque") for w in r.warnings)
    assert "warning(s): .warnings" in repr(r)


def test_warnings_round_trip_through_json_netcdf_and_csv(fast_result, tmp_path):
    r = fast_result
    assert r.warnings and any("drive.max_frequency" in w for w in r.warnings)
    d = json.loads(r.to_json())
    assert d["warnings"] == list(r.warnings)
    assert load_result(r.to_netcdf(tmp_path / "r.nc")).warnings == r.warnings
    assert load_result(r.to_csv(tmp_path / "r.csv")).warnings == r.warnings


def test_an_old_file_without_warnings_still_loads(fast_result, tmp_path):
    ds = fast_result.to_dataset()
    del ds.attrs["warnings"]
    ds.to_netcdf(tmp_path / "old.nc")
    old = load_result(tmp_path / "old.nc")
    assert old.warnings == () and old.scalars == fast_result.scalars
    text = (fast_result.to_csv(tmp_path / "r.csv")).read_text().splitlines()
    (tmp_path / "old.csv").write_text("\n".join(ln for ln in text if not ln.startswith("# warnings = ")) + "\n")
    assert load_result(tmp_path / "old.csv").warnings == ()


# ------------------------------------------------------------------ the CLI
def test_cli_prints_the_warnings_after_the_table(example_path, tmp_path):
    res = runner.invoke(app, ["simulate", str(example_path), "--frequency", "10Hz", "--no-plot", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    warned = [ln for ln in lines if ln.startswith("warning: ")]
    assert any("drive.frequency = 10 Hz is above the motor's maximum drive.max_frequency = 9 Hz" in ln for ln in warned)
    assert any(ln.startswith("warning: peak robot torque") or "flaps at rest" in ln for ln in warned)
    table_end = max(i for i, ln in enumerate(lines) if ln.startswith("└"))
    assert all(lines.index(w) > table_end for w in warned)


def test_cli_quiet_keeps_the_results_warnings_and_json_lists_them(example_path, tmp_path):
    res = runner.invoke(app, ["-q", "simulate", str(example_path), "--no-plot", "--out", str(tmp_path)])
    assert res.exit_code == 0
    assert sum(ln.startswith("warning: peak robot torque 2.") for ln in res.output.splitlines()) == 1
    res = runner.invoke(app, ["simulate", str(example_path), "--json"])
    d = json.loads(res.stdout)
    assert any(w.startswith("peak robot torque") for w in d["warnings"])


def test_cli_does_not_repeat_a_plausibility_warning_printed_when_the_design_was_read(example_path, tmp_path):
    text = example_path.read_text().replace("samples_per_period = 400", "samples_per_period = 40")
    assert "samples_per_period = 40\n" in text or "samples_per_period = 40 " in text
    f = tmp_path / "d.toml"
    f.write_text(text)
    res = runner.invoke(app, ["simulate", str(f), "--no-plot", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert sum("solver.samples_per_period = 40 " in ln for ln in res.output.splitlines()) == 1


# ------------------------------------------------------------------ batches and sweeps
@pytest.fixture(scope="module")
def coarse(prototype):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return prototype.with_changes({"solver.samples_per_period": 64, "solver.rtol": 1e-6})


def test_simulate_many_records_the_flags_per_design(coarse):
    designs = [coarse, coarse.with_changes({"drive.frequency": "10 Hz"}),
               coarse.with_changes({"drive.stall_torque": "0.2 mN*m"}), coarse.with_changes({"drive.stall_torque": "50 mN*m"})]
    ds = simulate_many(designs, n_workers=1)
    assert ds["over_max_frequency"].values.tolist() == [0, 1, 0, 0]
    assert ds["motor_stalled"].values.tolist() == [0, 0, 1, 0]
    assert ds["torque_over_stall"].values.tolist() == [1, 0, 1, 0]
    assert ds["over_max_frequency"].dtype.kind == "i"
    assert "stalls" in str(ds["warnings"].values[2]) and str(ds["warnings"].values[3]) == ""
    for i, d in enumerate(designs):  # the same as the one-design answer
        sc = {k: float(ds[k].values[i]) for k in ("frequency_Hz", "mean_torque_moving_Nm", "peak_torque_robot_Nm",
                                                  "peak_torque_frozen_robot_Nm", "motor_work_per_revolution_per_flap_J",
                                                  "energy_per_revolution_robot_J")}
        assert str(ds["warnings"].values[i]) == " | ".join(limits.warnings_of(d, sc))


def test_a_sweep_records_the_flags_per_point_in_every_format(coarse, tmp_path):
    vary = ["drive.frequency=4Hz,10Hz", "drive.stall_torque=0.2mN*m,1.5mN*m"]
    ds = S.sweep(coarse, vary=vary, n_workers=1, out=tmp_path / "s.nc")
    assert ds["motor_stalled"].sel({"drive.stall_torque": 0.2e-3, "drive.frequency": 4.0}).item() == 1
    assert ds["motor_stalled"].sel({"drive.stall_torque": 1.5e-3}).values.tolist() == [0, 0]
    assert ds["over_max_frequency"].sel({"drive.frequency": 10.0}).values.tolist() == [1, 1]
    assert ds["over_max_frequency"].sel({"drive.frequency": 4.0}).values.tolist() == [0, 0]
    assert "1 of 4 points stall the motor" in ds.attrs["motor_summary"]
    assert "2 are above drive.max_frequency" in ds.attrs["motor_summary"]
    for suffix in (".csv", ".zarr"):
        other = S.sweep(coarse, vary=vary, n_workers=1, out=tmp_path / f"s{suffix}")
        back = S.load_sweep(tmp_path / f"s{suffix}")
        for k in (*limits.FLAGS, "warnings"):
            assert back[k].values.tolist() == ds[k].values.tolist() == other[k].values.tolist(), (suffix, k)


def test_a_sweep_resumes_over_chunks_written_before_the_flags(coarse, tmp_path, monkeypatch):
    vary = ["drive.frequency=4Hz,10Hz"]
    ref = S.sweep(coarse, vary=vary, n_workers=1, chunk_size=1)
    real = S.solve_chunk
    new_keys = ("peak_torque_robot_Nm", "peak_torque_frozen_robot_Nm", *limits.FLAGS, "warnings")

    class Killed(Exception):
        pass

    calls = []

    def old_then_die(design, changes, *a, **kw):  # the first chunk as an older magswim wrote it, then a kill
        if calls:
            raise Killed
        calls.append(1)
        vals = real(design, changes, *a, **kw)
        return {k: v for k, v in vals.items() if k not in new_keys}

    out = tmp_path / "r.nc"
    monkeypatch.setattr(S, "solve_chunk", old_then_die)
    with pytest.raises(Killed):
        S.sweep(coarse, vary=vary, n_workers=1, chunk_size=1, out=out)
    monkeypatch.setattr(S, "solve_chunk", real)
    ds = S.sweep(coarse, vary=vary, n_workers=1, chunk_size=1, out=out)
    assert ds["over_max_frequency"].values.tolist() == [-1, 1]  # the old chunk: unknown
    assert math.isnan(float(ds["peak_torque_robot_Nm"].values[0]))
    for k in ("thrust_total_N", "energy_per_revolution_robot_J"):  # the old numbers are kept as they were
        np.testing.assert_array_equal(ds[k].values, ref[k].values)
    xr.testing.assert_identical(ds, S.load_sweep(out))


def test_an_old_csv_sweep_without_the_new_columns_still_reads(coarse, tmp_path):
    S.sweep(coarse, vary=["drive.frequency=4Hz,5Hz"], n_workers=1, out=tmp_path / "s.csv")
    import csv
    import io

    lines = (tmp_path / "s.csv").read_text().splitlines()
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    rows = list(csv.reader(lines[head:]))
    drop = [j for j, h in enumerate(rows[0]) if h.split(" [")[0] in
            ("peak_torque_robot_Nm", "peak_torque_frozen_robot_Nm", *limits.FLAGS, "warnings")]
    assert len(drop) == 6
    buf = io.StringIO()
    w = csv.writer(buf, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")
    w.writerow([c for j, c in enumerate(rows[0]) if j not in drop])
    for r in rows[1:]:  # every cell as quoted text: the reader takes numbers from text
        w.writerow([c for j, c in enumerate(r) if j not in drop])
    (tmp_path / "old.csv").write_text("\n".join(lines[:head]) + "\n" + buf.getvalue())
    old = S.load_sweep(tmp_path / "old.csv")
    assert old["motor_stalled"].values.tolist() == [-1, -1]
    assert np.isnan(old["peak_torque_robot_Nm"].values).all() and np.isfinite(old["thrust_total_N"].values).all()


def test_a_reynolds_estimate_below_the_quadratic_regime_is_said(prototype):
    """Eq. (7)'s quadratic drag is the paper's law for Re ~ 2e3 (Sec. III-A4); below Re = 100
    (the criterion magswim scaling marks drag_law_valid with) simulate, sweeps and swim say so.
    Re = w s_ref / (nu tau_m / 2) scales as 1/nu: water at 4 Hz gives 1,600, glycerol-like 1.6."""
    from magswim.physics.parameters import RE_QUADRATIC
    from magswim.studies.scaling import CRITERIA

    assert prototype.derived.reynolds == pytest.approx(1600, rel=1e-12)
    water = magswim.simulate(prototype)
    assert water.warnings == limits.motor_check(prototype, water).warnings
    viscous = prototype.with_changes({"fluid.kinematic_viscosity": "1e-3 m^2/s"})
    assert viscous.derived.reynolds == pytest.approx(1.6, rel=1e-12)
    said = [w for w in magswim.simulate(viscous).warnings if "Reynolds estimate Re = 1.6" in w]
    assert len(said) == 1 and f"below {RE_QUADRATIC:g}" in said[0]
    ds = simulate_many([prototype, viscous])
    assert "Reynolds" not in str(ds["warnings"].values[0]) and "Reynolds estimate" in str(ds["warnings"].values[1])
    with pytest.warns(magswim.MagswimWarning, match="Reynolds estimate"):
        magswim.swim(viscous)
    # the same threshold as the scaling study's drag-law criterion
    test = dict((name, fn) for name, fn, _what in CRITERIA)["reynolds"]
    assert test(RE_QUADRATIC) and not test(RE_QUADRATIC * (1 - 1e-12))
    just_below = prototype.with_changes({"fluid.kinematic_viscosity": 1.6e-5 * 1.0001})  # Re = 99.99
    assert limits.drag_regime_warning(just_below) and not limits.drag_regime_warning(
        prototype.with_changes({"fluid.kinematic_viscosity": 1.6e-5 * 0.9999}))
