"""The data behind the paper's model figures (no plotting here; see ``magswim.viz.figures``).

Each ``figNN_data`` function returns a :class:`FigureData`: the curves as an
``xarray.Dataset`` (SI units in the ``units`` attributes), and the values the
paper states in its text as :class:`Reference` marks, each with its source.

=========  ==================================================================
``fig06``  displacement z - z0 and the four forces over a period, f = 4 Hz
``fig07``  MR torque with the flap frozen at rest, f = 4 Hz
``fig08``  MR torque and absorbed power with the flap moving, f = 4 Hz
``fig10``  beats per minute vs spindle frequency, with the line 60 N_m f
``fig12``  thrust vs spindle frequency, 2-5 Hz
``fig15``  percent thrust change for a 25 % longer flap (20 -> 25 mm), 2-7 Hz
=========  ==================================================================

The 25 mm flap of Fig. 15 keeps its magnet at the free end:
``flap.magnet_position = 25 mm - magnets.length / 2`` (the prototype's 18.41 mm is
``20 mm - 3.18 mm / 2``).
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import xarray as xr

from ..design import Design, load_design
from ..errors import MagswimError
from .plans import Axis, Plan, SweepError
from .sweep import sweep

PAPER = "Valdastri et al., IEEE T-RO"
#: every figure this module makes, in order
NAMES = ("fig06", "fig07", "fig08", "fig10", "fig12", "fig15")
#: spindle frequency of Figs. 6-8 ("rotation frequency f = 4 Hz", caption of Fig. 6)
FIG6_FREQUENCY = 4.0
DEFAULT_STEP = 0.25  # Hz


@dataclass(frozen=True)
class Reference:
    """A value the paper states in its text, to draw beside the model.

    ``x``/``y``: a point or a line (SI; either may be None); ``x_range``/``y_range``: a band.
    ``text`` only: a note. ``source``: where in the paper it is stated.
    """

    label: str
    source: str
    x: float | None = None
    y: float | None = None
    x_range: tuple[float, float] | None = None
    y_range: tuple[float, float] | None = None


@dataclass
class FigureData:
    """The curves of one figure (``data``, SI) and the paper's reference marks."""

    name: str
    title: str
    data: xr.Dataset
    references: list[Reference] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def to_csv(self, path: str | Path) -> Path:
        """The curves as CSV (headers carry SI units) after ``# key = value`` lines: figure, title,
        the dataset's attributes, notes and references (``# reference N = label [source]``, then
        ``# reference N x_range = 2 to 5`` etc. for its values, SI as the columns)."""
        path = Path(path)
        buf = io.StringIO()
        buf.write(f"# figure = {self.name}\n")
        buf.write(f"# title = {_header_value(self.title)}\n")
        for k, v in self.data.attrs.items():
            buf.write(f"# {k} = {_header_value(v)}\n")
        for n in self.notes:
            buf.write(f"# note = {_header_value(n)}\n")
        for i, r in enumerate(self.references, 1):
            buf.write(f"# reference {i} = {_header_value(r.label)} [{_header_value(r.source)}]\n")
            for k in ("x", "y", "x_range", "y_range"):
                v = getattr(r, k)
                if v is not None:
                    buf.write(f"# reference {i} {k} = {_header_value(v)}\n")
        ds = self.data
        dim = list(ds.dims)[0]
        cols = [dim] + [k for k in ds.data_vars if ds[k].dims == (dim,)]
        header = [f"{c} [{ds[c].attrs.get('units', '')}]" if ds[c].dtype.kind == "f" else c for c in cols]
        buf.write(",".join(header) + "\n")
        columns = [ds[c].values for c in cols]
        for row in zip(*columns):
            buf.write(",".join(f"{v:.10g}" if isinstance(v, (float, np.floating)) else str(v) for v in row) + "\n")
        path.write_text(buf.getvalue(), encoding="utf-8")
        return path


def _header_value(v) -> str:
    """A CSV header value as plain text: numbers with up to 10 significant digits, a pair as
    "lo to hi", other sequences comma-separated, mappings as "key value; ..."; one line."""
    if isinstance(v, bool) or v is None:
        out = str(v)
    elif isinstance(v, (int, float, np.integer, np.floating)):
        out = f"{float(v):.10g}" if isinstance(v, (float, np.floating)) else str(int(v))
    elif isinstance(v, dict):
        out = "; ".join(f"{k} {_header_value(x)}" for k, x in v.items())
    elif isinstance(v, (tuple, list, np.ndarray)):
        items = [_header_value(x) for x in v]
        out = " to ".join(items) if len(items) == 2 else ", ".join(items)
    else:
        out = str(v)
    return " ".join(out.split())


