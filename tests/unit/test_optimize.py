"""Design optimisation: known optima, constraints, resume after a kill, Pareto sets, CLI errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from magswim import load_design
from magswim.cli import app
from magswim.studies import optimize as O
from magswim.studies.optimize import Constraints, OptimizeError, evaluate, optimize, parse_bounds, pareto_mask

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "paper-prototype.toml"
runner = CliRunner()


@pytest.fixture(scope="module")
def base():
    # coarse time series: the scalars come from running integrals, so they stay accurate
    return load_design(EXAMPLE).with_changes({"solver.samples_per_period": 64, "solver.rtol": 1e-6})


# an analytic objective with a known maximum inside the box: no solve needed
F_STAR, L_STAR = 5.3, 0.022


def bowl(design, result):
    return -((design.drive.frequency - F_STAR) / 2.0) ** 2 - ((design.flap.length - L_STAR) / 0.005) ** 2


def ramp(design, result):  # two conflicting analytic objectives of one field
    return design.drive.frequency


def dip(design, result):
    return (design.drive.frequency - 4.0) ** 2


O.register_objective("test_bowl", bowl, "maximize", "1", "test: -(f - 5.3)^2/4 - ((l - 22 mm)/5 mm)^2",
                     needs_solve=False, replace=True)
O.register_objective("test_ramp", ramp, "maximize", "Hz", "test: f", needs_solve=False, replace=True)
O.register_objective("test_dip", dip, "minimize", "Hz^2", "test: (f - 4 Hz)^2", needs_solve=False, replace=True)


def _run(args):
    return runner.invoke(app, [str(a) for a in args], env={"COLUMNS": "200"})


# ------------------------------------------------------------------ bounds
def test_bounds_forms_units_percent_steps_and_integers(base):
    v = parse_bounds("flap.length=15mm:30mm")
    assert (v.lo, v.hi, v.step, v.choices) == (0.015, 0.03, None, ())
    p = parse_bounds("flap.width=+-30%", base)
    assert p.lo == pytest.approx(0.007) and p.hi == pytest.approx(0.013)
    assert parse_bounds("flap.width=±30%", base) == p
    s = parse_bounds("drive.frequency=2Hz:5.1Hz:1Hz")
    assert (s.lo, s.hi, s.step) == (2.0, 5.0, 1.0)  # the last value on the grid
    n = parse_bounds("rotor.n_magnets=2:6")
    assert (n.lo, n.hi) == (2, 6) and n.is_int
    assert parse_bounds("rotor.n_magnets=+-30%", base).lo == 3  # 4 +- 1.2 -> 3..5 (integers inside)
    c = parse_bounds("drive.frequency=3Hz,4Hz,5Hz")
    assert c.choices == (3.0, 4.0, 5.0)


@pytest.mark.parametrize("text, words", [
    ("flap.lenght=15mm:30mm", ["--vary", "did you mean 'length'"]),
    ("flap.length=0.05mm:30mm", ["--vary", "flap.length", "0.0001"]),      # below the field's hard limit
    ("flap.length=15mm:600mm", ["--vary", "flap.length", "0.5"]),          # above it
    ("flap.length=30mm:15mm", ["lo < hi"]),
    ("flap.length", ["path=lo:hi"]),
    ("flap.length=+-130%", ["percentage between 0 and 100"]),
    ("solver.engine=1:2", ["numeric design field"]),
])
def test_bad_vary_is_a_clean_error(base, text, words):
    with pytest.raises(OptimizeError) as err:
        parse_bounds(text, base)
    for w in words:
        assert w in str(err.value)


def test_unknown_objective_and_sampler_are_refused_with_a_suggestion(base):
    with pytest.raises(OptimizeError, match="did you mean 'thrust'"):
        optimize(base, vary=["flap.length=15mm:30mm"], objectives=["thrst"], n_trials=1)
    with pytest.raises(OptimizeError, match="did you mean 'nsga2'"):
        optimize(base, vary=["flap.length=15mm:30mm"], sampler="nsga", n_trials=1)
    with pytest.raises(OptimizeError, match="each field varied once"):
        optimize(base, vary=["flap.length=15mm:30mm", "flap.length=16mm:20mm"], n_trials=1)


# ------------------------------------------------------------------ known optima
def test_finds_the_known_maximum_inside_the_box(base):
    ds = optimize(base, vary=["drive.frequency=3Hz:8Hz", "flap.length=15mm:30mm"], objectives=["test_bowl"],
                  constraints=Constraints.none(), magnet_at_tip=True, n_trials=80, seed=3)
    b = int(np.flatnonzero(ds["best"].values)[0])
    f, l = float(ds["drive.frequency"][b]), float(ds["flap.length"][b])
    assert abs(f - F_STAR) < 0.25 and abs(l - L_STAR) < 0.6e-3, (f, l)
    assert float(ds["test_bowl"][b]) == pytest.approx(np.nanmax(ds["test_bowl"].values))
    # best so far never gets worse and ends at the best
    bsf = ds["test_bowl_best_so_far"].values
    assert np.all(np.diff(bsf[np.isfinite(bsf)]) >= 0) and bsf[-1] == float(ds["test_bowl"][b])


def test_a_monotone_objective_has_its_optimum_at_the_bound(base):
    """Thrust grows with the dipole moment (F_m ~ m^2 drives the flap harder): checked on the model
    itself at five points, then the optimiser must end at the upper bound."""
    grid = np.linspace(5e-3, 12e-3, 5)
    thrust = [evaluate(base, {"magnets.dipole_moment": m}, [O.OBJECTIVES["thrust"]], Constraints()).values["thrust"]
              for m in grid]
    assert np.all(np.diff(thrust) > 0)
    ds = optimize(base, vary=["magnets.dipole_moment=5e-3:12e-3"], objectives=["thrust"], n_trials=25, seed=0)
    b = int(np.flatnonzero(ds["best"].values)[0])
    assert float(ds["magnets.dipole_moment"][b]) > 12e-3 * 0.97
    assert bool(ds["feasible"][b]) and ds["status"].values[b] == "ok"
    # minimising the energy instead goes to the other bound (weaker magnets, smaller deflections)
    energy = [evaluate(base, {"magnets.dipole_moment": m}, [O.OBJECTIVES["energy_per_revolution"]],
                       Constraints()).values["energy_per_revolution"] for m in grid]
    assert np.all(np.diff(energy) > 0)
    de = optimize(base, vary=["magnets.dipole_moment=5e-3:12e-3"], objectives=["energy_per_revolution"],
                  n_trials=25, seed=0)
    assert float(de["magnets.dipole_moment"][int(np.flatnonzero(de["best"].values)[0])]) < 5e-3 * 1.05


# ------------------------------------------------------------------ constraints
def test_no_infeasible_design_is_reported_best(base):
    """Thrust rises with frequency up to about 7 Hz; with the motor's maximum at 5 Hz the best
    must stay at or below it, although faster trials gave more thrust."""
    lim = base.with_changes({"drive.max_frequency": "5 Hz"})
    ds = optimize(lim, vary=["drive.frequency=3Hz:8Hz"], objectives=["thrust"], n_trials=20, seed=1)
    b = np.flatnonzero(ds["best"].values)
    assert len(b) == 1 and bool(ds["feasible"][b[0]])
    assert float(ds["drive.frequency"][b[0]]) <= 5.0
    faster = ds["drive.frequency"].values > 5.0
    assert faster.any() and not ds["feasible"].values[faster].any()
    assert np.all(ds["constraint_frequency"].values[faster] > 0)
    assert np.nanmax(ds["thrust"].values[faster]) > float(ds["thrust"][b[0]])  # the constraint was binding
    # above ~7.25 Hz the flap no longer beats: those trials are infeasible by the beat constraint
    nobeat = ds["beats_per_minute"].values == 0
    assert np.all(ds["constraint_beats"].values[nobeat] > 0)


def test_invalid_geometry_is_an_infeasible_trial_not_a_crash(base):
    # the magnet (3.18 mm) must sit on the flap: positions beyond l - a/2 = 18.41 mm are invalid
    ds = optimize(base, vary=["flap.magnet_position=10mm:25mm"], objectives=["thrust"], n_trials=15, seed=2)
    bad = ds["flap.magnet_position"].values > 0.02 - 0.00318 / 2 + 1e-12
    assert bad.any()
    assert set(ds["status"].values[bad]) == {"invalid"}
    assert np.all(ds["constraint_geometry"].values[bad] == 1) and not ds["feasible"].values[bad].any()
    assert all("flap.magnet_position" in m for m in ds["message"].values[bad])
    assert np.isnan(ds["thrust"].values[bad]).all()
    b = int(np.flatnonzero(ds["best"].values)[0])
    assert not bad[b]


def _line_torque(design, f):
    """The motor's torque-speed line at spindle frequency f, from the design's own fields:
    T_s (1 - f/f_0), f_0 = drive.no_load_frequency or 1.25 x drive.max_frequency (its default)."""
    d = design.drive
    f0 = d.no_load_frequency if d.no_load_frequency is not None else 1.25 * d.max_frequency
    return d.stall_torque * (1 - f / f0)


def test_motor_torque_constraint_uses_the_stall_torque(base):
    weak = base.with_changes({"drive.stall_torque": "0.1 mN*m"})  # far below the mean load (~0.4 mN m)
    rec = evaluate(weak, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints())
    r = _sim(weak)
    t = O.robot_torque(weak, r, "mean")
    line = _line_torque(weak, 4.0)
    assert rec.constraints["torque"] == pytest.approx((t - line) / 1e-4) and not rec.feasible
    from magswim.analysis.limits import motor_check

    assert t == motor_check(weak, r).mean_load_torque_Nm  # the motor check's mean load is the one used
    # energy: in the periodic steady state the motor's mean torque x 2 pi, the net work per
    # revolution, is what the four flaps dissipate in the water and the wall contact
    assert t * 2 * math.pi == pytest.approx(4 * r.scalars["flap_dissipation_per_revolution_J"], rel=1e-4)
    ok = evaluate(base, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints())
    assert ok.feasible


def _sim(design):
    import magswim

    return magswim.simulate(design)


def test_a_mean_load_below_stall_but_above_the_motor_line_is_infeasible(base):
    """Design 1 of the first +-30 % table of docs/optimize.md (thinner, wider flap, smaller gap):
    its mean load torque is below the 1.5 mN m stall torque, but above the T_s (1 - f/f_0) the
    motor's torque-speed line gives at 4 Hz, so the motor cannot hold 4 Hz: infeasible."""
    from magswim.analysis.limits import motor_check

    d = base.with_changes({"contact.band": None, "contact.penetration_tolerance": None,
                           "contact.beat_threshold": None})
    params = {"flap.length": 0.01956, "flap.width": 0.01299, "flap.thickness": 0.00108,
              "rotor.closest_distance": 0.00225}
    rec = evaluate(d, params, [O.OBJECTIVES["thrust"]], Constraints(), magnet_at_tip=True)
    trial = d.with_changes({**params, "flap.magnet_position": None})
    r = _sim(trial)
    mean, ts, line = O.robot_torque(trial, r, "mean"), trial.drive.stall_torque, _line_torque(trial, 4.0)
    assert line < mean < ts  # the case: the old criterion (mean <= T_s) passed it
    assert not motor_check(trial, r).reaches_command
    assert rec.status == "ok" and rec.constraints["beats"] <= 0
    assert rec.constraints["torque"] == pytest.approx((mean - line) / ts, rel=1e-9)
    assert rec.constraints["torque"] > 0 and not rec.feasible
    # the prototype's mean load (~0.4 mN m) is under its line (~0.97 mN m at 4 Hz): feasible
    p = evaluate(d, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints())
    rp = _sim(d)
    assert p.constraints["torque"] == pytest.approx((O.robot_torque(d, rp, "mean") - _line_torque(d, 4.0)) / ts)
    assert p.constraints["torque"] < 0 and p.feasible


