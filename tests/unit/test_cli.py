"""The command line: simulate and info, as a user runs them."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from typer.testing import CliRunner

from magswim.cli import app

runner = CliRunner()


def test_simulate_json_writes_files(tmp_path, example_path):
    res = runner.invoke(app, ["simulate", str(example_path), "--frequency", "5.2Hz", "--out", str(tmp_path),
                              "--json", "--no-plot"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["frequency_Hz"] == 5.2
    for key in ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "peak_torque_frozen_Nm", "beats_per_minute"):
        assert isinstance(d[key], float)
    assert (tmp_path / "paper-prototype_5.2Hz.nc").exists()
    assert not (tmp_path / "paper-prototype_5.2Hz.png").exists()


def test_simulate_table_and_png(tmp_path, example_path):
    res = runner.invoke(app, ["simulate", str(example_path), "--out", str(tmp_path), "--csv"])
    assert res.exit_code == 0, res.output
    assert "mean thrust, one flap" in res.stdout and "beats per minute" in res.stdout
    assert (tmp_path / "paper-prototype_4Hz.png").stat().st_size > 10_000
    assert (tmp_path / "paper-prototype_4Hz.csv").exists()


def test_info_lists_derived_quantities(example_path):
    res = runner.invoke(app, ["info", str(example_path)])
    assert res.exit_code == 0, res.output
    for words in ("equivalent mass", "stiffness k_b", "tau_p", "tau_m", "Reynolds", "rest position", "8.245 mm"):
        assert words in res.stdout, words


def test_bad_frequency_and_bad_file(tmp_path, example_path):
    res = runner.invoke(app, ["simulate", str(example_path), "--frequency", "0Hz", "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert "drive.frequency" in res.output and ">= 0.01" in res.output
    res = runner.invoke(app, ["simulate", str(example_path), "--frequency", "4 mm", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "--frequency" in res.output
    bad = tmp_path / "bad.toml"
    bad.write_text('[flap]\nlength = "20 kg"\n')
    res = runner.invoke(app, ["info", str(bad)])
    assert res.exit_code == 2
    assert "flap.length" in res.output and "a length" in res.output


# ------------------------------------------------------------------ start-up: what each command imports
# Asserted on the modules imported, not on seconds (the test machines are shared and noisy).

ROOT = Path(__file__).resolve().parents[2]

#: never needed to print help (numba, xarray, scipy, matplotlib: the issue; numpy, pint, dask: they follow)
NOT_FOR_HELP = ("numba", "xarray", "matplotlib", "scipy", "numpy", "pint", "dask", "pandas")
#: the parts of scipy the engine uses; ``import pint`` itself imports the bare ``scipy`` package
#: (pint/compat.py: ``import scipy``), which loads none of these
SCIPY_ENGINE = ("scipy.optimize", "scipy.integrate", "scipy.interpolate", "scipy.linalg", "scipy.sparse",
                "scipy.signal", "scipy.stats")


def _modules_after(argv, *, check=True):
    """Run ``magswim <argv>`` through ``magswim.cli.main`` in a fresh interpreter; the modules it imported."""
    code = textwrap.dedent(f"""
        import json, sys
        from magswim.cli import main
        sys.argv = ["magswim", *{list(argv)!r}]
        try:
            main()
        except SystemExit as exc:
            code = exc.code
        else:
            code = 0
        print("\\nMODULES=" + json.dumps({{"exit": code, "modules": sorted(sys.modules)}}))
    """)
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("MODULES=")][-1]
    out = json.loads(line[len("MODULES="):])
    if check:
        assert out["exit"] in (0, None), proc.stdout + proc.stderr
    return set(out["modules"])


def _loaded(modules, names):
    return sorted(n for n in names if n in modules)


def test_help_imports_nothing_heavy():
    for argv in (["--help"], ["calibrate", "--help"], ["sweep", "--help"], ["simulate", "--help"]):
        mods = _modules_after(argv)
        assert "magswim.cli" in mods
        assert _loaded(mods, NOT_FOR_HELP) == [], argv
        assert _loaded(mods, ("magswim.api", "magswim.engine", "magswim.batch", "magswim.result",
                              "magswim.studies", "magswim.viz", "magswim.physics")) == [], argv


def test_info_imports_no_xarray_matplotlib_or_engine(example_path):
    mods = _modules_after(["info", str(example_path)])
    assert "magswim.design" in mods  # it did load the design
    assert _loaded(mods, ("xarray", "matplotlib", "magswim.api", "magswim.engine", "magswim.batch",
                          "magswim.result", "magswim.studies", "magswim.viz", *SCIPY_ENGINE)) == []


def test_info_does_not_import_numba(example_path):
    assert "numba" not in _modules_after(["info", str(example_path)])


def test_package_names_resolve_lazily():
    code = textwrap.dedent("""
        import sys, magswim
        assert magswim.__version__ and issubclass(magswim.DesignError, magswim.MagswimError)
        names = dir(magswim)
        assert set(magswim.__all__) <= set(names), names
        heavy = [m for m in ("numba", "xarray", "scipy", "matplotlib", "numpy", "pint") if m in sys.modules]
        assert heavy == [], heavy
        from magswim import load_design, Design
        from magswim.design import Design as D2
        assert Design is D2 and magswim.load_design is load_design
        try:
            magswim.no_such_name
        except AttributeError as exc:
            assert "no_such_name" in str(exc)
        else:
            raise AssertionError("no AttributeError")
    """)
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr


def test_public_names_are_the_real_objects():
    import magswim
    from magswim.api import simulate
    from magswim.result import SimulationResult, load_result

    assert magswim.simulate is simulate
    assert magswim.SimulationResult is SimulationResult and magswim.load_result is load_result


# ------------------------------------------------------------------ the compile notice

JITMOD = '''
import numba


@numba.njit(cache=True)
def add(a, b):
    return a + b {extra}
'''

PROBE = '''
import importlib, json, sys
sys.path.insert(0, sys.argv[1])
mod = importlib.import_module("jitmod_probe")
from magswim._jitcache import needs_compile
before = needs_compile([mod.add])
after = None
if sys.argv[2] == "call":
    assert mod.add(1.0, 2.0) == 3.0
    after = needs_compile([mod.add])
print("RESULT=" + json.dumps([before, after]))
'''


def _probe(tmp_path, action):
    import os

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    env.pop("NUMBA_DISABLE_JIT", None)
    proc = subprocess.run([sys.executable, "-c", PROBE, str(tmp_path), action], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT=")][-1]
    return tuple(json.loads(line[len("RESULT="):]))


def test_needs_compile_follows_the_disk_cache(tmp_path):
    src = tmp_path / "jitmod_probe.py"
    src.write_text(JITMOD.format(extra=""))
    assert _probe(tmp_path, "look") == (True, None)    # nothing cached yet
    assert _probe(tmp_path, "call") == (True, False)   # compiles (and caches); then compiled in-process
    assert _probe(tmp_path, "look") == (False, None)   # a second process finds the cache
    src.write_text(JITMOD.format(extra="+ 0.0"))       # the source changed: the cache is stale
    assert _probe(tmp_path, "look") == (True, None)
    assert _probe(tmp_path, "call") == (True, False)
    assert _probe(tmp_path, "look") == (False, None)


def test_needs_compile_is_fail_safe():
    import numba

    from magswim._jitcache import compile_notice, needs_compile

    def plain(x):
        return x

    uncached = numba.njit(lambda x: x + 1)  # no cache=True: numba's NullCache, nothing to look at
    assert needs_compile([]) is False
    assert needs_compile([plain, object(), None, uncached]) is False
    said = []
    assert compile_notice([plain, uncached], said.append) is False and said == []

    def broken():
        raise RuntimeError("boom")
        yield

    assert compile_notice(broken(), said.append) is False and said == []


def test_simulate_prints_the_compile_notice_only_when_compiling(tmp_path, example_path, monkeypatch):
    import magswim._jitcache as J
    import magswim.engine as E

    monkeypatch.setattr(E, "entry_points", lambda: [], raising=False)
    args = ["simulate", str(example_path), "--out", str(tmp_path), "--json", "--no-plot"]

    monkeypatch.setattr(J, "needs_compile", lambda ds: True)
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "compiling the engine (once" in res.stderr and "disk cache" in res.stderr
    assert json.loads(res.stdout)["frequency_Hz"] == 4.0  # the notice stays off stdout

    monkeypatch.setattr(J, "needs_compile", lambda ds: False)
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "compiling" not in res.stderr


def test_compile_notice_skipped_without_entry_points_or_for_reference(monkeypatch):
    import magswim._jitcache as J
    import magswim.api as A

    said = []
    monkeypatch.setattr(J, "needs_compile", lambda ds: True)
    monkeypatch.setattr(A, "entry_points", lambda: 1 / 0)  # the entry points cannot be listed
    assert J.engine_notice(said.append) is False and said == []
    monkeypatch.setattr(A, "entry_points", lambda: [])
    assert J.engine_notice(said.append, "reference") is False and said == []
    assert J.engine_notice(said.append, "fast") is True and len(said) == 1

@pytest.mark.parametrize("args, words", [
    (["uncertainty", "{example}", "--level", "abc"], "Invalid value for '--level'"),
    (["simulate", "{example}", "--bogus"], "No such option: --bogus"),
    (["sweep"], "Missing argument"),
    (["calibrate", "magnet"], "Missing argument"),
])
def test_usage_errors_are_one_line_whatever_the_terminal_width(example_path, args, words):
    args = [a.format(example=example_path) for a in args]
    res = runner.invoke(app, args, env={"COLUMNS": "40"})
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1, res.output
    assert lines[0].startswith("error: ") and words in lines[0] and "--help" in lines[0]


@pytest.mark.parametrize("value, words", [("abc", "a number is needed"), ("5", ">= 1e-12 and <= 0.1"),
                                          ("nan", "finite")])
def test_rtol_flag_is_checked_as_the_design_field(example_path, value, words):
    """--rtol overrides solver.rtol, so it gets the field's bounds and message, with the flag named."""
    res = runner.invoke(app, ["simulate", str(example_path), "--rtol", value, "--json"], env={"COLUMNS": "200"})
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: --rtol (solver.rtol): must be"), res.output
    assert f"instead received '{value}'" in lines[0] and words in lines[0]
