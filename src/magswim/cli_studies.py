"""CLI commands of the design studies: ``sweep``, ``figures``, ``animate``. Thin: parse, call, print."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import List, Optional

import typer

from .errors import MagswimError


def _consoles():
    from .cli import err_console, out_console

    return out_console, err_console


def _compile_notice(engine=None):
    from .cli import compile_notice

    compile_notice(engine)


def _fail(exc: Exception):
    from .cli import fail

    fail(exc)


def _progress_bar(console, what: str):
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)
    from rich.text import Text

    class RateColumn(ProgressColumn):
        def render(self, task):
            speed = task.finished_speed or task.speed
            if speed is None:
                return Text("-- pts/s", style="progress.data.speed")
            return Text(f"{speed:.3g} pts/s", style="progress.data.speed")

    from . import cli

    return Progress(TextColumn(f"[bold]{what}"), BarColumn(), MofNCompleteColumn(), RateColumn(),
                    TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(), console=console, transient=False,
                    disable=not cli.VERBOSITY)


def sweep_cmd(
    design_file: Path = typer.Argument(..., help="base design TOML file"),
    vary: Optional[List[str]] = typer.Option(None, "--vary", help="grid axis: path=start:stop:step or path=a,b,c (units allowed, e.g. drive.frequency=2Hz:9Hz:0.25Hz); repeat for more axes"),
    sample: Optional[str] = typer.Option(None, "--sample", help="sampling plan method:n, method random, lhs or sobol (e.g. lhs:200); fields from --range"),
    ranges: Optional[List[str]] = typer.Option(None, "--range", "-r", help="sampled field: path=lo:hi (e.g. flap.length=18mm:26mm); repeatable"),
    seed: int = typer.Option(0, "--seed", help="seed of the sampling plan"),
    sets: Optional[List[str]] = typer.Option(None, "--set", help="fixed change to the base design: path=value (e.g. solver.samples_per_period=64)"),
    magnet_at_tip: bool = typer.Option(False, "--magnet-at-tip", help="keep the flap magnet at the free end: flap.magnet_position = flap.length - magnets.length/2 at every point"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="output file: .nc (netCDF), .zarr (Zarr store) or .csv (one row per point, units in the headers; default <design>-sweep.nc)"),
    chunk_size: Optional[int] = typer.Option(None, "--chunk-size", help="points per chunk written at once (default: about 20 chunks of 64-1024)"),
    workers: Optional[int] = typer.Option(None, "--workers", "-j", help="local worker processes (default: all cores)"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address, e.g. tcp://host:8786 (default: local cores)"),
    restart: bool = typer.Option(False, "--restart", help="discard a partial sweep left by a different command"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace an existing output file made by a different sweep"),
):
    """Sweep design fields over a grid or a sampling plan; write an xarray Dataset (netCDF/Zarr) or a CSV table. Resumable."""
    from .cli import load
    from .studies.plans import parse_set, plan_from_options
    from .studies.sweep import check_output, partial_dir, sweep

    out_console, err_console = _consoles()
    try:
        design = load(design_file)
        changes = dict(parse_set(s) for s in (sets or []))
        if changes:
            design = design.with_changes(changes)
        plan = plan_from_options(vary or [], sample, ranges or [], seed, magnet_at_tip)
        out = check_output(out or Path(f"{design_file.stem}-sweep.nc"))  # before any point is computed
    except MagswimError as exc:
        _fail(exc)
    _compile_notice(design.solver.engine)
    from .cli import note

    bar = _progress_bar(err_console, f"sweep {plan.n_points} points")
    task = bar.add_task("sweep", total=plan.n_points)
    messages = []

    def progress(done, total):  # the bar starts with the first point, not before the checks
        if not bar.live.is_started:
            bar.start()
        bar.update(task, completed=done)

    t0 = time.perf_counter()
    try:
        try:
            ds = sweep(design, plan, out=out, chunk_size=chunk_size, n_workers=workers, client=scheduler,
                       progress=progress, restart=restart, overwrite=overwrite,
                       report=lambda m: (messages.append(m), note(m)))
        finally:
            bar.stop()
    except KeyboardInterrupt:
        err_console.print(f"[yellow]interrupted:[/] finished chunks are saved in {partial_dir(out)}; "
                          "run the same command again to resume (only missing points are computed)")
        raise typer.Exit(code=130)
    except MagswimError as exc:
        _fail(exc)
    counts = json.loads(ds.attrs["status_counts"])
    verb = "already complete" if any("already holds" in m for m in messages) else "wrote"
    out_console.print(f"{verb} {out}: {plan.n_points} points over {', '.join(plan.paths)} "
                      f"({', '.join(f'{k}: {v}' for k, v in counts.items())}) in {time.perf_counter() - t0:.1f} s",
                      markup=False, highlight=False)


def figures_cmd(
    out: Path = typer.Option(Path("magswim-figures"), "--out", "-o", help="directory for the PNG and CSV files"),
    design_file: Optional[Path] = typer.Option(None, "--design", help="design file (default: the bundled paper prototype)"),
    step: Optional[str] = typer.Option(None, "--step", help="frequency step of the swept figures (default 0.25Hz)"),
    only: Optional[List[str]] = typer.Option(None, "--only", help="figures to make, e.g. --only fig10 (default all)"),
    workers: Optional[int] = typer.Option(None, "--workers", "-j", help="local worker processes (default: all cores)"),
):
    """Regenerate the paper's model figures (Figs. 6, 7, 8, 10, 12, 15) as PNG + CSV."""
    from .cli import load, status
    from .outpaths import output_dir
    from .studies import figures as F
    from .units import parse_quantity

    out_console, err_console = _consoles()
    try:
        output_dir(out, "--out")
        design = F.prototype_design() if design_file is None else load(design_file)
        df = None if step is None else parse_quantity(step, "Hz", "--step", example="0.25Hz")
        names = F.check_names(only)
        _compile_notice(design.solver.engine)
        with status("solving the designs behind the figures..."):
            figs = F.all_figures(design, names=names, frequency_step=df, n_workers=workers)
    except MagswimError as exc:
        _fail(exc)
    from .viz.figures import write_figures

    existed = set(out.iterdir())
    files = write_figures(figs, out)
    for name, paths in files.items():
        out_console.print(f"{name}: " + ", ".join(str(p) + (" (replaced)" if p in existed else "") for p in paths),
                          markup=False, highlight=False)