def prototype_design() -> Design:
    """The paper's prototype, the bundled parameter set ``paper-prototype``
    (:mod:`magswim.parameter_sets`; the package's ``data/designs/paper-prototype.toml``)."""
    from ..parameter_sets import design

    return design("paper-prototype")


def check_names(names: Sequence[str] | None) -> tuple[str, ...]:
    """Validate figure names ('fig10', '10' or 'fig. 10' all mean fig10)."""
    if not names:
        return NAMES
    out = []
    for n in names:
        key = "".join(ch for ch in str(n).lower() if ch.isdigit())
        key = f"fig{int(key):02d}" if key else str(n)
        if key not in NAMES:
            raise SweepError("--only", n, "one of " + ", ".join(NAMES))
        out.append(key)
    return tuple(dict.fromkeys(out))


def frequencies(lo: float, hi: float, step: float | None = None) -> np.ndarray:
    """``lo, lo + step, ..., hi`` (Hz) with ``hi`` included when on the grid."""
    step = DEFAULT_STEP if step is None else float(step)
    if not step > 0:
        raise SweepError("--step", step, "a positive frequency step in Hz")
    n = int(np.floor((hi - lo) / step + 1e-9))
    return np.array([float(f"{lo + k * step:.12g}") for k in range(n + 1)])


# --------------------------------------------------------------------------- one period (Figs. 6-8)
def period_result(design: Design, frequency: float = FIG6_FREQUENCY):
    """The steady run behind Figs. 6-8 (a :class:`magswim.SimulationResult`)."""
    from ..api import simulate

    r = simulate(design, frequency=frequency)
    if not r.timeseries.sizes:
        raise MagswimError(f"{design.name} at {frequency:g} Hz has no steady run to plot: {r.status}: {r.message}")
    return r


def _period_time(ts: xr.Dataset) -> np.ndarray:
    t = ts["time"].values
    return t - t[0]


def _var(ts, key, name=None):
    v = ts[key]
    return ("time", v.values, {"units": v.attrs.get("units", ""), "long_name": v.attrs.get("long_name", name or key)})


def _time_coord(ts):
    return {"time": ("time", _period_time(ts), {"units": "s", "long_name": "time in the steady period"})}


def fig06_data(design: Design, result=None) -> FigureData:
    """Fig. 6: displacement z - z0 of the flap magnet and the forces F_m, F_e, F_f, F_c over a period."""
    r = result or period_result(design)
    ts = r.timeseries
    ds = xr.Dataset({"displacement": _var(ts, "deflection"), **{k: _var(ts, k) for k in ("F_m", "F_e", "F_f", "F_c")}},
                    coords=_time_coord(ts))
    ds.attrs = {"frequency_Hz": r.design.drive.frequency, "design": r.design.name}
    return FigureData("fig06", f"flap displacement and forces over a period, f = {r.design.drive.frequency:g} Hz",
                      ds, notes=["F_e = k_b (z - z0) enters m z'' with a minus sign (eq. 2)",
                                 f"period tau_m = 1/(N_m f) = {r.design.derived.tau_m * 1e3:.4g} ms"])


def fig07_data(design: Design, result=None) -> FigureData:
    """Fig. 7: MR torque of eq. (10) with the flap frozen at rest (z = z0) over a flapping period."""
    r = result or period_result(design)
    ts = r.timeseries
    ds = xr.Dataset({"torque_frozen": _var(ts, "T_frozen")}, coords=_time_coord(ts))
    ds.attrs = {"frequency_Hz": r.design.drive.frequency, "peak_torque_frozen_Nm": r.scalars["peak_torque_frozen_Nm"]}
    refs = [Reference("motor stall torque 1.5 mN m (design limit)", f"{PAPER}, Sec. IV", y=-r.design.drive.stall_torque)]
    return FigureData("fig07", "MR torque with the flap frozen at rest", ds, refs,
                      notes=["negative torque resists the spindle; the frozen flap is the conservative estimate (Sec. III-C3)"])