def test_minimum_beats(base):
    rec = evaluate(base, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints(min_beats_per_minute=2000))
    assert rec.constraints["beats"] == pytest.approx((2000 - rec.scalars["beats_per_minute"]) / 2000)
    assert not rec.feasible
    with pytest.raises(OptimizeError, match="--min-beats"):
        Constraints(min_beats_per_minute=-1)
    with pytest.raises(OptimizeError, match="--motor"):
        Constraints(motor="average")


# ------------------------------------------------------------------ Pareto
def test_pareto_mask_on_a_known_set():
    v = np.array([[1, 5], [2, 4], [3, 3], [2, 2], [0, 6], [3, 3], [1, 1]], float)
    # maximise both: (2, 2) is dominated by (2, 4) and (3, 3), (1, 1) by every other; the two equal
    # points (3, 3) are both kept
    m = pareto_mask(v, ["maximize", "maximize"])
    assert m.tolist() == [True, True, True, False, True, True, False]
    # only the feasible count: without the (3, 3) points, (2, 2) is still dominated by (2, 4)
    m2 = pareto_mask(v, ["maximize", "maximize"], feasible=[True, True, False, True, True, False, True])
    assert m2.tolist() == [True, True, False, False, True, False, False]
    # minimising the second objective instead: the front is (1, 1), (2, 2), (3, 3) twice
    m3 = pareto_mask(v, ["maximize", "minimize"])
    assert m3.tolist() == [False, False, True, True, False, True, True]


