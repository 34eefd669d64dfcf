"""The ``magswim`` command line. Thin: parses, calls the API, prints.

Start-up is kept light: only typer, rich and :mod:`magswim.errors` are imported here, so
``magswim --help`` and ``magswim info`` never load numba, xarray, scipy or matplotlib; each
command imports what it needs (the API, the engine, the plots) when it runs.
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from .errors import MagswimError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="magswim: design and simulate magnetically actuated miniature swimming robots.")
# soft_wrap: a message or a path is never broken over lines (tables still fit the terminal)
out_console = Console(soft_wrap=True)
err_console = Console(stderr=True, soft_wrap=True)

#: modules that add sub-commands with a ``register(app)`` function
PLUGINS = ("magswim.cli_studies", "magswim.cli_calibrate", "magswim.cli_operator", "magswim.cli_web")


def compile_notice(engine: Optional[str] = None) -> bool:
    """Tell the user (stderr) that numba is about to compile the engine, when its disk cache
    has no entry yet; silent when the engine is already cached or when unsure."""
    from ._jitcache import engine_notice

    def echo(msg: str) -> None:
        err_console.print(msg, style="yellow", markup=False, highlight=False, soft_wrap=True)

    return engine_notice(echo, engine)


def fail(exc: Exception) -> None:
    """Print ``exc`` as one line on stderr and exit with status 2."""
    from rich.markup import escape

    err_console.print(f"[bold red]error:[/] {escape(' '.join(str(exc).split()))}")
    raise typer.Exit(code=2)


def usage_error(exc) -> None:
    """A wrong flag or argument (click's UsageError and kin), on one line like every magswim
    error, with where to look; replaces typer's boxed panel, which wraps and splits paths."""
    from rich.markup import escape

    if type(exc).__name__ == "NoArgsIsHelpError":  # typer has printed the help already
        return
    ctx = getattr(exc, "ctx", None)
    where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    err_console.print(f"[bold red]error:[/] {escape(' '.join(exc.format_message().split()))}{escape(where)}")


def _one_line_usage_errors() -> None:
    try:
        from typer import rich_utils
    except ImportError:  # typer without rich prints click's own one-line error
        return
    rich_utils.rich_format_error = usage_error


def note(message: str) -> None:
    from rich.markup import escape

    err_console.print(f"[yellow]note:[/] {escape(' '.join(message.split()))}")


def load(design_file: Path):
    """Load a design file; its warnings (e.g. tables it left out) are printed once as notes."""
    import warnings

    from .design import load_design

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        design = load_design(design_file)
    for w in caught:
        note(str(w.message))
    return design


def output_names(design, out: Path, suffixes: dict) -> dict:
    """{kind: path} of the files ``simulate`` writes for ``design`` into ``out``: the stem is the
    design's name made safe for a file name (magswim.outpaths.safe_stem), each path inside ``out``."""
    from .outpaths import inside, safe_stem

    stem = f"{safe_stem(design.name)}_{design.drive.frequency:g}Hz"
    return {k: inside(out, stem + sfx) for k, sfx in suffixes.items()}


def result_table(result) -> Table:
    from rich.text import Text

    table = Table(title=Text(f"{result.design.name}: {result.message}"), title_justify="left")
    table.add_column("output")
    table.add_column("value", justify="right")
    table.add_column("unit")
    from .analysis.outputs import OUTPUTS
    from .units import ureg

    for o in OUTPUTS:  # the one output table: the rows with a label, in its order
        if o.label is None or o.name not in result.scalars:
            continue
        v = result.scalars[o.name]
        if o.display and o.display != o.unit:
            v = ureg.Quantity(v, o.unit).to(o.display).magnitude
        table.add_row(o.label, f"{v:.4g}", (o.display or "").replace("*", " "))
    s = result.solver
    table.caption = (f"engine {s.get('engine')}, rtol {s.get('rtol'):g}, {s.get('nsteps')} steps, "
                     f"{s.get('contact_rule_solves')} C_c-rule solves, {s.get('wall_time_s', 0):.2f} s")
    return table


def parse_frequency(text: Optional[str]) -> Optional[float]:
    if text is None:
        return None
    from .units import parse_quantity

    return parse_quantity(text.strip(), "Hz", "--frequency", example="5.2 Hz")


@app.command()
def simulate(
    design_file: Path = typer.Argument(..., help="design TOML file"),
    frequency: Optional[str] = typer.Option(None, "--frequency", "-f", help="spindle frequency, e.g. 5.2Hz (overrides the design)"),
    out: Path = typer.Option(Path("magswim-out"), "--out", "-o", help="output directory for the .nc and .png files"),
    no_plot: bool = typer.Option(False, "--no-plot", help="do not write the PNG"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object (scalar keys carry their SI unit)"),
    engine: Optional[str] = typer.Option(None, "--engine", help="integration engine: fast (compiled, default) or reference (scipy); overrides solver.engine"),
    rtol: Optional[float] = typer.Option(None, "--rtol", help="relative tolerance (overrides solver.rtol)"),
    csv: bool = typer.Option(False, "--csv", help="also write the time series as CSV"),
):
    """Simulate one design to its periodic steady state; print a table, write netCDF and a Fig. 6 PNG."""
    from .api import simulate as run
    from .outpaths import output_dir

    try:
        design = load(design_file)
        f = parse_frequency(frequency)
        output_dir(out, "--out")  # before the solve: a folder that cannot be written fails now
        compile_notice(engine or design.solver.engine)
        if as_json:
            result = run(design, frequency=f, engine=engine, rtol=rtol)
        else:
            with err_console.status("solving to the periodic steady state..."):
                result = run(design, frequency=f, engine=engine, rtol=rtol)
    except MagswimError as exc:
        fail(exc)
    files = {}
    if result.timeseries.sizes:
        paths = output_names(result.design, out, {"netcdf": ".nc", "csv": ".csv", "png": ".png"})
        try:
            files["netcdf"] = str(result.to_netcdf(paths["netcdf"]))
            if csv:
                files["csv"] = str(result.to_csv(paths["csv"]))
            if not no_plot:
                from .viz.plots import plot_dynamics

                files["png"] = str(plot_dynamics(result, paths["png"]))
        except OSError as exc:
            from .outpaths import OutputPathError

            fail(OutputPathError("--out", out, "a folder that can be written", exc.strerror or str(exc)))
    if as_json:
        d = result.to_dict()
        d.update({f"file_{k}": v for k, v in files.items()})
        sys.stdout.write(json.dumps(d, indent=2) + "\n")
    else:
        out_console.print(result_table(result))
        for k, v in files.items():
            out_console.print(f"wrote {k}: {v}")
    if not result.ok:
        err_console.print(f"[yellow]warning:[/] {result.status}: {result.message}")
        if result.status in ("penetrated", "failed"):
            raise typer.Exit(code=1)


@app.command()
def info(design_file: Path = typer.Argument(..., help="design TOML file")):
    """Print the design and every derived quantity, with units."""
    import dataclasses

    from rich.text import Text

    from .design.schema import SECTIONS, UNITS_OF_DERIVED
    from .units import pretty

    try:
        design = load(design_file)
    except MagswimError as exc:
        fail(exc)
    t = Table(title=Text(f"design {design.name}"), title_justify="left")
    for c in ("field", "value", "meaning", "source"):
        t.add_column(c)
    for key in SECTIONS:
        sec = getattr(design, key)
        for f in dataclasses.fields(sec):
            spec = f.metadata["spec"]
            v = getattr(sec, f.name)
            if v is None:
                text = "(derived)"
            elif isinstance(v, float):
                text = pretty(v, spec.unit, spec.display)
            else:
                text = str(list(v) if isinstance(v, tuple) else v)
            t.add_row(f"{key}.{f.name}", text, spec.doc, spec.source)
    out_console.print(t)
    dt = Table(title="derived quantities", title_justify="left")
    for c in ("quantity", "value"):
        dt.add_column(c)
    der = design.derived
    labels = {
        "magnet_position": "magnet abscissa lambda", "beam_mass": "beam mass m_b", "equivalent_mass": "equivalent mass m-bar",
        "added_mass": "added mass of water (option)", "second_moment": "second moment I", "stiffness": "stiffness k_b = 3EI/lambda^3",
        "sound_speed": "beam sound speed c", "tau_p": "beam time tau_p = l/c", "tau_m": "flapping period tau_m = 1/(N_m f)",
        "omega": "spindle speed omega", "magnet_radius": "rotor-magnet radius r_m", "rest_position": "rest position z0 = r_m + delta*",
        "contact_band": "contact band delta_c", "penetration_tolerance": "penetration tolerance of the C_c rule",
        "beat_threshold": "rise that makes a beat", "virtual_thickness": "virtual thickness t_v", "virtual_mass": "virtual mass m_v",
        "fluid_coefficient": "C_d rho_f l w", "reynolds": "Reynolds estimate (paper)", "natural_frequency": "lumped natural frequency",
        "first_mode_frequency": "first bending mode (clamped-free beam)", "flap_dipole_moment": "flap dipole moment",
    }
    for k, (unit, disp) in UNITS_OF_DERIVED.items():
        dt.add_row(labels.get(k, k), pretty(getattr(der, k), unit, disp))
    dt.add_row("tau_p / tau_m", f"{der.tau_p / der.tau_m:.3g}")
    dt.add_row("rotor-magnet signs / flap sign", f"{list(der.rotor_signs)} / {der.flap_sign}")
    out_console.print(dt)


def _register_plugins():
    for name in PLUGINS:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        mod.register(app)


_register_plugins()
_one_line_usage_errors()


def main():
    app()


if __name__ == "__main__":
    main()
