"""CLI command ``optimize``: the best design (or the Pareto front) over chosen fields, under the
motor, battery, beat and solve constraints. Thin: parse, call :mod:`magswim.studies.optimize`,
print."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import List, Optional

import typer

from .errors import MagswimError

VARY_HELP = ("field and bounds: path=lo:hi (units allowed, e.g. flap.length=15mm:30mm), path=lo:hi:step, "
             "path=a,b,c (a choice) or path=+-30% (around the design's value); repeat for more fields")
OBJECTIVE_HELP = ("what to optimise: thrust, energy_per_revolution, beats, speed, efficiency, endurance "
                  "(--list-objectives; speed and efficiency need body.drag_coefficient set); repeat for a Pareto front")


def _fail(exc: Exception):
    from .cli import fail

    fail(exc)


def _progress_bar(console):
    """A bar with the task's description (which carries the best value so far) and trials/s."""
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)
    from rich.text import Text

    from . import cli

    class RateColumn(ProgressColumn):
        def render(self, task):
            speed = task.finished_speed or task.speed
            return Text("-- trials/s" if speed is None else f"{speed:.3g} trials/s", style="progress.data.speed")

    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), RateColumn(),
                    TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(), console=console, transient=False,
                    disable=not cli.VERBOSITY)


def _list_objectives():
    from rich.table import Table

    from .cli import out_console
    from .studies.optimize import OBJECTIVES, SPEED_OBJECTIVES

    t = Table(title="objectives", title_justify="left")
    for c in ("name", "direction", "unit", "meaning"):
        t.add_column(c)
    for o in OBJECTIVES.values():
        note = (" (needs body.drag_coefficient set: magswim calibrate body-drag; trials with efficiency > 1 are "
                "infeasible)") if o.name in SPEED_OBJECTIVES else ""
        t.add_row(o.name, o.direction, o.display or o.unit or "1", o.description + note)
    out_console.print(t)


def _quantity(text: Optional[str], unit: str, option: str, example: str):
    if text is None:
        return None
    from .units import parse_quantity

    return parse_quantity(text.strip(), unit, option, example=example)


def _fmt(value: float, unit: str, display: Optional[str]) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    from .units import pretty

    return pretty(float(value), unit if unit != "1" else "", display if display else None)


def _results_table(ds, max_rows: int = 12):
    from rich.table import Table
    from rich.text import Text

    from .design import spec_of

    objs = json.loads(ds.attrs["objectives"])
    spec = json.loads(ds.attrs["optimize_spec"])
    paths = [v["path"] for v in spec["variables"]]
    best = [int(i) for i in json.loads(ds.attrs["best_trials"])]
    if len(objs) > 1:  # the Pareto set, sorted by the first objective
        o = objs[0]
        best.sort(key=lambda i: float(ds[o].values[i]) * (-1 if ds[o].attrs["direction"] == "maximize" else 1))
    title = "best feasible design" if len(objs) == 1 else f"Pareto front ({len(best)} designs)"
    t = Table(title=Text(title), title_justify="left")
    t.add_column("trial", justify="right")
    for p in paths:
        t.add_column(p, justify="right", no_wrap=True)
    for o in objs:
        t.add_column(f"{o} ({ds[o].attrs['direction'][:3]})", justify="right", no_wrap=True)
    t.add_column("beats/min", justify="right")
    for i in best[:max_rows]:
        row = [str(int(ds["trial"].values[i]))]
        for p in paths:
            s = spec_of(p)
            v = ds[p].values[i]
            row.append(str(int(v)) if s.kind == "int" else _fmt(float(v), s.unit, s.display))
        for o in objs:
            a = ds[o].attrs
            row.append(_fmt(float(ds[o].values[i]), a.get("units", ""), a.get("display_units")))
        row.append(f"{float(ds['beats_per_minute'].values[i]):.4g}")
        t.add_row(*row)
    if len(best) > max_rows:
        t.caption = f"{len(best) - max_rows} more in the file (variable 'best')"
    return t


def _best_warnings(ds) -> list[tuple[list[int], str]]:
    """The warnings of the best trial (one objective) or of the Pareto trials, each text once with
    the trials that have it."""
    from .studies.optimize import trial_warnings

    by_text: dict[str, list[int]] = {}
    for i in json.loads(ds.attrs["best_trials"]):
        for w in trial_warnings(ds, int(i)):
            by_text.setdefault(w, []).append(int(ds["trial"].values[int(i)]))
    return list((trials, text) for text, trials in by_text.items())


