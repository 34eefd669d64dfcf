"""The on-disk cache of compiled code is keyed by the source of every compiled module.

numba stamps a cached function with its own file only: a kernel compiled together with a callee
from another module (the pipeline with the frozen-flap kernels, say) would keep the old callee
after that module alone changed. magswim's cache folder is named by a hash of all of them.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from magswim.physics import _jit

PACKAGE = Path(_jit.__file__).resolve().parents[1]


def _tree(tmp_path: Path) -> Path:
    root = tmp_path / "magswim"
    for sub in _jit.COMPILED_PACKAGES:
        shutil.copytree(PACKAGE / sub, root / sub, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def test_the_key_changes_when_any_compiled_module_changes_and_only_then(tmp_path):
    root = _tree(tmp_path)
    key = _jit.source_key(root)
    assert key == _jit.source_key(PACKAGE)  # the copy has the same sources
    (root / "physics" / "cache_probe.txt").write_text("not a module")
    assert _jit.source_key(root) == key  # only .py files count
    for rel in ("analysis/frozen.py", "physics/magnets.py", "engine/_loop.py"):
        f = root / rel
        old = f.read_bytes()
        f.write_bytes(old + b"\n# a comment changes the bytecode's line numbers too\n")
        assert _jit.source_key(root) != key, rel
        f.write_bytes(old)
        assert _jit.source_key(root) == key


def test_the_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    assert _jit.cache_dir() == str(tmp_path / "numba" / f"magswim-{_jit.source_key()}")
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("MAGSWIM_CACHE_DIR", str(tmp_path / "m"))
    assert _jit.cache_dir() == str(tmp_path / "m" / "numba" / f"magswim-{_jit.source_key()}")


def test_the_kernels_cache_in_that_folder():
    from magswim.analysis import pipeline

    if _jit._DISABLED:
        pytest.skip("MAGSWIM_NO_JIT=1: plain Python, nothing is cached")
    # (against cache_dir(), not numba.config.CACHE_DIR: numba resets that setting after any change
    # of the environment, which an earlier test in this process may have made)
    locator = pipeline.solve_design._cache._cache_path
    assert Path(locator).is_relative_to(Path(_jit.cache_dir()))
    assert Path(_jit.cache_dir()).name == f"magswim-{_jit.source_key()}"


PROBE = r"""
import json, sys
import numpy as np
import magswim
from magswim.analysis import pipeline as pl
from magswim.batch import simulate_many
from magswim.engine import _loop
d = magswim.load_design(sys.argv[1])
magswim.simulate(d)
simulate_many([d, d.with_changes({"drive.frequency": 5.0})], n_workers=2)
out = {}
for name, disp in (("solve_design", pl.solve_design), ("solve_block", pl.solve_block), ("advance", _loop.advance)):
    out[name] = [sum(disp.stats.cache_hits.values()), sum(disp.stats.cache_misses.values())]
