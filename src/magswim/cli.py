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

from .errors import DesignError, MagswimError

app = typer.Typer(add_completion=True, no_args_is_help=True,
                  help="magswim: design and simulate magnetically actuated miniature swimming robots.")

#: 0 quiet (results and errors only), 1 normal, 2 verbose (the solver's record too)
VERBOSITY = 1


def _version(value: bool) -> None:
    if value:
        from . import __version__

        out_console.print(f"magswim {__version__}", markup=False, highlight=False)
        raise typer.Exit()


@app.callback()
def _global(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="print the version and exit"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="print only results, the warnings that are part of them (a result's motor limits) and errors (no notes, other warnings, progress or compile notice)"),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="print more: the solver's record of each solve"),
):
    """magswim: design and simulate magnetically actuated miniature swimming robots."""
    global VERBOSITY
    if quiet and verbose:
        fail(MagswimError("--quiet and --verbose: give at most one of them"))
    VERBOSITY = 0 if quiet else 2 if verbose else 1
    err_console.quiet = False
    _SHOWN.clear()  # one command's record (a process may run several: tests, a shell)
    from .outpaths import forget_created

    forget_created()  # the folders an earlier command made are not this one's to remove


def status(message: str):
    """A spinner on stderr while something runs (nothing when quiet)."""
    import contextlib

    return err_console.status(message) if VERBOSITY else contextlib.nullcontext()
# soft_wrap: a message or a path is never broken over lines (tables still fit the terminal)
out_console = Console(soft_wrap=True)
err_console = Console(stderr=True, soft_wrap=True)

#: modules that add sub-commands with a ``register(app)`` function
PLUGINS = ("magswim.cli_studies", "magswim.cli_calibrate", "magswim.cli_operator", "magswim.cli_web", "magswim.cli_optimize", "magswim.cli_multiflap", "magswim.cli_robot", "magswim.cli_scaling", "magswim.cli_sensitivity", "magswim.cli_modal")


def compile_notice(engine: Optional[str] = None) -> bool:
    """Tell the user (stderr) that numba is about to compile the engine, when its disk cache
    has no entry yet; silent when the engine is already cached or when unsure."""
    from ._jitcache import engine_notice

    def echo(msg: str) -> None:
        if VERBOSITY:
            err_console.print(msg, style="yellow", markup=False, highlight=False, soft_wrap=True)

    return engine_notice(echo, engine)


def fail(exc: Exception) -> None:
    """Print ``exc`` as one line on stderr and exit with status 2 (removing the output folders the
    command created and left empty)."""
    from rich.markup import escape

    from .outpaths import remove_created_if_empty

    remove_created_if_empty()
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


def _plain_help() -> None:
    """Help in the usual conventions whatever typer's version: arguments as ``DESIGN_FILE`` in the
    usage line (typer 0.2x writes ``{design_file}``), and no ``<bool>`` beside a flag."""
    from typer import core

    arg, opt = getattr(core, "TyperArgument", None), getattr(core, "TyperOption", None)
    if arg is not None and hasattr(arg, "_usage_display_name"):
        def usage_name(self):
            name = (self.metavar or self.name or "").upper()
            name = name if self.required else f"[{name}]"
            return name + ("..." if self.nargs != 1 else "")

        arg._usage_display_name = usage_name
    if opt is not None and hasattr(opt, "display_type_rich"):
        shown = opt.display_type_rich

        def type_of(self, ctx):
            return None if getattr(self, "is_flag", False) else shown(self, ctx)

        opt.display_type_rich = type_of


def _one_line_usage_errors() -> None:
    try:
        from typer import rich_utils
    except ImportError:  # typer without rich prints click's own one-line error
        return
    rich_utils.rich_format_error = usage_error


def note(message: str, kind: str = "note") -> None:
    """Print a note or a warning on one line on stderr (nothing when quiet)."""
    from rich.markup import escape

    if not VERBOSITY:
        return
    _SHOWN.add(' '.join(message.split()))
    err_console.print(f"[yellow]{kind}:[/] {escape(' '.join(message.split()))}")


