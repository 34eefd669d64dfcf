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


# --------------------------------------------------------------------------- figure layout (issue 14, item 7)
# Legends, labels and notes must hide no data and not spill over tick labels; the contact
# spike must not set the force axis; log axes read "2", "10", "0.01"; CSV headers are plain.
@pytest.fixture(scope="module")
def fine_period():
    """The 4 Hz steady run at the default sampling: it resolves the one-sample contact spike."""
    design = F.prototype_design()
    return design, F.period_result(design)


def _display_points(ax, artist, n=40):
    """Display coordinates of a line's (or a polygon's) vertices, densified along its segments,
    keeping only the points inside the axes (what is clipped off is not drawn)."""
    if hasattr(artist, "get_xydata"):
        xy = artist.get_transform().transform(artist.get_xydata())
        paths = [xy]
    else:
        t = artist.get_transform()
        paths = [t.transform(p.vertices) for p in artist.get_paths()]
    out = []
    for xy in paths:
        xy = xy[np.isfinite(xy).all(axis=1)]
        if len(xy) > 1:
            s = np.linspace(0, 1, n, endpoint=False)[:, None, None]
            xy = (xy[:-1] + s * (xy[1:] - xy[:-1])).reshape(-1, 2)
        out.append(xy)
    pts = np.concatenate(out) if out else np.empty((0, 2))
    return pts[_inside(ax.bbox, pts)] if len(pts) else pts


def _inside(box, pts):
    return (pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1) & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1)


def _texts(fig):
    """Every visible, non-empty text of the figure: tick labels, axis labels, titles, notes."""
    out = list(fig.texts)
    for ax in fig.axes:
        out += ax.get_xticklabels(which="both") + ax.get_yticklabels(which="both")
        out += [ax.xaxis.label, ax.yaxis.label, ax.title, ax._left_title, ax._right_title] + list(ax.texts)
    return [t for t in out if t.get_visible() and t.get_text().strip()]


def _legends(fig):
    return [(ax, ax.get_legend()) for ax in fig.axes if ax.get_legend() is not None] + [(None, lg) for lg in fig.legends]