def fig08_data(design: Design, result=None) -> FigureData:
    """Fig. 8: MR torque (eq. 10, and with the dipole couples) and absorbed power (eq. 12) with the flap moving."""
    r = result or period_result(design)
    ts = r.timeseries
    ds = xr.Dataset({"torque": _var(ts, "T_paper"), "torque_complete": _var(ts, "T_complete"),
                     "absorbed_power": _var(ts, "P_abs")}, coords=_time_coord(ts))
    sc = r.scalars
    f = r.design.drive.frequency
    nf = r.design.body.n_flaps
    ds.attrs = {"frequency_Hz": f, **{k: sc[k] for k in ("mean_absorbed_power_per_flap_W", "energy_per_revolution_per_flap_J",
                                                         "energy_per_revolution_robot_J", "peak_torque_moving_Nm")}}
    refs = []
    if abs(f - 4.0) < 1e-9:
        refs.append(Reference(f"measured: 4 mW for the robot at 4 Hz, i.e. {4 / nf:g} mW per flap if shared equally",
                              f"{PAPER}, Sec. V-C", y=4e-3 / nf))
        refs.append(Reference("measured: ~1 mJ per revolution (robot); paper's model: 1.16 mJ", f"{PAPER}, Sec. V-C"))
    notes = [f"magswim: mean absorbed power {sc['mean_absorbed_power_per_flap_W'] * 1e3:.3g} mW per flap; "
             f"energy per revolution {sc['energy_per_revolution_per_flap_J'] * 1e3:.3g} mJ per flap, "
             f"{sc['energy_per_revolution_robot_J'] * 1e3:.3g} mJ for the robot"]
    return FigureData("fig08", "MR torque and absorbed power with the flap moving", ds, refs, notes)


# --------------------------------------------------------------------------- frequency sweeps
def frequency_sweep(design: Design, freqs: Sequence[float], n_workers: int | None = None) -> xr.Dataset:
    """Scalars of ``design`` at each spindle frequency (dimension ``frequency``, Hz)."""
    plan = Plan("grid", axes=(Axis("drive.frequency", tuple(float(f) for f in freqs)),))
    ds = sweep(design, plan, n_workers=n_workers)
    return ds.rename({"drive.frequency": "frequency"})


def longer_flap(design: Design, length: float = 0.025) -> Design:
    """The design with a flap of ``length`` [m] and its magnet at the free end (lambda = l - a/2)."""
    return design.with_changes({"flap.length": length, "flap.magnet_position": length - design.magnets.length / 2,
                                "name": f"{design.name}-flap-{length * 1e3:g}mm"})


def _fcoord(ds):
    return {"frequency": ("frequency", ds["frequency"].values, {"units": "Hz", "long_name": "spindle frequency f"})}


def fig10_data(design: Design, freqs: Sequence[float] | None = None, swept: xr.Dataset | None = None,
               n_workers: int | None = None) -> FigureData:
    """Fig. 10: beats per minute vs spindle frequency (2-9 Hz), and the line 60 N_m f."""
    swept = swept if swept is not None else frequency_sweep(design, frequencies(2, 9) if freqs is None else freqs, n_workers)
    nm = design.rotor.n_magnets
    f = swept["frequency"].values
    ds = xr.Dataset({
        "beats_per_minute": ("frequency", swept["beats_per_minute"].values, {"units": "1/min", "long_name": "model beats per minute"}),
        "one_beat_per_magnet": ("frequency", 60.0 * nm * f, {"units": "1/min", "long_name": f"60 N_m f (N_m = {nm})"}),
    }, coords=_fcoord(swept))
    ds["status"] = ("frequency", swept["status"].values.astype(str))
    refs = [
        Reference("experiment: linear, 60 N_m f, up to 5 Hz", f"{PAPER}, Sec. V-A", x_range=(2.0, 5.0)),
        Reference("experiment: plateau and reduction from 6 Hz", f"{PAPER}, Sec. V-A", x_range=(6.0, 9.0)),
        Reference("paper's model: transition between 7 and 8 Hz", f"{PAPER}, Sec. V-A", x_range=(7.0, 8.0)),
    ]
    return FigureData("fig10", "beats per minute vs spindle frequency", ds, refs,
                      notes=["the paper gives no experimental point values in its text; the marks show what it states"])


def fig12_data(design: Design, freqs: Sequence[float] | None = None, swept: xr.Dataset | None = None,
               n_workers: int | None = None) -> FigureData:
    """Fig. 12: mean thrust (eq. 9) of the robot and of one flap vs spindle frequency, 2-5 Hz."""
    swept = swept if swept is not None else frequency_sweep(design, frequencies(2, 5) if freqs is None else freqs, n_workers)
    ds = xr.Dataset({
        "thrust_total": ("frequency", swept["thrust_total_N"].values, {"units": "N", "long_name": f"robot ({design.body.n_flaps} flaps)"}),
        "thrust_per_flap": ("frequency", swept["thrust_per_flap_N"].values, {"units": "N", "long_name": "one flap"}),
    }, coords=_fcoord(swept))
    ds["status"] = ("frequency", swept["status"].values.astype(str))
    refs = [
        Reference("paper: model vs experiment, mean absolute error 0.9 mN", f"{PAPER}, Sec. V-B", y_range=(-0.9e-3, 0.9e-3)),
        Reference("paper: average relative error 2.5 % over 2-5 Hz", f"{PAPER}, Sec. V-B"),
        Reference("no measured point values are given in the paper's text", f"{PAPER}, Sec. V-B"),
        Reference("best measured swimming speed: 3.7 cm/s at 5.2 Hz (Fig. 14)", f"{PAPER}, Sec. V-D", x=5.2),
    ]
    return FigureData("fig12", "thrust vs spindle frequency", ds, refs,
                      notes=["the band is the model curve +/- 0.9 mN, the paper's stated mean absolute error, not data"])