def _print_warnings(ds) -> None:
    """The best trial's (or each Pareto trial's) warnings, yellow on stderr (also with -q: they are
    part of the answer); on a front, a warning not every design has names its trials."""
    from types import SimpleNamespace

    from .cli import result_warnings

    n_best = len(json.loads(ds.attrs["best_trials"]))
    lines = []
    for trials, text in _best_warnings(ds):
        if n_best > 1 and len(trials) < n_best:
            text = f"trial{'s' if len(trials) > 1 else ''} {', '.join(map(str, trials))}: {text}"
        lines.append(text)
    result_warnings(SimpleNamespace(warnings=lines))


def _json(ds, out, files) -> dict:
    from .studies.optimize import trial_warnings

    objs = json.loads(ds.attrs["objectives"])
    spec = json.loads(ds.attrs["optimize_spec"])
    paths = [v["path"] for v in spec["variables"]]

    def num(v):
        v = float(v)
        return v if math.isfinite(v) else None

    best = []
    for i in json.loads(ds.attrs["best_trials"]):
        best.append({"trial": int(i), "fields": {p: num(ds[p].values[i]) for p in paths},
                     "objectives": {o: num(ds[o].values[i]) for o in objs},
                     "beats_per_minute": num(ds["beats_per_minute"].values[i]), "status": str(ds["status"].values[i]),
                     "warnings": trial_warnings(ds, int(i))})
    warns = list(dict.fromkeys(w for b in best for w in b["warnings"]))
    return {"objectives": {o: {"direction": ds[o].attrs["direction"], "unit": ds[o].attrs["units"]} for o in objs},
            "n_trials": int(ds.attrs["n_trials"]), "n_feasible": int(ds.attrs["n_feasible"]), "best": best,
            "warnings": warns,
            "file_netcdf": str(out), **({"file_png": str(files["png"])} if "png" in files else {})}


