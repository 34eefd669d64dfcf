"""Output names and paths: names made safe, files that stay in their folder, output paths checked
before computing, failed writes that leave nothing behind, and every resume state of a sweep."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

import magswim
from magswim import Design, load_design
from magswim.cli import app
from magswim.errors import DesignError
from magswim.outpaths import MAX_STEM, OutputPathError, inside, output_dir, output_file, safe_stem
from magswim.studies import sweep as S
from magswim.studies.plans import SweepError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "paper-prototype.toml"
runner = CliRunner()
VARY = ["drive.frequency=4Hz:5.5Hz:0.5Hz"]  # 4 points


@pytest.fixture(scope="module")
def base() -> Design:
    return load_design(EXAMPLE).with_changes({"solver.samples_per_period": 16, "solver.rtol": 1e-6})


def _named(tmp_path: Path, name: str) -> Path:
    text = EXAMPLE.read_text(encoding="utf-8")
    lines = [f"name = {json.dumps(name)}" if ln.startswith("name =") else ln for ln in text.splitlines()]
    p = tmp_path / "named.toml"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def _no_solve(monkeypatch):
    """Make any solve fail the test: the checks under test must come before computing."""
    import magswim.api

    def boom(*a, **k):
        raise AssertionError("computed before the output path was checked")

    monkeypatch.setattr(magswim.api, "simulate", boom)
    monkeypatch.setattr(S, "solve_chunk", boom)


# ------------------------------------------------------------------ names
@pytest.mark.parametrize("name", ["../escaped-by-name", "/abs/name", "..", "a/../../b", "C:\\x\\y", "[/]",
                                  "x\u202ey", "zero\u200bwidth", "CON", "  ", "ü-ok_1.5"])
def test_safe_stem_is_one_plain_file_name(name):
    stem = safe_stem(name)
    assert stem and len(stem) <= MAX_STEM
    assert "/" not in stem and "\\" not in stem and not stem.startswith(".")
    assert all(ch.isalnum() or ch in "_.+-" for ch in stem), stem
    assert stem.lower() != "con"
    assert Path(stem).name == stem


def test_safe_stem_keeps_readable_names_and_separates_long_ones():
    assert safe_stem("paper-prototype") == "paper-prototype"
    assert safe_stem("my robot 2") == "my_robot_2"
    a, b = safe_stem("a" * 150 + "1"), safe_stem("a" * 150 + "2")
    assert len(a) <= MAX_STEM and a != b


def test_inside_refuses_a_name_that_leaves_the_folder(tmp_path):
    assert inside(tmp_path, "x.nc") == tmp_path / "x.nc"
    for bad in ("../x.nc", "sub/x.nc", "/etc/x"):
        with pytest.raises(OutputPathError):
            inside(tmp_path, bad)


@pytest.mark.parametrize("name", ["x\u0000y", "tab\there", "a" * 201, ""])
def test_design_names_with_control_characters_or_too_long_are_refused(name):
    with pytest.raises(DesignError, match="name"):
        Design(name=name)


@pytest.mark.parametrize("name", ["../escaped-by-name", "/abs/name", "[/]", "[bold]x[/bold]"])
def test_simulate_writes_inside_out_and_reports_what_it_wrote(tmp_path, name):
    out = tmp_path / "out"
    res = runner.invoke(app, ["simulate", str(_named(tmp_path, name)), "--out", str(out), "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    written = Path(d["file_netcdf"])
    assert written.exists() and written.parent.resolve() == out.resolve()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["named.toml", "out"]  # nothing beside out/
    assert xr.load_dataset(written).attrs  # a real netCDF file


@pytest.mark.parametrize("name", ["[/]", "[bold]x[/bold]"])
def test_markup_in_a_name_is_printed_as_text(tmp_path, name):
    p = _named(tmp_path, name)
    res = runner.invoke(app, ["info", str(p)])
    assert res.exit_code == 0, res.output
    assert f"design {name}" in res.output
    res = runner.invoke(app, ["simulate", str(p), "--out", str(tmp_path / "o"), "--no-plot"])
    assert res.exit_code == 0, res.output
    assert name in res.output


# ------------------------------------------------------------------ output paths, checked first
def test_output_dir_and_file_checks(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    with pytest.raises(OutputPathError, match="is a file"):
        output_dir(f)
    with pytest.raises(OutputPathError, match="a_file is a file"):
        output_dir(f / "sub")
    with pytest.raises(OutputPathError, match="its folder"):
        output_file(f / "x.nc")
    with pytest.raises(OutputPathError, match="existing folder"):
        output_file(tmp_path)
    assert output_dir(tmp_path / "new" / "deep").is_dir()


def test_a_folder_that_cannot_be_written_is_a_clear_error(tmp_path, monkeypatch):
    import magswim.outpaths as op

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(op.tempfile, "mkstemp", denied)
    with pytest.raises(OutputPathError, match="Permission denied"):
        output_dir(tmp_path)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root can write a read-only folder")
def test_a_read_only_folder_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="ro"):
            output_dir(ro)
    finally:
        ro.chmod(0o700)


@pytest.mark.parametrize("command", [
    ["simulate", str(EXAMPLE), "--out", "{file}"],
    ["simulate", str(EXAMPLE), "--out", "{file}/sub"],
    ["sweep", str(EXAMPLE), "--vary", "drive.frequency=4,5", "--out", "{file}/x.nc"],
    ["sweep", str(EXAMPLE), "--vary", "drive.frequency=4,5", "--out", "{folder}", "--overwrite"],
    ["sweep", str(EXAMPLE), "--vary", "drive.frequency=4,5", "--out", "{zarr_file}", "--overwrite"],
    ["figures", "--out", "{file}"],
    ["animate", str(EXAMPLE), "--out", "{gif_folder}"],
    ["calibrate", "stiffness", "--design", str(EXAMPLE), "--measured-deflection", "5mm", "--report", "{file}/r"],
])
def test_cli_checks_the_output_before_computing_and_says_so_on_one_line(tmp_path, monkeypatch, command):
    _no_solve(monkeypatch)
    import magswim.studies.calibration as cal
    import magswim.studies.figures as fig

    monkeypatch.setattr(fig, "all_figures", lambda *a, **k: pytest.fail("computed"))
    monkeypatch.setattr(cal, "stiffness_check", lambda *a, **k: pytest.fail("computed"))
    (tmp_path / "f").write_text("x")
    (tmp_path / "d.nc").mkdir()
    (tmp_path / "z.zarr").write_text("x")
    (tmp_path / "g.gif").mkdir()
    paths = {"file": tmp_path / "f", "folder": tmp_path / "d.nc", "zarr_file": tmp_path / "z.zarr",
             "gif_folder": tmp_path / "g.gif"}
    args = [a.format(**{k: str(v) for k, v in paths.items()}) for a in command]
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    res = runner.invoke(app, args, env={"COLUMNS": "50"})
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: --") and "Traceback" not in res.output, res.output
    assert str(tmp_path) in lines[0]  # the path whole, on one line, though the terminal is 50 wide
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before  # nothing written


def test_a_failed_final_write_leaves_no_tmp_and_a_rerun_writes_it(tmp_path, base, monkeypatch):
    out = tmp_path / "s.nc"
    real = xr.Dataset.to_netcdf

    def full_disk(self, path=None, *a, **k):
        Path(path).write_bytes(b"partly")  # a write that fails halfway
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", full_disk)
    with pytest.raises(OutputPathError, match="No space left.*rerun"):
        S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=2)
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))
    assert len(list(S.partial_dir(out).glob("chunk-*.npz"))) == 2  # the computed points are kept
    monkeypatch.setattr(xr.Dataset, "to_netcdf", real)
    monkeypatch.setattr(S, "solve_chunk", lambda *a, **k: pytest.fail("recomputed"))
    ds = S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=2)
    xr.testing.assert_identical(xr.load_dataset(out), ds)
    assert not S.partial_dir(out).exists()


# ------------------------------------------------------------------ resume states
@pytest.fixture(scope="module")
def reference(base, tmp_path_factory):
    return S.sweep(base, vary=VARY, out=tmp_path_factory.mktemp("ref") / "ref.nc", n_workers=1, chunk_size=1)


def _interrupted(base, out, monkeypatch, after: int):
    """A sweep of 4 one-point chunks stopped after ``after`` chunks (as a kill would)."""
    real, calls = S.solve_chunk, []

    def dying(design, changes, *a, **kw):
        if len(calls) == after:
            raise KeyboardInterrupt
        calls.append(1)
        return real(design, changes, *a, **kw)

    monkeypatch.setattr(S, "solve_chunk", dying)
    with pytest.raises(KeyboardInterrupt):
        S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1)
    monkeypatch.setattr(S, "solve_chunk", real)


def _counting(monkeypatch):
    real, solved = S.solve_chunk, []

    def counting(design, changes, *a, **kw):
        solved.append(len(changes))
        return real(design, changes, *a, **kw)

    monkeypatch.setattr(S, "solve_chunk", counting)
    return solved


def test_an_empty_partial_folder_starts_afresh(tmp_path, base, reference, monkeypatch):
    out = tmp_path / "e.nc"
    S.partial_dir(out).mkdir()  # killed between creating the folder and writing its manifest
    (S.partial_dir(out) / ".tmp-abc").write_bytes(b"half")
    ds = S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1)
    xr.testing.assert_identical(ds, reference)
    assert not S.partial_dir(out).exists()


def test_a_partial_folder_without_manifest_resumes_its_own_chunks(tmp_path, base, reference, monkeypatch):
    out = tmp_path / "m.nc"
    _interrupted(base, out, monkeypatch, after=2)
    (S.partial_dir(out) / "manifest.json").unlink()
    solved = _counting(monkeypatch)
    ds = S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1)
    assert sum(solved) == 2  # only the missing points
    xr.testing.assert_identical(ds, reference)


def test_chunks_of_another_sweep_without_manifest_are_refused_not_discarded(tmp_path, base, monkeypatch):
    out = tmp_path / "o.nc"
    _interrupted(base, out, monkeypatch, after=1)
    (S.partial_dir(out) / "manifest.json").unlink()
    chunks = sorted(S.partial_dir(out).glob("chunk-*.npz"))
    with pytest.raises(SweepError, match="another sweep.*--restart"):
        S.sweep(base, vary=["drive.frequency=6Hz:7.5Hz:0.5Hz"], out=out, n_workers=1)
    assert sorted(S.partial_dir(out).glob("chunk-*.npz")) == chunks


def test_a_leftover_partial_folder_beside_the_finished_file_is_cleaned_up(tmp_path, base, reference, monkeypatch):
    out = tmp_path / "f.nc"
    S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1)
    before = out.read_bytes()
    part = S.partial_dir(out)
    part.mkdir()  # a kill while the finished sweep removed its chunks: the manifest already gone
    (part / "chunk-000000000003.npz").write_bytes(b"")
    _no_solve(monkeypatch)
    ds = S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1)
    xr.testing.assert_identical(ds, reference)
    assert out.read_bytes() == before and not part.exists()


# ------------------------------------------------------------------ notes and messages
def test_left_out_tables_are_named_once(tmp_path):
    with pytest.warns(magswim.errors.MagswimWarning, match=r"no \[flap\], \[magnets\].*defaults"):
        magswim.loads_design("", "empty.toml", "empty.toml")
    text = EXAMPLE.read_text(encoding="utf-8")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a whole file: no note
        magswim.loads_design(text)
    p = tmp_path / "part.toml"
    p.write_text('[drive]\nfrequency = "5 Hz"\n')
    res = runner.invoke(app, ["info", str(p)])
    assert res.exit_code == 0
    notes = [ln for ln in res.output.splitlines() if ln.startswith("note:")]
    assert len(notes) == 1 and "[flap]" in notes[0] and "[drive]" not in notes[0]


def test_integration_failure_says_where_and_what_to_try(prototype):
    from magswim.analysis import pipeline as pl
    from magswim.engine.status import Status

    stats = np.zeros(pl.N_STATS)
    stats[pl.Stats.T_END], stats[pl.Stats.Z_END], stats[pl.Stats.ZD_END] = 0.123, 0.0052, -0.31
    stats[pl.Stats.PERIODS] = 3
    for code in (Status.STEP_FAILED, Status.TOO_MANY_EVENTS):
        status, msg = pl.describe_stats(int(code), stats, prototype.solver)
        assert status == "failed"
        assert "t = 0.123 s" in msg and "z = 5.2 mm" in msg and "z' = -0.31 m/s" in msg
        assert "contact.damping" in msg and "solver.rtol" in msg


def test_a_stopped_solve_records_the_state_where_it_stopped(prototype):
    from magswim.analysis import pipeline as pl

    d = prototype.with_changes({"solver.max_steps": 1000, "contact.damping": 4.22, "solver.rtol": 1e-11})
    sol = pl.solve(d)
    assert sol.status == "budget"
    t, z, zd = sol.stat(pl.Stats.T_END), sol.stat(pl.Stats.Z_END), sol.stat(pl.Stats.ZD_END)
    assert 0 < t < d.solver.max_periods * d.derived.tau_m
    # the flap magnet between the wall's band and its largest reach; the speed finite
    assert d.derived.rest_position - d.derived.contact_band < z < d.derived.rest_position + d.flap.length
    assert np.isfinite(zd)


def test_a_partial_folder_that_holds_no_point_yields_to_another_sweep(tmp_path, base, reference):
    out = tmp_path / "n.nc"
    part = S.partial_dir(out)
    part.mkdir()  # a run that failed before its first chunk (say, an unreachable Dask scheduler)
    (part / "manifest.json").write_text(json.dumps({"format": S.FORMAT, "hash": "another plan", "n_points": 9}))
    ds = S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1)
    xr.testing.assert_identical(ds, reference)


def test_a_second_sweep_to_the_same_output_is_refused_while_the_first_writes(tmp_path, base, monkeypatch):
    out = tmp_path / "c.nc"
    lock = S._sweep_lock(out)
    lock.__enter__()
    try:
        _no_solve(monkeypatch)
        with pytest.raises(SweepError, match="another magswim sweep"):
            S.sweep(base, vary=VARY, out=out, n_workers=1)
    finally:
        lock.__exit__(None, None, None)
    assert not list(tmp_path.iterdir())  # no lock file left


def test_a_sweep_says_when_it_resumes_or_has_nothing_to_do(tmp_path, base, monkeypatch):
    out = tmp_path / "r.nc"
    _interrupted(base, out, monkeypatch, after=1)
    said = []
    S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1, report=said.append)
    assert said == ["resuming: 1 of 4 points were computed by an earlier run; computing the other 3"]
    said.clear()
    S.sweep(base, vary=VARY, out=out, n_workers=1, chunk_size=1, report=said.append)
    assert len(said) == 1 and "already holds this sweep" in said[0]


@pytest.mark.parametrize("args", [["figures", "--step", "0Hz", "--out", "{new}/figs"],
                                  ["calibrate", "magnet", "{empty}", "--report", "{new}/report"]])
def test_a_refused_input_leaves_no_empty_output_folder(tmp_path, args):
    """The output folder is checked (and so created) before anything is computed; when another
    input is then refused, the folders that check created, still empty, are removed again. A
    folder that existed before stays."""
    from magswim.cli import app

    empty = tmp_path / "empty.csv"
    empty.write_text("")
    kept = tmp_path / "kept"
    kept.mkdir()
    for base in (tmp_path / "new", kept):
        res = CliRunner().invoke(app, [a.format(new=base, empty=empty) for a in args], env={"COLUMNS": "200"})
        assert res.exit_code == 2 and res.output.startswith("error: "), res.output
    assert not (tmp_path / "new").exists()
    assert kept.is_dir() and list(kept.iterdir()) == []


def test_the_cleanup_removes_only_the_empty_folders_its_checks_made(tmp_path):
    """Deepest first, each only while empty; a folder someone else made beside them, a folder that
    existed and a folder holding a file stay. A refused path still removes what its check made."""
    from magswim import outpaths as O

    O.forget_created()
    output_dir(tmp_path / "new" / "a" / "b")
    (tmp_path / "new" / "theirs").mkdir()  # made by another process meanwhile
    output_dir(tmp_path / "kept" / "x")
    (tmp_path / "kept" / "x" / "result.nc").write_text("")
    O.remove_created_if_empty()
    assert not (tmp_path / "new" / "a").exists()
    assert (tmp_path / "new" / "theirs").is_dir() and (tmp_path / "kept" / "x" / "result.nc").is_file()
    # a check that fails after making a folder (a name too long for the file system)
    with pytest.raises(OutputPathError):
        output_dir(tmp_path / "made" / ("n" * 300))
    O.remove_created_if_empty()
    assert not (tmp_path / "made").exists()
    # an earlier command's folders are kept once it has succeeded
    output_dir(tmp_path / "earlier")
    O.forget_created()
    O.remove_created_if_empty()
    assert (tmp_path / "earlier").is_dir()