print("RESULT=" + json.dumps(out))
"""


def _probe(example: str, env: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", PROBE, example], env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "Cannot cache" not in proc.stderr, proc.stderr  # numba's NumbaWarning for an uncachable kernel
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT=")][-1]
    return json.loads(line[len("RESULT="):])


def test_a_second_process_loads_every_entry_point_from_the_cache(example_path):
    """What simulate and simulate_many call is loaded from the disk cache by the next process, not
    compiled again (a kernel numba cannot cache, such as a prange loop calling another kernel,
    would be compiled anew by every process)."""
    if _jit._DISABLED:
        pytest.skip("MAGSWIM_NO_JIT=1: plain Python, nothing is cached")
    env = dict(os.environ)
    _probe(str(example_path), env)  # fills the cache if this session has not yet
    for name, (hits, misses) in _probe(str(example_path), env).items():
        assert hits >= 1 and misses == 0, name


@pytest.mark.slow
def test_a_cold_cache_compiles_the_loop_in_a_second_process(example_path, tmp_path):
    """With an empty cache and two CPUs, a second process compiles the integrator loop while the
    first compiles the pipeline: the first then loads the loop from the cache (a hit, no miss)."""
    from magswim.engine._loop import _cpus

    if _jit._DISABLED:
        pytest.skip("MAGSWIM_NO_JIT=1: plain Python, nothing is cached")
    if _cpus() < 2:
        pytest.skip("one CPU: the loop is compiled in this process")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    out = _probe(str(example_path), env)
    assert out["advance"] == [1, 0]  # compiled by the helper process, loaded here
    assert out["solve_design"][1] == 1 and out["solve_block"][1] == 1  # compiled here


def test_the_compile_helper_can_be_switched_off(monkeypatch):
    """MAGSWIM_COMPILE_HELPER=0 keeps every compile in this process; and an interpreter that is not
    Python (an application embedding one) never starts a helper."""
    from magswim.engine import _loop

    monkeypatch.setattr(_loop, "_cpus", lambda: 2)
    monkeypatch.setenv("MAGSWIM_COMPILE_HELPER", "1")
    monkeypatch.setattr(sys, "executable", "/usr/bin/python3")
    assert _loop._helper_allowed()
    monkeypatch.setenv("MAGSWIM_COMPILE_HELPER", "0")
    assert not _loop._helper_allowed()
    monkeypatch.setenv("MAGSWIM_COMPILE_HELPER", "1")
    monkeypatch.setattr(sys, "executable", "/opt/someapp/bin/someapp")
    assert not _loop._helper_allowed()
    monkeypatch.setattr(_loop, "_cpus", lambda: 1)
    monkeypatch.setattr(sys, "executable", "/usr/bin/python3")
    assert not _loop._helper_allowed()


def test_the_pipeline_takes_only_real_handles():
    """An integer that is not the compiled loop's address never reaches compiled code (it would be
    called as code): solve_batch refuses it, and takes the handle only by keyword."""
    import numpy as np

    from magswim.analysis import pipeline as pl
    from magswim.engine import _loop

    P = np.zeros((1, 40))
    Q = np.zeros((1, len(pl.Q)))
    out = np.zeros((1, 1))
    for bad in (8, 0, True, "advance"):
        with pytest.raises(TypeError, match="integrator handle"):
            pl.solve_batch(P, Q, pl.EVENT_ROWS, out, out, True, adv=bad)
    with pytest.raises(TypeError):
        pl.solve_batch(P, Q, pl.EVENT_ROWS, out, out, True, 8)  # the old positional nblock
    assert _loop.check_handle(_loop.handle()) == _loop.handle()
    assert _loop.check_handle(_loop.advance) is _loop.advance


@pytest.mark.parametrize("switch", ["NUMBA_DISABLE_JIT", "MAGSWIM_NO_JIT"])
def test_simulate_runs_with_numba_switched_off(example_path, switch):
    """NUMBA_DISABLE_JIT=1 (numba's own switch) and MAGSWIM_NO_JIT=1 (magswim's) run the whole
    pipeline, the engine's loop included, as plain Python."""
    code = ("import sys, magswim; d = magswim.load_design(sys.argv[1]).with_changes({'drive.frequency': 6.0}); "
            "r = magswim.simulate(d); print('THRUST', r.thrust_per_flap_N, r.status)")
    env = dict(os.environ, **{switch: "1"})
    proc = subprocess.run([sys.executable, "-c", code, str(example_path)], env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("THRUST")][-1]
    assert line.split()[2] == "ok" and float(line.split()[1]) > 0.0


def test_a_kernel_decorated_after_the_environment_changed_still_caches_in_magswims_folder():
    """numba reads its configuration from the environment again at the first compile after any
    change of the environment, and its cache folder then goes back to $NUMBA_CACHE_DIR or to the
    __pycache__ beside the source, out of magswim's source-keyed folder. Every magswim decoration
    sets the folder again, so a module imported after such a change caches where it should."""
    if _jit._DISABLED:
        pytest.skip("MAGSWIM_NO_JIT=1: plain Python, nothing is cached")
    code = (
        "import os, numba\n"
        "from pathlib import Path\n"
        "from magswim.physics import _jit\n"
        "os.environ['MAGSWIM_TEST_PROBE'] = '1'\n"
        "numba.njit(lambda x: x + 1)(1)\n"  # numba re-reads the environment here
        "print('RESET', numba.config.CACHE_DIR != _jit.cache_dir())\n"
        "from magswim.physics import magnets\n"  # decorated only now
        "print('IN', Path(magnets.rotor_sum._cache._cache_path).is_relative_to(_jit.cache_dir()))\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = dict(ln.split() for ln in proc.stdout.splitlines() if ln.startswith(("RESET", "IN")))
    assert lines["RESET"] == "True"  # the situation this test is about (numba 0.68 resets it)
    assert lines["IN"] == "True"