def optimize_cmd(
    design_file: Optional[Path] = typer.Argument(None, help="base design TOML file (not needed with --list-objectives)"),
    vary: Optional[List[str]] = typer.Option(None, "--vary", help=VARY_HELP),
    objective: Optional[List[str]] = typer.Option(None, "--objective", "-O", help=OBJECTIVE_HELP + " (default: thrust)"),
    trials: int = typer.Option(50, "--trials", "-n", help="number of trials in all (a resumed or extended study counts its earlier ones)"),
    sampler: str = typer.Option("auto", "--sampler", help="auto (= tpe), tpe (multivariate TPE), nsga2 (NSGA-II, for large budgets) or random"),
    seed: int = typer.Option(0, "--seed", help="seed of the sampler (the same seed gives the same trials)"),
    population: int = typer.Option(24, "--population", help="NSGA-II population per generation"),
    motor: str = typer.Option("mean", "--motor", help="motor torque constraint: mean (the robot's mean load torque <= what the motor's torque-speed line T_s (1 - f/f_0) gives at drive.frequency), peak (that, and the peak load torque <= drive.stall_torque) or off"),
    min_beats: Optional[float] = typer.Option(None, "--min-beats", help="the flap must beat at least this many times per minute (default: any beat, > 0)"),
    no_beat_check: bool = typer.Option(False, "--no-beat-check", help="do not require the flap to beat"),
    min_endurance: Optional[str] = typer.Option(None, "--min-endurance", help="battery endurance at least this, e.g. 10min (magswim.robot's energy budget)"),
    allow_unsolved: bool = typer.Option(False, "--allow-unsolved", help="accept trials whose solve did not end 'ok' (not periodic, penetrated)"),
    no_frequency_check: bool = typer.Option(False, "--no-frequency-check", help="accept drive.frequency above drive.max_frequency"),
    sets: Optional[List[str]] = typer.Option(None, "--set", help="fixed change to the base design: path=value (e.g. drive.frequency=5Hz)"),
    magnet_at_tip: bool = typer.Option(False, "--magnet-at-tip", help="keep the flap magnet at the free end: flap.magnet_position = flap.length - magnets.length/2 in every trial"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="output .nc file (default <design>-optimize.nc); the trials are kept beside it in <stem>.optuna.db"),
    plot: bool = typer.Option(True, "--plot/--no-plot", help="write a PNG beside the output: objective history (one objective) or the Pareto front (two or more)"),
    restart: bool = typer.Option(False, "--restart", help="discard a stored study of a different command"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace an output file made by a different optimisation"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object: the best design(s), their objectives, the files"),
    list_objectives: bool = typer.Option(False, "--list-objectives", help="list the objectives and exit"),
):
    """Optimise design fields for thrust, energy, speed, efficiency or endurance (several: a Pareto front), under motor, battery, beat and solve constraints. Resumable."""
    if list_objectives:
        _list_objectives()
        return
    if design_file is None:
        raise typer.BadParameter("the base design TOML file is missing (only --list-objectives runs without one)",
                                 param_hint="'DESIGN_FILE'")
    from .cli import compile_notice, err_console, load, note, out_console
    from .studies.optimize import Constraints, check_output, optimize, parse_bounds, storage_path
    from .studies.plans import parse_set

    try:
        design = load(design_file)
        changes = dict(parse_set(s) for s in (sets or []))
        if changes:
            design = design.with_changes(changes)
        if not vary:
            from .studies.optimize import OptimizeError

            raise OptimizeError("--vary", None, "at least one 'path=lo:hi' (e.g. --vary flap.length=15mm:30mm)")
        variables = [parse_bounds(v, design) for v in vary]
        if motor not in ("mean", "peak", "off"):
            from .studies.optimize import OptimizeError

            raise OptimizeError("--motor", motor, "'mean', 'peak' or 'off'")
        cons = Constraints(solve_ok=not allow_unsolved, beats=not no_beat_check, min_beats_per_minute=min_beats,
                           motor=None if motor == "off" else motor, frequency=not no_frequency_check,
                           min_endurance_s=_quantity(min_endurance, "s", "--min-endurance", "10 min"))
        out = check_output(out or Path(f"{design_file.stem}-optimize.nc"))
        objectives = list(objective or ["thrust"])
        from .studies.optimize import check_drag_calibrated
        from .studies.optimize import objective as _objective

        for o in objectives:
            _objective(o)
        check_drag_calibrated(design, objectives, [v.path for v in variables])
    except MagswimError as exc:
        _fail(exc)
    compile_notice(design.solver.engine)
    from . import cli

    bar = _progress_bar(err_console)
    task = bar.add_task(f"optimize {trials} trials", total=trials)
    messages = []

    def progress(done, total):
        if cli.VERBOSITY and not as_json and not bar.live.is_started:
            bar.start()
        bar.update(task, completed=done, total=total)

    from .studies.optimize import OBJECTIVES

    single = OBJECTIVES[objectives[0]] if len(objectives) == 1 else None
    best_val = [None]

    def callback(rec):
        if single is None or not math.isfinite(rec.best_so_far) or rec.best_so_far == best_val[0]:
            return
        best_val[0] = rec.best_so_far
        bar.update(task, description=f"optimize {trials} trials, best {single.name} "
                                     f"{_fmt(rec.best_so_far, single.unit, single.display)}")

    t0 = time.perf_counter()
    try:
        try:
            ds = optimize(design, vary=variables, objectives=objectives, constraints=cons, n_trials=trials,
                          sampler=sampler, seed=seed, magnet_at_tip=magnet_at_tip, population_size=population, out=out,
                          restart=restart, overwrite=overwrite, progress=progress, callback=callback,
                          report=lambda m: (messages.append(m), None if as_json else note(m)))
        finally:
            bar.stop()
    except KeyboardInterrupt:
        err_console.print(f"[yellow]interrupted:[/] the finished trials are kept in {storage_path(out)}; "
                          "run the same command again to resume")
        raise typer.Exit(code=130)
    except MagswimError as exc:
        _fail(exc)
    files = {}
    if plot:
        try:
            from .viz.optimize_plots import plot_optimization

            files["png"] = plot_optimization(ds, out.with_suffix(".png"))
        except OSError as exc:
            from .outpaths import OutputPathError

            _fail(OutputPathError("--out", out, "a folder that can be written", exc.strerror or str(exc)))
    if as_json:
        sys.stdout.write(json.dumps(_json(ds, out, files), indent=2) + "\n")
        return
    n_feas = int(ds.attrs["n_feasible"])
    if n_feas:
        out_console.print(_results_table(ds))
        _print_warnings(ds)
    else:
        err_console.print("[yellow]warning:[/] no trial met every constraint; the file's constraint_* variables say "
                          "which failed (margins > 0)")
    verb = "already complete" if any("already holds" in m for m in messages) else "wrote"
    out_console.print(f"{verb} {out}: {int(ds.attrs['n_trials'])} trials over "
                      f"{', '.join(v.path for v in variables)} ({n_feas} feasible) in {time.perf_counter() - t0:.1f} s",
                      markup=False, highlight=False)
    if "png" in files:
        out_console.print(f"wrote plot: {files['png']}", markup=False, highlight=False)


def register(app: typer.Typer) -> None:
    app.command("optimize")(optimize_cmd)