def animate_cmd(
    design_file: Path = typer.Argument(..., help="design TOML file"),
    frequency: Optional[str] = typer.Option(None, "--frequency", "-f", help="spindle frequency, e.g. 2Hz (overrides the design)"),
    out: Path = typer.Option(Path("flap.gif"), "--out", "-o", help="output .gif, or .mp4 (needs ffmpeg)"),
    frames: int = typer.Option(90, "--frames", help="frames in all, spread evenly over --periods flapping periods"),
    periods: int = typer.Option(2, "--periods", help="flapping periods shown"),
    fps: int = typer.Option(20, "--fps", help="frames per second"),
):
    """Animate the flap, the rotor and its magnets, the wall, and a time trace of z and the forces."""
    from .api import simulate
    from .cli import load, parse_frequency, status
    from .outpaths import output_file

    out_console, err_console = _consoles()
    try:
        from .viz.animation import check_animation_args

        check_animation_args(out, frames, periods, fps)
        output_file(out, "--out")
        design = load(design_file)
        _compile_notice(design.solver.engine)
        with status("solving to the periodic steady state..."):
            result = simulate(design, frequency=parse_frequency(frequency))
        if not result.timeseries.sizes:
            raise MagswimError(f"no time series to animate: {result.status}: {result.message}")
        from .viz.animation import animate

        existed = out.exists()
        with status(f"rendering {out}..."):
            path = animate(result, out, frames=frames, periods=periods, fps=fps)
    except MagswimError as exc:
        _fail(exc)
    out_console.print(f"{'replaced' if existed else 'wrote'} {path}" + (" (it existed)" if existed else ""),
                      markup=False, highlight=False)


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep_cmd)
    app.command("figures")(figures_cmd)
    app.command("animate")(animate_cmd)