def test_pareto_set_is_non_dominated_and_covers_the_rest(base):
    ds = optimize(base, vary=["drive.frequency=2Hz:6Hz"], objectives=["test_ramp", "test_dip"],
                  constraints=Constraints.none(), n_trials=30, seed=0)
    x, y = ds["test_ramp"].values, ds["test_dip"].values
    best = ds["best"].values
    # the analytic front is 4 Hz <= f <= 6 Hz; a sampled point below 4 Hz is on the sampled front
    # only while no trial lies between it and its mirror image 8 Hz - f
    f = ds["drive.frequency"].values
    for i in np.flatnonzero(best & (f < 4.0)):
        assert not ((f > f[i]) & (f <= 8.0 - f[i])).any()
    assert best.sum() >= 5
    for i in np.flatnonzero(best):
        dominated = (x >= x[i]) & (y <= y[i]) & ((x > x[i]) | (y < y[i]))
        assert not dominated.any()
    for j in np.flatnonzero(~best):
        assert (((x >= x[j]) & (y <= y[j]) & ((x > x[j]) | (y < y[j]))) & best).any()


# ------------------------------------------------------------------ resume
KILLER = """
import os, sys
from magswim import load_design
from magswim.studies import optimize as O
calls = [0]
def bowl(design, result):
    calls[0] += 1
    if calls[0] == int(sys.argv[2]):
        os._exit(9)  # like kill -9 in the middle of a trial: it stays 'running' in the study file
    return -((design.drive.frequency - 5.3) / 2.0) ** 2 - ((design.flap.length - 0.022) / 0.005) ** 2
O.register_objective("test_bowl", bowl, "maximize", "1", "", needs_solve=False, replace=True)
base = load_design(sys.argv[3]).with_changes({"solver.samples_per_period": 64, "solver.rtol": 1e-6})
O.optimize(base, vary=["drive.frequency=3Hz:8Hz", "flap.length=15mm:30mm"], objectives=["test_bowl"],
           constraints=O.Constraints.none(), magnet_at_tip=True, n_trials=16, seed=5, out=sys.argv[1])
"""