#: the notes and warnings printed so far in this process (a result's warnings already printed
#: as they arose, a design's plausibility warnings say, are not printed again after its table)
_SHOWN: set = set()


def result_warnings(result) -> None:
    """Print the warnings of a result on stderr, yellow, one line each (after its table), except
    those printed already; also when quiet: they are part of the answer (its motor limits)."""
    from rich.markup import escape

    for w in result.warnings:
        text = " ".join(w.split())
        if any(s.startswith(text) for s in _SHOWN):
            continue
        _SHOWN.add(text)
        err_console.print(f"[yellow]warning:[/] {escape(text)}")


def _show(message, category) -> None:
    from .errors import MagswimNote

    note(str(message), "note" if issubclass(category, MagswimNote) else "warning")


def load(design_file: Path):
    """Load a design file; its warnings (values outside the plausible range, tables it left
    out) are printed, each once, as one-line warnings and notes."""
    import warnings

    from .design import load_design

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        design = load_design(design_file)
    seen = set()
    for w in caught:
        if str(w.message) not in seen:
            seen.add(str(w.message))
            _show(w.message, w.category)
    return design


def _one_line_warnings() -> None:
    """magswim's warnings raised later in a command (a sweep's points, say) print as one-line
    ``warning:`` lines, not as Python's two-line warning with a source line."""
    import warnings

    from .errors import MagswimWarning

    default = warnings.showwarning

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, MagswimWarning):
            _show(message, category)
        else:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = showwarning


def output_names(design, out: Path, suffixes: dict, design_file: Optional[Path] = None) -> dict:
    """{kind: path} of the files ``simulate`` writes for ``design`` into ``out``: the stem is the
    design file's name (else the design's name), made safe for a file name
    (magswim.outpaths.safe_stem), with the frequency; each path inside ``out``."""
    from .outpaths import inside, safe_stem

    base = design_file.stem if design_file is not None else design.name
    stem = f"{safe_stem(base, fallback=safe_stem(design.name))}_{design.drive.frequency:g}Hz"
    return {k: inside(out, stem + sfx) for k, sfx in suffixes.items()}


def result_table(result, compiled: bool = False) -> Table:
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
                     f"{s.get('contact_rule_solves')} C_c-rule solves, {s.get('wall_time_s', 0):.2f} s"
                     + (" (compiling the engine included)" if compiled else ""))
    return table


def parse_frequency(text: Optional[str]) -> Optional[str]:
    """``--frequency`` checked by the value grammar (a clear error now) and passed on as typed,
    so that the design's own checks see what the user wrote (a plain number is in Hz)."""
    if text is None:
        return None
    from .units import parse_quantity

    parse_quantity(text.strip(), "Hz", "--frequency", example="5.2 Hz")
    return text.strip()