def fig15_data(design: Design, freqs: Sequence[float] | None = None, swept: xr.Dataset | None = None,
               swept_long: xr.Dataset | None = None, length: float = 0.025, n_workers: int | None = None) -> FigureData:
    """Fig. 15: percent change of the thrust when the active flap length grows 25 % (20 -> 25 mm), 2-7 Hz.

    ``swept``/``swept_long``: frequency sweeps of ``design`` and of :func:`longer_flap` (same frequencies).
    """
    freqs = frequencies(2, 7) if freqs is None else freqs
    swept = swept if swept is not None else frequency_sweep(design, freqs, n_workers)
    longd = longer_flap(design, length)
    swept_long = swept_long if swept_long is not None else frequency_sweep(longd, swept["frequency"].values, n_workers)
    if not np.array_equal(swept["frequency"].values, swept_long["frequency"].values):
        raise SweepError("swept_long", swept_long["frequency"].values, "the same frequencies as swept")
    t0 = swept["thrust_total_N"].values
    t1 = swept_long["thrust_total_N"].values
    ratio = 100.0 * (t1 / t0 - 1.0)
    l0 = design.flap.length
    ds = xr.Dataset({
        "thrust_change": ("frequency", ratio, {"units": "%", "long_name": f"100 (T(l = {length * 1e3:g} mm) / T(l = {l0 * 1e3:g} mm) - 1)"}),
        "thrust_base": ("frequency", t0, {"units": "N", "long_name": f"robot thrust, l = {l0 * 1e3:g} mm"}),
        "thrust_long": ("frequency", t1, {"units": "N", "long_name": f"robot thrust, l = {length * 1e3:g} mm"}),
    }, coords=_fcoord(swept))
    ds.attrs = {"base_length_m": l0, "long_length_m": length, "long_magnet_position_m": longd.derived.magnet_position}
    refs = [
        Reference("paper's model: 'around 20 % increase' for a range of frequencies", f"{PAPER}, Sec. V-E", y=20.0),
        Reference("paper: dramatic decrease at higher frequency", f"{PAPER}, Sec. V-E"),
        Reference("paper: model-experiment difference 6.5 % on average, 13.2 % at most", f"{PAPER}, Sec. V-E"),
    ]
    notes = [f"longer flap: l = {length * 1e3:g} mm, magnet at the free end, lambda = l - a/2 = {longd.derived.magnet_position * 1e3:.4g} mm"]
    return FigureData("fig15", f"thrust change for a {100 * (length / l0 - 1):.0f} % longer flap", ds, refs, notes)


def all_figures(design: Design | None = None, names: Sequence[str] | None = None, frequency_step: float | None = None,
                n_workers: int | None = None) -> dict[str, FigureData]:
    """Every requested figure's data; solves each design once (shared frequency sweeps)."""
    design = design or prototype_design()
    names = check_names(names)
    out: dict[str, FigureData] = {}
    if any(n in names for n in ("fig06", "fig07", "fig08")):
        r = period_result(design)
        for n, fn in (("fig06", fig06_data), ("fig07", fig07_data), ("fig08", fig08_data)):
            if n in names:
                out[n] = fn(design, result=r)
    hi = max([{"fig10": 9, "fig12": 5, "fig15": 7}[n] for n in names if n in ("fig10", "fig12", "fig15")], default=None)
    if hi is not None:
        freqs = frequencies(2, hi, frequency_step)
        base = frequency_sweep(design, freqs, n_workers)

        def upto(fmax):
            return base.isel(frequency=np.flatnonzero(base["frequency"].values <= fmax + 1e-9))

        if "fig10" in names:
            out["fig10"] = fig10_data(design, swept=upto(9))
        if "fig12" in names:
            out["fig12"] = fig12_data(design, swept=upto(5))
        if "fig15" in names:
            b7 = upto(7)
            long7 = frequency_sweep(longer_flap(design), b7["frequency"].values, n_workers)
            out["fig15"] = fig15_data(design, swept=b7, swept_long=long7)
    return {n: out[n] for n in names}


__all__ = ["FigureData", "NAMES", "Reference", "all_figures", "check_names", "fig06_data", "fig07_data", "fig08_data",
           "fig10_data", "fig12_data", "fig15_data", "frequencies", "frequency_sweep", "longer_flap", "period_result",
           "prototype_design"]