def layout_problems(fig, margin=3.0):
    """What a legend hides or overlaps: data points within ``margin`` pixels, or any text."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    problems = []
    legends = _legends(fig)
    for owner, leg in legends:
        box = leg.get_window_extent(r).padded(margin)
        for ax in fig.axes:
            for art in list(ax.get_lines()) + list(ax.collections):
                pts = _display_points(ax, art)
                if len(pts) and _inside(box, pts).any():
                    problems.append(f"legend {leg.get_texts()[0].get_text()!r} covers {art.get_label()!r}")
        for t in _texts(fig):
            if box.overlaps(t.get_window_extent(r)):
                problems.append(f"legend {leg.get_texts()[0].get_text()!r} overlaps text {t.get_text()[:40]!r}")
        for _, other in legends:
            if other is not leg and box.overlaps(other.get_window_extent(r)):
                problems.append("two legends overlap")
    return problems


def _check_layout(fig):
    import matplotlib.pyplot as plt

    try:
        assert _legends(fig), "the figure has no legend to check"
        assert layout_problems(fig) == []
    finally:
        plt.close(fig)


@pytest.mark.parametrize("name", ["fig07", "fig10"])
def test_legend_hides_no_data_of_fig07_and_fig10(figs, name):
    from magswim.viz.figures import plot_figure

    fig = plot_figure(figs[name])
    # the y range is the data's, not stretched to make room for a legend inside the axes
    ax = fig.axes[0]
    ys = np.concatenate([np.asarray(ln.get_ydata(), float) for ln in ax.get_lines()])
    lo, hi = ax.get_ylim()
    assert lo >= ys.min() - 0.15 * np.ptp(ys) and hi <= ys.max() + 0.15 * np.ptp(ys)
    _check_layout(fig)


@pytest.mark.parametrize("name", ["fig06", "fig08", "fig12", "fig15"])
def test_legend_hides_no_data_of_the_other_figures(figs, name):
    from magswim.viz.figures import plot_figure

    _check_layout(plot_figure(figs[name]))


def test_layout_check_catches_a_legend_on_the_data(figs):
    """The check above can fail: a legend put on the points of Fig. 10 is reported."""
    import matplotlib.pyplot as plt

    from magswim.viz.figures import plot_figure

    fig = plot_figure(figs["fig10"])
    ax = fig.axes[0]
    ax.legend(loc="center left", bbox_to_anchor=(0.3, 0.6))
    try:
        assert any("covers" in p for p in layout_problems(fig))
    finally:
        plt.close(fig)


def _force_axis_checks(ax, forces_mN):
    """The y range is set by the non-contact forces, not by the contact spike, whose peak is labelled."""
    others = np.concatenate([forces_mN[k] for k in ("F_m", "F_e", "F_f")])
    lo, hi = ax.get_ylim()
    assert lo <= others.min() and hi >= others.max()  # nothing of F_m, F_e, F_f cut off
    assert hi - lo <= 1.5 * (others.max() - others.min())
    fc = forces_mN["F_c"]
    assert fc.max() > hi  # this run does have a spike (else the test proves nothing)
    assert np.mean((fc >= lo) & (fc <= hi)) > 0.97  # only the spike is off scale, not the contact plateau
    notes = " ".join(t.get_text() for t in ax.texts)
    assert "peak" in notes and f"{fc.max():.3g}" in notes


def test_fig06_force_axis_is_not_squashed_by_the_contact_spike(fine_period):
    import matplotlib.pyplot as plt

    from magswim.viz.figures import plot_figure

    design, r = fine_period
    fd = F.fig06_data(design, result=r)
    fig = plot_figure(fd)
    try:
        _force_axis_checks(fig.axes[1], {k: fd.data[k].values * 1e3 for k in ("F_m", "F_e", "F_f", "F_c")})
        assert layout_problems(fig) == []
    finally:
        plt.close(fig)


def test_simulate_png_force_axis_and_legends(fine_period):
    import matplotlib.pyplot as plt

    from magswim.viz.plots import plot_dynamics, plot_torque

    _, r = fine_period
    fig = plot_dynamics(r)
    try:
        _force_axis_checks(fig.axes[1], {k: r.timeseries[k].values * 1e3 for k in ("F_m", "F_e", "F_f", "F_c")})
        assert layout_problems(fig) == []
    finally:
        plt.close(fig)
    _check_layout(plot_torque(r))


@pytest.fixture(scope="module")
def calibration_figures():
    from types import SimpleNamespace

    from magswim.studies import calibration as cal
    from magswim.viz import calibration_plots as cp

    design = F.prototype_design()
    d = np.geomspace(2e-3, 20e-3, 24)
    k = 6e-7  # 6 mu0 / 4 pi, eq. (11)
    fit = cal.fit_dipole_moment(d, k * 0.01**2 / d**4 * (1 + 0.02 * np.sin(d * 1e3)))

    def fake(design, frequency=None, engine=None):
        a = 8e-3 / np.sqrt(1 + design.fluid.drag_coefficient)
        return SimpleNamespace(status="ok", message="", scalars={"amplitude_m": a, "tip_amplitude_m": 1.1 * a})

    drag = cal.calibrate_drag(design, 4.0, 6e-3, simulate=fake, amplitude_uncertainty=1e-4)
    return {
        "dipole_fit": lambda: cp.plot_dipole_fit(fit),
        "drag": lambda: cp.plot_drag_calibration(drag),
        "stiffness": lambda: cp.plot_stiffness_check(cal.stiffness_check(design, "5 mm")),
        "body_drag": lambda: cp.plot_body_drag(cal.body_drag_from_speed(design, 4.0, 0.02, thrust=1e-3)),
        "magnet_table": lambda: cp.plot_magnet_table(cal.magnet_force_table(distances=np.geomspace(2e-3, 20e-3, 6), cells=16)),
    }


@pytest.mark.parametrize("name", ["dipole_fit", "drag", "stiffness", "body_drag", "magnet_table"])
def test_calibration_plot_legends_hide_no_data(calibration_figures, name):
    _check_layout(calibration_figures[name]())


@pytest.mark.parametrize("name", ["dipole_fit", "drag", "stiffness", "magnet_table"])
def test_log_axis_tick_labels_are_plain_numbers(calibration_figures, name):
    import matplotlib.pyplot as plt

    fig = calibration_figures[name]()
    try:
        fig.canvas.draw()
        labels = []
        for ax in fig.axes:
            for axis, ticks in ((ax.xaxis, ax.get_xticklabels), (ax.yaxis, ax.get_yticklabels)):
                if axis.get_scale() == "log":
                    labels += [t.get_text() for t in ticks(which="both") if t.get_visible() and t.get_text()]
        assert labels, "no labelled log axis"
        for s in labels:
            assert not any(bad in s for bad in ("^", "times", "$", "\u00d7", "e-", "e+")), s
            float(s.replace("\u2212", "-"))  # a plain number
    finally:
        plt.close(fig)


def test_figure_csv_headers_are_plain_key_value_lines(figs, tmp_path):
    import re

    for name, fd in figs.items():
        lines = [ln for ln in fd.to_csv(tmp_path / f"{name}.csv").read_text().splitlines() if ln.startswith("#")]
        assert lines[0] == f"# figure = {name}"
        for ln in lines:
            assert re.fullmatch(r"# [A-Za-z_][\w .]* = \S.*", ln), ln
            assert "{" not in ln and "}" not in ln and "': " not in ln, ln
            assert not re.search(r"\(\s*-?\d[\d.e+-]*\s*,", ln), ln  # no tuple reprs such as (2.0, 5.0)
    text = (tmp_path / "fig10.csv").read_text()
    assert "# reference 1 x_range = 2 to 5" in text
    assert "# reference 1 y = -0.0015" in (tmp_path / "fig07.csv").read_text()


def test_the_figure_title_stands_above_two_line_panel_titles():
    """style.title_above: the suptitle's bottom edge above the top of every axes' own title
    (a fixed suptitle position overlapped them in the sensitivity figure)."""
    from magswim.viz.style import _renderer, figure, title_above

    fig, axes = figure(1, 3, figsize=(9, 3))
    for ax in axes:
        ax.set_title("energy / revolution, robot\nnominal 2.48 mJ", fontsize=9)
    t = title_above(fig, "paper-prototype at 4 Hz: Sobol' indices, N = 16 (224 solves)", fontsize=10)
    r = _renderer(fig)
    assert t.get_window_extent(r).y0 >= max(ax.get_tightbbox(r).y1 for ax in axes)