@app.command()
def simulate(
    design_file: Path = typer.Argument(..., help="design TOML file"),
    frequency: Optional[str] = typer.Option(None, "--frequency", "-f", help="spindle frequency, e.g. 5.2Hz or 240rpm (overrides the design; a plain number is in Hz)"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="output directory for the .nc and .png files [default: magswim-out; with --json, no files unless --out is given]"),
    no_plot: bool = typer.Option(False, "--no-plot", help="do not write the PNG"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object (scalar keys carry their SI unit); writes files only with --out"),
    engine: Optional[str] = typer.Option(None, "--engine", help="integration engine: fast (compiled, default) or reference (scipy); overrides solver.engine"),
    rtol: Optional[str] = typer.Option(None, "--rtol", help="relative tolerance, 1e-12 to 0.1 (overrides solver.rtol)"),
    csv: bool = typer.Option(False, "--csv", help="also write the time series as CSV"),
):
    """Simulate one design to its periodic steady state; print a table, write netCDF and a Fig. 6 PNG.

    The spindle speed is imposed, as in the paper's model; after the table, yellow warnings say
    where the motor could not hold it (a stall, a peak torque above drive.stall_torque, a
    frequency above drive.max_frequency) and which values lie outside their plausible ranges
    (also with -q; with --json they are the "warnings" list)."""
    from .api import simulate as run
    from .outpaths import output_dir

    if out is None and not as_json:
        out = Path("magswim-out")
    try:
        design = load(design_file)
        f = parse_frequency(frequency)
        if rtol is not None:  # checked as the design field is: its bounds, its message
            try:
                design = design.with_changes({"solver.rtol": rtol})
            except DesignError as exc:
                raise DesignError("--rtol (solver.rtol)", exc.value, exc.allowed, exc.hint) from None
        if out is not None:
            output_dir(out, "--out")  # before the solve: a folder that cannot be written fails now
        compiling = compile_notice(engine or design.solver.engine)
        with status("solving to the periodic steady state...") if not as_json else _quiet():
            result = run(design, frequency=f, engine=engine)
    except MagswimError as exc:
        fail(exc)
    files, replaced = {}, set()
    if result.timeseries.sizes and out is not None:
        paths = output_names(result.design, out, {"netcdf": ".nc", "csv": ".csv", "png": ".png"}, design_file)
        replaced = {k for k, p in paths.items() if p.exists()}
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
        out_console.print(result_table(result, compiling))
        result_warnings(result)
        if VERBOSITY > 1:
            out_console.print(f"solver: {json.dumps(result.solver, default=str)}", markup=False, highlight=False)
        for k, v in files.items():
            verb = "replaced" if k in replaced else "wrote"
            out_console.print(f"{verb} {k}: {v}" + (" (it existed)" if k in replaced else ""), markup=False,
                              highlight=False)
    if not result.ok:
        err_console.print(f"[yellow]warning:[/] {result.status}: {result.message}")
        if result.status in ("penetrated", "failed"):
            raise typer.Exit(code=1)


def _quiet():
    import contextlib

    return contextlib.nullcontext()


def source_of(spec, default, value) -> str:
    """The source column of ``info``: the spec's source where the value is the default (the
    paper's, or the stated assumption), else 'this design' with the default's source after it."""
    same = value == default or (isinstance(value, float) and isinstance(default, float)
                                and abs(value - default) <= 1e-12 * abs(default))
    return spec.source if same else f"this design (default: {spec.source})"


#: labels of the derived quantities in ``info``
DERIVED_LABELS = {
    "magnet_position": "magnet abscissa lambda", "beam_mass": "beam mass m_b", "equivalent_mass": "equivalent mass m-bar",
    "added_mass": "added mass of water (option)", "second_moment": "second moment I", "stiffness": "stiffness k_b (3EI/lambda^3; 3EI l^3/(a^3 b^3) clamped at both ends)",
    "sound_speed": "beam sound speed c", "tau_p": "beam time tau_p = l/c", "tau_m": "flapping period tau_m = 1/(N_m f)",
    "omega": "spindle speed omega", "magnet_radius": "rotor-magnet radius r_m", "rest_position": "rest position z0 = r_m + delta*",
    "contact_band": "contact band delta_c", "penetration_tolerance": "penetration tolerance of the C_c rule",
    "beat_threshold": "rise that makes a beat", "virtual_thickness": "virtual thickness t_v", "virtual_mass": "virtual mass m_v",
    "fluid_coefficient": "C_d rho_f l w", "reynolds": "Reynolds estimate (paper)", "natural_frequency": "lumped natural frequency",
    "first_mode_frequency": "first bending mode (of the flap's support)", "flap_dipole_moment": "flap dipole moment",
    "no_load_frequency": "motor no-load frequency f_0 (torque-speed line)",
}


def _design_rows(design):
    from .design.schema import field_rows

    return field_rows(design)


def _info_json(design) -> dict:
    from .design.schema import UNITS_OF_DERIVED

    fields = {}
    for path, v, spec, default in _design_rows(design):
        fields[path] = {"value": list(v) if isinstance(v, tuple) else v, "unit": spec.unit, "display_unit": spec.display,
                        "meaning": spec.doc, "source": source_of(spec, default, v), "default": default,
                        "limits": spec.allowed(), "plausible": list(spec.plausible) if spec.plausible else None}
    der = design.derived
    derived = {k: {"value": getattr(der, k), "unit": unit, "meaning": DERIVED_LABELS.get(k, k)}
               for k, (unit, _disp) in UNITS_OF_DERIVED.items()}
    return {"name": design.name, "fields": fields, "derived": derived}


@app.command()
def info(design_file: Optional[Path] = typer.Argument(None, help="design TOML file [default: the bundled paper prototype]"),
         as_json: bool = typer.Option(False, "--json", help="print one JSON object: every field (SI value, unit, meaning, source, limits, plausible range) and every derived quantity")):
    """Print the design and every derived quantity, with units (field names are never cut: they are what --vary takes)."""
    from rich.text import Text

    from .design.schema import UNITS_OF_DERIVED
    from .units import pretty

    try:
        if design_file is None:
            from .parameter_sets import design as bundled

            design = bundled("paper-prototype")
        else:
            design = load(design_file)
    except MagswimError as exc:
        fail(exc)
    if as_json:
        sys.stdout.write(json.dumps(_info_json(design), indent=1, default=str) + "\n")
        return
    rows = list(_design_rows(design))
    t = Table(title=Text(f"design {design.name}"), title_justify="left")
    t.add_column("field", no_wrap=True, min_width=max(len(r[0]) for r in rows))
    t.add_column("value", no_wrap=True)
    t.add_column("meaning", overflow="fold", ratio=3)
    t.add_column("source", overflow="fold", ratio=2)
    for path, v, spec, default in rows:
        if v is None:
            text = "(not set)" if spec.source.startswith("not given") else "(derived)"
        elif isinstance(v, float):
            text = pretty(v, spec.unit, spec.display)
        else:
            text = str(list(v) if isinstance(v, tuple) else v)
        t.add_row(Text(path), Text(text), Text(spec.doc), Text(source_of(spec, default, v)))
    out_console.print(t)
    dt = Table(title="derived quantities", title_justify="left")
    dt.add_column("quantity", no_wrap=True)
    dt.add_column("value", no_wrap=True)
    der = design.derived
    for k, (unit, disp) in UNITS_OF_DERIVED.items():
        dt.add_row(DERIVED_LABELS.get(k, k), pretty(getattr(der, k), unit, disp))
    dt.add_row("tau_p / tau_m", f"{der.tau_p / der.tau_m:.3g}")
    dt.add_row("rotor-magnet signs / flap sign", f"{list(der.rotor_signs)} / {der.flap_sign}")
    out_console.print(dt)


@app.command()
def init(
    name: str = typer.Argument("paper-prototype", help="the bundled parameter set to write (see --list)"),
    folder: Path = typer.Option(Path("."), "--dir", "-d", help="folder to write into"),
    force: bool = typer.Option(False, "--force", help="replace files that exist"),
    list_sets: bool = typer.Option(False, "--list", help="list the bundled parameter sets with their citations"),
):
    """Write a bundled design (with its comments) and its sample data into a folder, to start from."""
    from .outpaths import OutputPathError, inside, output_dir
    from .parameter_sets import PARAMETER_SETS, files

    if list_sets:
        for ps in PARAMETER_SETS.values():
            out_console.print(f"{ps.name}: {ps.description}. Source: {ps.citation}", markup=False, highlight=False)
        return
    try:
        texts = files(name)
        output_dir(folder, "--dir")
        paths = {fn: inside(folder, fn) for fn in texts}
        existing = [str(p) for p in paths.values() if p.exists()]
        if existing and not force:
            raise OutputPathError("--dir", folder, "a folder without these files, or --force to replace them",
                                  f"{', '.join(existing)} exist")
    except MagswimError as exc:
        fail(exc)
    for fn, text in texts.items():
        p = paths[fn]
        verb = "replaced" if p.exists() else "wrote"
        tmp = p.with_name(f".tmp-{fn}")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(p)
        out_console.print(f"{verb} {p}", markup=False, highlight=False)
    design_file = paths[f"{name}.toml"]
    out_console.print(f"next: magswim simulate {design_file}", markup=False, highlight=False)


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
_plain_help()


def main():
    _one_line_warnings()
    app()


if __name__ == "__main__":
    main()
