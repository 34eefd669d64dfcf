"""Each compiled kernel is compiled for one set of argument types.

numba compiles a separate specialisation of a kernel for every distinct set of argument types it
is called with, and an integer constant written in the call (``f(x, 2)``, or a variable still
holding ``0`` where the kernel is typed) is its own type, ``Literal[int](2)``: a second
specialisation, compiled beside the int64 one. Four kernels of the loop had one (2026-12-24).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from magswim.physics import _jit

#: kernels that are meant to have more than one specialisation: name -> why
SEVERAL = {"magswim.engine._radau._solve2": "the real and the complex 2x2 systems of the Radau step"}

PROBE = r"""
import importlib, json, pkgutil, sys
import numba
from numba.core.registry import CPUDispatcher
import magswim
from magswim.batch import simulate_many
d = magswim.load_design(sys.argv[1])
magswim.simulate(d)
simulate_many([d, d.with_changes({"drive.frequency": 5.0})], n_workers=2)
out = {}
for pkg in ("physics", "engine", "analysis"):
    for info in pkgutil.iter_modules(importlib.import_module("magswim." + pkg).__path__):
        name = f"magswim.{pkg}.{info.name}"
        mod = sys.modules.get(name)  # only what the solve imported
        for attr, obj in (vars(mod) if mod else {}).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == name and obj.overloads:
                out[f"{name}.{attr}"] = [[str(t) for t in sig] for sig in obj.overloads]
print("RESULT=" + json.dumps(out))
"""


@pytest.mark.slow
def test_a_cold_solve_compiles_each_kernel_once(example_path, tmp_path):
    """A cold ``simulate`` and ``simulate_many`` in one process (no helper process, so that every
    kernel is compiled here): each kernel has one specialisation (but :data:`SEVERAL`). A constant
    that every call passes (``N_SCALAR``, say) is one literal specialisation, and that is fine."""
    if _jit._DISABLED:
        pytest.skip("MAGSWIM_NO_JIT=1: nothing is compiled")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), MAGSWIM_COMPILE_HELPER="0")
    proc = subprocess.run([sys.executable, "-c", PROBE, str(example_path)], env=env, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT=")][-1]
    compiled = json.loads(line[len("RESULT="):])
    # the probe sees the kernels: the loop, the pipeline and the physics under it
    for name in ("magswim.engine._loop.advance", "magswim.analysis.pipeline.solve_design",
                 "magswim.analysis.pipeline.solve_block", "magswim.physics.magnets.rotor_sum"):
        assert name in compiled, name
    several = {k: sigs for k, sigs in compiled.items() if len(sigs) > 1 and k not in SEVERAL}
    assert not several, several