def test_a_killed_study_resumes_keeps_its_trials_and_ends_as_if_uninterrupted(base, tmp_path):
    out = tmp_path / "k.nc"
    script = tmp_path / "killer.py"
    script.write_text(KILLER)
    r = subprocess.run([sys.executable, str(script), str(out), "13", str(EXAMPLE)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 9, r.stderr[-2000:]
    assert not out.exists() and O.storage_path(out).exists()
    import optuna

    st = optuna.load_study(study_name=O.STUDY_NAME, storage=f"sqlite:///{O.storage_path(out)}")
    states = [t.state.name for t in st.trials]
    assert states == ["COMPLETE"] * 12 + ["RUNNING"]
    earlier = [dict(t.params) for t in st.trials]
    messages = []
    kw = dict(vary=["drive.frequency=3Hz:8Hz", "flap.length=15mm:30mm"], objectives=["test_bowl"],
              constraints=Constraints.none(), magnet_at_tip=True, n_trials=16, seed=5)
    ds = optimize(base, out=out, report=messages.append, **kw)
    assert any("resuming: 12 of 16" in m and "evaluated again" in m for m in messages)
    assert ds.sizes["trial"] == 16 and out.exists()
    for i, p in enumerate(earlier):  # every earlier trial kept, the one in flight evaluated again
        assert float(ds["drive.frequency"][i]) == p["drive.frequency"]
        assert float(ds["flap.length"][i]) == p["flap.length"]
    ref = optimize(base, out=tmp_path / "ref.nc", **kw)
    for k in ("drive.frequency", "flap.length", "test_bowl", "best"):
        assert np.array_equal(ds[k].values, ref[k].values), k
    # the file read back equals the returned Dataset; a rerun computes nothing
    again = optimize(base, out=out, report=messages.append, **kw)
    assert "nothing to compute" in messages[-1]
    xr.testing.assert_identical(again, xr.load_dataset(out))


def test_extending_a_study_and_refusing_a_different_one(base, tmp_path):
    out = tmp_path / "e.nc"
    kw = dict(vary=["drive.frequency=3Hz:8Hz"], objectives=["test_bowl"], constraints=Constraints.none(), seed=0)
    a = optimize(base, out=out, n_trials=5, **kw)
    b = optimize(base, out=out, n_trials=9, **kw)
    assert b.sizes["trial"] == 9
    assert np.array_equal(a["drive.frequency"].values, b["drive.frequency"].values[:5])
    with pytest.raises(OptimizeError, match="different design"):
        optimize(base, out=out, n_trials=9, **{**kw, "seed": 1})
    with pytest.raises(OptimizeError, match="never shortened"):
        optimize(base, out=out, n_trials=4, **kw)
    c = optimize(base, out=out, n_trials=3, restart=True, **{**kw, "seed": 1})
    assert c.sizes["trial"] == 3


def test_best_designs_rebuild_the_best_trial(base):
    ds = optimize(base, vary=["drive.frequency=3Hz:8Hz"], objectives=["test_bowl"], constraints=Constraints.none(),
                  n_trials=12, seed=0)
    (d,) = O.best_designs(ds)
    b = int(np.flatnonzero(ds["best"].values)[0])
    assert d.drive.frequency == float(ds["drive.frequency"][b]) and d.flap == base.flap


# ------------------------------------------------------------------ CLI and plots
def test_cli_optimize_writes_the_file_the_plot_and_json(tmp_path):
    out = tmp_path / "c.nc"
    res = _run(["optimize", EXAMPLE, "--vary", "drive.frequency=3Hz:6Hz", "--trials", 6, "--out", out, "--json",
                "--set", "solver.samples_per_period=64"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["n_trials"] == 6 and len(d["best"]) == 1 and d["objectives"]["thrust"]["direction"] == "maximize"
    assert Path(d["file_png"]).exists() and out.exists()
    ds = xr.load_dataset(out)
    assert d["best"][0]["objectives"]["thrust"] == float(ds["thrust"][d["best"][0]["trial"]])
    res = _run(["optimize", EXAMPLE, "--vary", "drive.frequency=3Hz:6Hz", "-O", "thrust", "-O",
                "energy_per_revolution", "--trials", 6, "--out", tmp_path / "p.nc", "--set", "solver.samples_per_period=64"])
    assert res.exit_code == 0, res.output
    assert "Pareto front" in res.output and (tmp_path / "p.png").exists()


@pytest.mark.parametrize("args, words", [
    (["--vary", "flap.lenght=15mm:30mm"], ["did you mean 'length'"]),
    (["--vary", "flap.length=0.01mm:30mm"], ["flap.length"]),
    (["--vary", "flap.length=15mm:30mm", "-O", "thrustt"], ["did you mean 'thrust'"]),
    (["--vary", "flap.length=15mm:30mm", "--motor", "avg"], ["--motor", "'mean', 'peak' or 'off'"]),
    (["--vary", "flap.length=15mm:30mm", "--out", "x.csv"], [".nc"]),
    ([], ["--vary", "at least one"]),
])
def test_cli_errors_are_one_line(tmp_path, args, words):
    res = _run(["optimize", EXAMPLE, *args, "--trials", 2, *([] if "--out" in args else ["--out", tmp_path / "x.nc"])])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output
    for w in words:
        assert w in res.output


@pytest.mark.parametrize("args", [[EXAMPLE, "--list-objectives"], ["--list-objectives"]])
def test_list_objectives(args):
    """With or without a design file (docs/optimize.md shows it without)."""
    res = _run(["optimize", *args])
    assert res.exit_code == 0
    for name in ("thrust", "energy_per_revolution", "beats", "speed", "efficiency", "endurance"):
        assert name in res.output


def test_optimize_without_a_design_file_says_so():
    res = _run(["optimize", "--vary", "flap.length=15mm:25mm"])
    assert res.exit_code == 2
    assert "DESIGN_FILE" in res.output and "missing" in res.output and "Traceback" not in res.output


def test_plots_draw_history_and_front(base, tmp_path):
    from magswim.viz.optimize_plots import plot_history, plot_pareto

    one = optimize(base, vary=["drive.frequency=3Hz:8Hz"], objectives=["thrust"], n_trials=8, seed=0)
    two = optimize(base, vary=["drive.frequency=3Hz:8Hz"], objectives=["thrust", "energy_per_revolution"], n_trials=8,
                   seed=0)
    fig = plot_history(one)
    ax = fig.axes[0]
    assert "thrust [mN]" in ax.get_ylabel()
    line = [ln for ln in ax.get_lines() if ln.get_label() == "best feasible so far"][0]
    assert np.nanmax(line.get_ydata()) == pytest.approx(np.nanmax(one["thrust"].where(one["feasible"]).values) * 1e3)
    assert plot_pareto(two, tmp_path / "p.png").exists()


def test_peak_torque_criterion_and_the_in_phase_prototype(base):
    """The prototype's 4 flaps face its 4 rotor magnets at the same phase, so the robot's peak
    torque is 4 times one flap's; it exceeds the 1.5 mN m stall torque, which the mean does not."""
    rec = evaluate(base, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints(motor="peak"))
    r = _sim(base)
    peak = O.robot_torque(base, r, "peak")
    assert peak == pytest.approx(4 * abs(r.scalars["peak_torque_moving_Nm"]), rel=1e-9)
    # strict: the larger of the peak's margin against T_s and the mean's against the line
    line_margin = (O.robot_torque(base, r, "mean") - _line_torque(base, 4.0)) / 1.5e-3
    assert rec.constraints["torque"] == pytest.approx(max((peak - 1.5e-3) / 1.5e-3, line_margin))
    assert rec.constraints["torque"] == pytest.approx((peak - 1.5e-3) / 1.5e-3) and rec.constraints["torque"] > 0
    assert not rec.feasible
    assert evaluate(base, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints(motor="mean")).feasible
    # a strong motor (peak under its stall torque) whose line is nearly spent at 4 Hz (f_0 = 4.2 Hz):
    # 'peak' is stricter than 'mean', so it must refuse what 'mean' refuses
    spent = base.with_changes({"drive.stall_torque": "3 mN*m", "drive.no_load_frequency": "4.2 Hz"})
    rs = _sim(spent)
    mean, line = O.robot_torque(spent, rs, "mean"), _line_torque(spent, 4.0)
    assert O.robot_torque(spent, rs, "peak") < 3e-3 and mean > line
    strict = evaluate(spent, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints(motor="peak"))
    assert strict.constraints["torque"] == pytest.approx((mean - line) / 3e-3) and not strict.feasible


def test_samplers_are_reproducible_and_nsga2_gives_a_front(base):
    kw = dict(vary=["drive.frequency=2Hz:6Hz", "flap.length=15mm:25mm"], objectives=["test_ramp", "test_dip"],
              constraints=Constraints.none(), magnet_at_tip=True, n_trials=16, sampler="nsga2", population_size=4)
    a, b = optimize(base, seed=4, **kw), optimize(base, seed=4, **kw)
    c = optimize(base, seed=5, **kw)
    assert np.array_equal(a["drive.frequency"].values, b["drive.frequency"].values)
    assert not np.array_equal(a["drive.frequency"].values, c["drive.frequency"].values)
    assert a["best"].values.any() and a.attrs["sampler"] == "nsga2"
    r = optimize(base, seed=4, **{**kw, "sampler": "random"})
    assert np.all((r["drive.frequency"].values >= 2) & (r["drive.frequency"].values <= 6))


def test_robot_objectives_and_the_endurance_constraint(base):
    from magswim.robot import swim

    cal = base.with_changes({"body.drag_coefficient": 20.0})  # a drag at which eq. (13) stays below 1
    ds = optimize(cal, vary=["drive.frequency=3Hz:6Hz"], objectives=["speed", "endurance"], n_trials=6, seed=0,
                  constraints=Constraints(min_endurance_s=60.0))
    i = int(np.flatnonzero(ds["feasible"].values)[0])
    d = cal.with_changes({"drive.frequency": float(ds["drive.frequency"][i])})
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = swim(d)
    assert float(ds["speed"][i]) == pytest.approx(s.speed_m_per_s, rel=1e-9)
    assert float(ds["endurance"][i]) == pytest.approx(s.endurance_s, rel=1e-9)
    assert float(ds["constraint_endurance"][i]) == pytest.approx((60.0 - s.endurance_s) / 60.0, rel=1e-9)
    # an endurance no design reaches: nothing is feasible, nothing is reported best
    none = optimize(cal, vary=["drive.frequency=3Hz:6Hz"], objectives=["speed"], n_trials=4, seed=0,
                    constraints=Constraints(min_endurance_s=1e9))
    assert not none["feasible"].values.any() and not none["best"].values.any()


def test_speed_and_efficiency_need_a_calibrated_body_drag(base, tmp_path):
    assert base.body.drag_coefficient is None
    for name in ("speed", "efficiency"):
        with pytest.raises(OptimizeError, match=r"body\.drag_coefficient.*magswim calibrate body-drag"):
            optimize(base, vary=["drive.frequency=3Hz:6Hz"], objectives=[name], n_trials=1)
    # endurance does not rest on the speed; a varied drag coefficient is set in every trial
    O.check_drag_calibrated(base, ["endurance", "thrust"])
    O.check_drag_calibrated(base, ["speed"], ["body.drag_coefficient"])
    res = _run(["optimize", EXAMPLE, "--vary", "drive.frequency=3Hz:6Hz", "-O", "thrust", "-O", "speed",
                "--trials", 2, "--out", tmp_path / "s.nc"])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: body.drag_coefficient"), res.output
    assert "--set body.drag_coefficient=" in res.output and not (tmp_path / "s.optuna.db").exists()


def test_speeds_beyond_the_absorbed_power_are_infeasible(base):
    """eq. (13): the useful power T(U) U cannot exceed the power the flaps absorb. With the
    assumed C_D = 1 the prototype's predicted speed does (efficiency ~3); with a larger drag it
    does not."""
    from magswim.robot import swim

    speed = [O.OBJECTIVES["speed"]]
    for cd, consistent in ((1.0, False), (20.0, True)):
        d = base.with_changes({"body.drag_coefficient": cd})
        rec = evaluate(d, {"drive.frequency": 4.0}, speed, Constraints())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the robot model's (recorded in rec.warnings)
            s = swim(d, _sim(d))
        assert (s.power_useful_W <= s.power_absorbed_W) is consistent  # the physics, not the flag
        assert rec.constraints["energy"] == pytest.approx(s.efficiency - 1, rel=1e-9)
        assert (rec.constraints["energy"] <= 0) is consistent and rec.feasible is consistent
    eff = evaluate(base.with_changes({"body.drag_coefficient": 1.0}), {"drive.frequency": 4.0},
                   [O.OBJECTIVES["efficiency"]], Constraints())
    assert eff.constraints["energy"] > 0 and not eff.feasible
    # not for the flap model's objectives, unless asked for
    thrust = evaluate(base, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints())
    assert "energy" not in thrust.constraints and thrust.feasible
    asked = evaluate(base.with_changes({"body.drag_coefficient": 1.0}), {"drive.frequency": 4.0},
                     [O.OBJECTIVES["thrust"]], Constraints(energy=True))
    assert asked.constraints["energy"] > 0


def test_trial_warnings_are_the_results_joined_by_the_sweep_separator(base):
    """The prototype's peak torque exceeds the stall torque (docs/optimize.md): the motor check
    says so in a warning that itself contains '; '. The trial keeps it whole."""
    from magswim.analysis.limits import motor_check
    from magswim.batch import WARNING_SEPARATOR

    rec = evaluate(base, {"drive.frequency": 4.0}, [O.OBJECTIVES["thrust"]], Constraints())
    parts = rec.warnings.split(WARNING_SEPARATOR)
    motor = [" ".join(w.split()) for w in motor_check(base, _sim(base)).warnings]
    assert any("; " in w for w in motor) and any("exceeds the stall torque" in w for w in motor)
    for w in motor:
        assert w in parts
    assert len(parts) == len(set(parts))


def test_cli_prints_the_best_trials_warnings(tmp_path, monkeypatch):
    from magswim import cli

    monkeypatch.setattr(cli, "_SHOWN", set())
    args = ["optimize", EXAMPLE, "--vary", "drive.frequency=3.5Hz:4.5Hz", "-O", "speed", "--trials", 3,
            "--set", "body.drag_coefficient=20", "--set", "solver.samples_per_period=64", "--no-plot"]
    res = _run([*args, "--out", tmp_path / "w.nc"])
    assert res.exit_code == 0, res.output
    ds = xr.load_dataset(tmp_path / "w.nc")
    b = int(np.flatnonzero(ds["best"].values)[0])
    expected = O.trial_warnings(ds, b)
    assert any("exceeds the stall torque" in w for w in expected)  # the in-phase prototype's peak
    err = " ".join(res.stderr.split())  # rich wraps long lines at the console's width
    for w in expected:
        if "plausible range" in w:  # the --set value's own warning: the CLI may print it when it is set
            continue
        assert f"warning: {w}" in err, (w, res.stderr)
    assert "warning: peak robot torque" in err and "best feasible design" in res.stdout
    js = _run([*args, "--out", tmp_path / "j.nc", "--json"])
    assert js.exit_code == 0, js.output
    d = json.loads(js.stdout)
    assert d["best"][0]["warnings"] == O.trial_warnings(xr.load_dataset(tmp_path / "j.nc"), d["best"][0]["trial"])
    assert d["warnings"] == d["best"][0]["warnings"] and d["warnings"]


def test_an_unknown_field_is_named_once():
    res = _run(["optimize", EXAMPLE, "--vary", "flap.widt=+-30%"])
    assert res.exit_code == 2
    assert res.output.count("flap.widt") == 1 and "did you mean 'width'" in res.output, res.output
