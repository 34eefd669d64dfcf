"""CLI commands of the calibration workflow (paper Sec. III-B): ``calibrate magnet|drag|stiffness|body-drag``
and ``magnet-table``. Thin: parse, call :mod:`magswim.studies.calibration`, print, write the report."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .errors import MagswimError

calibrate = typer.Typer(no_args_is_help=True, add_completion=False,
                        help="Calibrate a design from your own measurements (paper Sec. III-B); each writes a text + PNG report.")

REPORT_HELP = "directory for the report (text + PNG)"
DEFAULT_REPORT = Path("magswim-calibration")


def _consoles():
    from .cli import err_console, out_console

    return out_console, err_console


def _compile_notice(engine=None):
    from .cli import compile_notice

    compile_notice(engine)


def _fail(exc: Exception):
    """Print ``error: ...`` (exit 2) like :func:`magswim.cli.fail`, with the message taken literally
    (messages here contain units in brackets, e.g. 'distance [mm]', which rich would read as markup)."""
    from rich.markup import escape

    _out, err = _consoles()
    from .outpaths import remove_created_if_empty

    remove_created_if_empty()
    err.print(f"[bold red]error:[/] {escape(str(exc))}", soft_wrap=True)
    raise typer.Exit(code=2)


def _say(text: str) -> None:
    out, _err = _consoles()
    out.print(text, markup=False, highlight=False, soft_wrap=True)


def _quantity(text: Optional[str], unit: str, option: str, example: str):
    if text is None:
        return None
    from .units import parse_quantity

    return parse_quantity(text.strip(), unit, option, example=example)


def _load(design_file: Optional[Path], needed_for: str | None = None, report: Optional[Path] = None):
    """The design (None when no file is given); ``report``: the report folder, checked first so
    that a folder that cannot be written fails before any solve."""
    from .cli import load
    from .outpaths import output_dir

    if report is not None:
        output_dir(report, "--report")
    if design_file is None:
        if needed_for:
            raise MagswimError(f"--design: a design file is needed {needed_for}")
        return None
    return load(design_file)


def _finish(result, design_file: Optional[Path], write: bool, report: Path, stem: str):
    from .design.schema import spec_of
    from .units import pretty

    _say(result.summary().rstrip())
    existed = {p for p in Path(report).glob(f"{stem}.*")} if Path(report).is_dir() else set()
    paths = result.report(report, stem=stem)
    for k, v in paths.items():
        _say(f"{'replaced' if Path(v) in existed else 'wrote'} report {k}: {v}")
    if write:
        result.write_to_design(design_file)
        changes = ", ".join(f"{k} = {pretty(v, spec_of(k).unit, spec_of(k).display)}"
                            for k, v in result.design_changes().items())
        _say(f"updated {design_file}: {changes} (comments kept; source and date recorded beside the value)")


@calibrate.command("magnet")
def magnet_cmd(
    data: Path = typer.Argument(..., help="CSV of repulsion force against centre distance, header e.g. 'distance \\[mm],force \\[N]'"),
    design_file: Optional[Path] = typer.Option(None, "--design", "-d", help="design TOML file (sets the default --min-distance to its delta*)"),
    write: bool = typer.Option(False, "--write", help="write magnets.dipole_moment into the design file (needs --design)"),
    min_distance: Optional[str] = typer.Option(None, "--min-distance", help="fit only delta >= this, e.g. 3.2mm (default: the design's rotor.closest_distance, else the paper's 3.2 mm)"),
    distance_unit: Optional[str] = typer.Option(None, "--distance-unit", help="unit of the distance column when the header has none, e.g. mm"),
    force_unit: Optional[str] = typer.Option(None, "--force-unit", help="unit of the force column when the header has none, e.g. N"),
    weighting: str = typer.Option("relative", "--weighting", help="'relative' (least squares in log F; default) or 'absolute' (in F)"),
    confidence: float = typer.Option(0.95, "--confidence", help="level of the interval on m~"),
    report: Path = typer.Option(DEFAULT_REPORT, "--report", help=REPORT_HELP),
):
    """Fit the dipole intensity m~ of eq. (11) to measured repulsion forces (delta >= delta*)."""
    from .studies.calibration import PAPER_MIN_DISTANCE, fit_force_table, read_force_table

    try:
        design = _load(design_file, "for --write" if write else None, report)
        dmin = _quantity(min_distance, "m", "--min-distance", "3.2 mm")
        if dmin is None:
            dmin = design.rotor.closest_distance if design is not None else PAPER_MIN_DISTANCE
        table = read_force_table(data, distance_unit=distance_unit, force_unit=force_unit)
        fit = fit_force_table(table, min_distance=dmin, weighting=weighting, confidence=confidence)
        _finish(fit, design_file, write, report, "magnet_calibration")
    except MagswimError as exc:
        _fail(exc)


@calibrate.command("drag")
def drag_cmd(
    design_file: Path = typer.Option(..., "--design", "-d", help="design TOML file"),
    frequency: str = typer.Option(..., "--frequency", "-f", help="spindle frequency of the measurement, e.g. 4Hz"),
    amplitude: str = typer.Option(..., "--amplitude", "-a", help="measured peak-to-peak regime amplitude, e.g. 6.2mm"),
    measured: str = typer.Option("magnet", "--measured", help="what the amplitude is of: 'magnet' (flap-magnet centre, default) or 'tip'"),
    uncertainty: Optional[str] = typer.Option(None, "--uncertainty", help="standard uncertainty of the amplitude, e.g. 0.1mm"),
    bracket: str = typer.Option("0.05,3", "--bracket", help="C_d range searched, lo,hi"),
    engine: Optional[str] = typer.Option(None, "--engine", help="integration engine (overrides solver.engine)"),
    write: bool = typer.Option(False, "--write", help="write fluid.drag_coefficient into the design file"),
    report: Path = typer.Option(DEFAULT_REPORT, "--report", help=REPORT_HELP),
):
    """Solve for the fluid coefficient C_d that reproduces a measured regime amplitude (about 10 model solves)."""
    from .studies.calibration import CalibrationError, calibrate_drag

    try:
        design = _load(design_file, report=report)
        try:
            br = tuple(float(x) for x in bracket.split(","))
        except ValueError:
            raise CalibrationError(f"--bracket: must be two numbers lo,hi (e.g. 0.05,3); instead received {bracket!r}") from None
        if len(br) != 2:
            raise CalibrationError(f"--bracket: must be two numbers lo,hi (e.g. 0.05,3); instead received {bracket!r}")
        _compile_notice(engine or design.solver.engine)
        _out, err = _consoles()
        from .cli import status

        with status("solving the model for C_d..."):
            cal = calibrate_drag(design, frequency, amplitude, measured=measured, bracket=br,
                                 amplitude_uncertainty=uncertainty, engine=engine)
        _finish(cal, design_file, write, report, "drag_calibration")
    except MagswimError as exc:
        _fail(exc)


@calibrate.command("stiffness")
def stiffness_cmd(
    design_file: Path = typer.Option(..., "--design", "-d", help="design TOML file"),
    measured_deflection: str = typer.Option(..., "--measured-deflection", help="measured static deflection, e.g. 5.1mm"),
    separation: Optional[str] = typer.Option(None, "--separation", help="rest centre distance to the facing magnet (default: the design's delta*)"),
    model: str = typer.Option("rotor", "--model", help="'rotor' (F_m of all rotor magnets, rotor frozen facing the flap; default) or 'pair' (eq. 11, one facing pair)"),
    at: str = typer.Option("magnet", "--at", help="where the deflection was measured: 'magnet' (default) or 'tip'"),
    report: Path = typer.Option(DEFAULT_REPORT, "--report", help=REPORT_HELP),
):
    """Compare the predicted static deflection under facing, non-rotating magnets with a measured one."""
    from .studies.calibration import stiffness_check

    try:
        design = _load(design_file, report=report)
        chk = stiffness_check(design, measured_deflection, separation, model=model, at=at)
        _finish(chk, design_file, False, report, "stiffness_check")
    except MagswimError as exc:
        _fail(exc)


@calibrate.command("body-drag")
def body_drag_cmd(
    design_file: Path = typer.Option(..., "--design", "-d", help="design TOML file"),
    frequency: str = typer.Option(..., "--frequency", "-f", help="spindle frequency of the measurement, e.g. 4Hz"),
    speed: str = typer.Option(..., "--speed", help="measured steady swimming speed, e.g. 30mm/s"),
    thrust: Optional[str] = typer.Option(None, "--thrust", help="total thrust to use instead of the model's, e.g. 1.2mN"),
    engine: Optional[str] = typer.Option(None, "--engine", help="integration engine (overrides solver.engine)"),
    write: bool = typer.Option(False, "--write", help="write body.drag_coefficient into the design file"),
    report: Path = typer.Option(DEFAULT_REPORT, "--report", help=REPORT_HELP),
):
    """Body drag coefficient C_D = 2 T / (rho_f A v^2) from a measured speed (beyond the paper's model)."""
    from .studies.calibration import body_drag_from_speed

    try:
        design = _load(design_file, report=report)
        if thrust is None:  # the model's thrust: one simulation
            _compile_notice(engine or design.solver.engine)
        import warnings

        with warnings.catch_warnings(record=True) as caught:  # the summary prints the calibration's warning
            warnings.simplefilter("always")
            cal = body_drag_from_speed(design, frequency, speed, thrust=thrust, engine=engine)
        for w in caught:
            if str(w.message) not in cal.warnings:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        _finish(cal, design_file, write, report, "body_drag_calibration")
    except MagswimError as exc:
        _fail(exc)


def magnet_table_cmd(
    size: str = typer.Option("3.18mm,3.18mm,1.59mm", "--size", help="magnet sides x,y,z (z = magnetisation axis)"),
    remanence: str = typer.Option("1.32T", "--remanence", help="remanence Br, e.g. 1.32T"),
    other_size: Optional[str] = typer.Option(None, "--other-size", help="second magnet's sides (default: the same)"),
    other_remanence: Optional[str] = typer.Option(None, "--other-remanence", help="second magnet's Br (default: the same)"),
    start: str = typer.Option("2mm", "--from", help="smallest centre distance"),
    stop: str = typer.Option("20mm", "--to", help="largest centre distance"),
    points: int = typer.Option(60, "--points", help="number of distances (geometrically spaced)"),
    cells: int = typer.Option(2000, "--cells", help="about how many cells the target magnet is meshed into"),
    out: Path = typer.Option(Path("magnet_table.csv"), "--out", "-o", help="CSV file to write"),
    plot: bool = typer.Option(True, "--plot/--no-plot", help="also write a PNG next to the CSV"),
):
    """Repulsion force against centre distance for two facing cuboid magnets (magpylib), as a CSV for `calibrate magnet`."""
    from .outpaths import output_file
    from .studies.calibration import magnet_force_table

    try:
        output_file(out, "--out")
        table = magnet_force_table(size, remanence, start=start, stop=stop, points=points,
                                   other_size=other_size, other_remanence=other_remanence, cells=cells)
    except MagswimError as exc:
        _fail(exc)
    existed = out.exists()
    table.to_csv(out)
    _say(f"{'replaced' if existed else 'wrote'} {out}: {table.distance.size} distances, "
                      f"{table.distance[0] * 1e3:g}-{table.distance[-1] * 1e3:g} mm, mesh {table.meshing}, "
                      f"mesh error estimate {table.mesh_error:.2g}")
    if plot:
        from .viz.calibration_plots import plot_magnet_table

        png = out.with_suffix(".png")
        plot_magnet_table(table, png)
        _say(f"wrote {png}")


def register(app: typer.Typer) -> None:
    app.add_typer(calibrate, name="calibrate")
    app.command("magnet-table")(magnet_table_cmd)
