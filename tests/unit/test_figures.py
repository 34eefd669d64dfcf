"""The paper's model figures: data checked against physics and the paper's statements; files written."""

from __future__ import annotations

import numpy as np
import pytest

from magswim.studies import figures as F

STEP = 1.5  # Hz: 2, 3.5, 5, 6.5, 8 (coarse, for speed)


@pytest.fixture(scope="module")
def design():
    return F.prototype_design().with_changes({"solver.samples_per_period": 32, "solver.rtol": 1e-6})


@pytest.fixture(scope="module")
def figs(design):
    return F.all_figures(design, frequency_step=STEP)


def test_prototype_is_the_papers(design):
    p = F.prototype_design()
    assert p.flap.length == pytest.approx(0.020) and p.flap.thickness == pytest.approx(1.5e-3)
    assert p.rotor.n_magnets == 4 and p.magnets.dipole_moment == pytest.approx(9.11e-3)
    assert p.derived.magnet_position == pytest.approx(0.020 - 3.18e-3 / 2)


def test_every_figure_is_made(figs):
    assert list(figs) == list(F.NAMES)


def test_fig06_forces_obey_the_model(figs, design):
    ds = figs["fig06"].data
    kb = design.derived.stiffness
    np.testing.assert_allclose(ds["F_e"].values, kb * ds["displacement"].values, rtol=1e-9, atol=1e-12)  # eq. (5)
    # the flap never goes (noticeably) below the wall, and contact only pushes outward
    assert ds["displacement"].min() > -design.derived.penetration_tolerance * 1.01
    assert ds["F_c"].min() >= 0 or np.allclose(ds["F_c"].min(), 0, atol=1e-12)
    # one flapping period tau_m = 1/(N_m f) at 4 Hz
    assert ds["time"].values[-1] == pytest.approx(1 / (4 * 4.0), rel=1e-6)


def test_fig07_frozen_torque_repeats_each_magnet_passage(figs, design):
    t = figs["fig07"].data["torque_frozen"].values
    assert t[0] == pytest.approx(t[-1], rel=1e-6, abs=1e-12)  # N_m-fold symmetry of the rotor
    assert t.min() < 0 < t.max()  # resists on approach, assists on departure
    ref = figs["fig07"].references[0]
    assert ref.y == -design.drive.stall_torque


def test_fig08_power_is_eq12(figs, design):
    ds = figs["fig08"].data
    omega = 2 * np.pi * 4.0
    np.testing.assert_allclose(ds["absorbed_power"].values, np.maximum(-ds["torque"].values * omega, 0), rtol=1e-9, atol=1e-15)
    # measured 4 mW for the robot at 4 Hz (Sec. V-C), drawn per flap
    assert any(r.y == pytest.approx(1e-3) and "V-C" in r.source for r in figs["fig08"].references)


def test_fig10_beats_follow_the_paper(figs, design):
    ds = figs["fig10"].data
    f = ds["frequency"].values
    bpm = ds["beats_per_minute"].values
    nm = design.rotor.n_magnets
    np.testing.assert_allclose(ds["one_beat_per_magnet"].values, 60 * nm * f)
    assert (bpm <= 60 * nm * f * (1 + 1e-9)).all()  # at most one beat per passing magnet
    low = f <= 5 + 1e-9
    np.testing.assert_allclose(bpm[low], 60 * nm * f[low], rtol=1e-9)  # linear up to 5 Hz (Sec. V-A)
    assert bpm[f == 8.0][0] < 60 * nm * 8.0  # the model's transition lies below 8 Hz (paper: 7-8 Hz)
    assert f.max() == 8.0 and f.min() == 2.0
    assert any(r.x_range == (7.0, 8.0) for r in figs["fig10"].references)


def test_fig12_thrust(figs, design):
    ds = figs["fig12"].data
    np.testing.assert_allclose(ds["thrust_total"].values, design.body.n_flaps * ds["thrust_per_flap"].values)
    assert ds["frequency"].values.tolist() == [2.0, 3.5, 5.0]
    assert (ds["thrust_total"].values > 0).all() and (np.diff(ds["thrust_total"].values) > 0).all()
    assert any("no measured point values" in r.label for r in figs["fig12"].references)


def test_fig15_uses_a_25mm_flap_with_its_magnet_at_the_tip(figs, design):
    fd = figs["fig15"]
    assert fd.data.attrs["long_length_m"] == pytest.approx(0.025)
    assert fd.data.attrs["long_magnet_position_m"] == pytest.approx(0.025 - 3.18e-3 / 2)
    ds = fd.data
    np.testing.assert_allclose(ds["thrust_change"].values, 100 * (ds["thrust_long"] / ds["thrust_base"] - 1).values)
    # the base curve is Fig. 12's thrust
    np.testing.assert_allclose(ds["thrust_base"].sel(frequency=[2.0, 3.5, 5.0]).values, figs["fig12"].data["thrust_total"].values)
    # paper Sec. V-E: a longer flap gains at low frequency and loses dramatically at high frequency
    change = ds["thrust_change"].values
    assert change[ds["frequency"].values == 3.5][0] > 0
    assert change[-1] < -20 and change[-1] < change.max()


def test_fig15_long_flap_matches_a_direct_simulation(figs, design):
    from magswim import simulate

    longd = design.with_changes({"flap.length": "25 mm", "flap.magnet_position": f"{25 - 3.18 / 2} mm"})
    r = simulate(longd, frequency=3.5)
    got = figs["fig15"].data["thrust_long"].sel(frequency=3.5).item()
    assert got == pytest.approx(r.scalars["thrust_total_N"], rel=1e-6)


def test_files_are_written_with_their_data(figs, tmp_path):
    from PIL import Image

    from magswim.viz.figures import write_figures

    files = write_figures(figs, tmp_path)
    for name, (png, csv) in files.items():
        with Image.open(png) as im:
            assert im.size[0] > 500 and im.size[1] > 300
        text = csv.read_text()
        rows = [line for line in text.splitlines() if not line.startswith("#")]
        dim = list(figs[name].data.dims)[0]
        assert len(rows) == 1 + figs[name].data.sizes[dim]
        for r in figs[name].references:
            assert r.source in text
    header = [line for line in (tmp_path / "fig10.csv").read_text().splitlines() if not line.startswith("#")][0]
    assert header.startswith("frequency [Hz],beats_per_minute [1/min]")


def test_names_and_step_are_checked():
    from magswim.studies.plans import SweepError

    assert F.check_names(["10", "Fig. 15", "fig06"]) == ("fig10", "fig15", "fig06")
    with pytest.raises(SweepError, match="one of fig06"):
        F.check_names(["fig9"])
    with pytest.raises(SweepError, match="positive"):
        F.frequencies(2, 5, 0)


def test_cli_figures(tmp_path):
    from typer.testing import CliRunner

    from magswim.cli import app

    r = CliRunner().invoke(app, ["figures", "--out", str(tmp_path), "--only", "fig07"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "fig07.png").exists() and (tmp_path / "fig07.csv").exists()
    bad = CliRunner().invoke(app, ["figures", "--out", str(tmp_path), "--only", "fig99"])
    assert bad.exit_code == 2 and "fig99" in bad.output


def test_plotting_is_kept_out_of_the_rest_of_the_package():
    import subprocess
    import sys

    code = ("import sys, magswim, magswim.studies.figures, magswim.studies.sweep, magswim.cli;"
            "print(any(m.startswith('matplotlib') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
