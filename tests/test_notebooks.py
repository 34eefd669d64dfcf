"""The example notebooks (examples/notebooks/) run from top to bottom and print what they say.

Each notebook is executed with nbclient in a fresh kernel of this interpreter, in the notebook's
own folder (as Jupyter runs it). The notebooks are stored without outputs; nothing is written
back. The first notebook to run on a clean machine may compile the engine (25-40 s), hence the
generous per-cell timeout.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="the test extra installs nbformat")
nbclient = pytest.importorskip("nbclient", reason="the test extra installs nbclient")
pytest.importorskip("ipykernel", reason="the test extra installs ipykernel")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "examples" / "notebooks"
CELL_TIMEOUT_S = 300
NUMBER = r"([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)"


def _kernel_manager(tmp_path: Path):
    """A kernel manager that starts ipykernel with this interpreter (not whatever 'python3'
    kernel spec the machine happens to have installed)."""
    from jupyter_client import KernelManager
    from jupyter_client.kernelspec import KernelSpecManager

    spec_dir = tmp_path / "kernels" / "magswim-test"
    spec_dir.mkdir(parents=True)
    (spec_dir / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "magswim tests", "language": "python",
    }))
    ksm = KernelSpecManager(kernel_dirs=[str(tmp_path / "kernels")])
    return KernelManager(kernel_name="magswim-test", kernel_spec_manager=ksm)


def run_notebook(name: str, tmp_path: Path):
    path = NOTEBOOKS / name
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=CELL_TIMEOUT_S, km=_kernel_manager(tmp_path),
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    client.execute()  # raises CellExecutionError (with the traceback) when a cell fails
    return nb


def text_of(nb) -> str:
    """Every stream and text/plain output of the executed notebook, in order."""
    parts = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                parts.append(out["text"])
            elif out.get("output_type") in ("execute_result", "display_data"):
                parts.append(out.get("data", {}).get("text/plain", ""))
            elif out.get("output_type") == "error":  # not reached: execute() raises first
                parts.append(f"ERROR {out['ename']}: {out['evalue']}")
    return "\n".join(parts)


def n_images(nb) -> int:
    return sum("image/png" in out.get("data", {}) for cell in nb.cells for out in cell.get("outputs", []))


def number_after(label: str, text: str) -> float:
    m = re.search(re.escape(label) + r"\s*" + NUMBER, text)
    assert m, f"no {label!r} followed by a number in the notebook's output:\n{text[:3000]}"
    return float(m.group(1))


def positive_finite(x: float) -> bool:
    return math.isfinite(x) and x > 0


def test_notebooks_are_stored_without_outputs():
    paths = sorted(NOTEBOOKS.glob("*.ipynb"))
    assert len(paths) >= 2
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert not cell.outputs and cell.execution_count is None, f"{path.name}: saved with outputs"


def test_first_simulation(tmp_path):
    nb = run_notebook("01-first-simulation.ipynb", tmp_path)
    text = text_of(nb)
    assert re.search(r"^ok - ", text, re.M), text[:2000]
    thrust = number_after("thrust per flap   =", text)  # mN
    assert positive_finite(thrust)
    assert 1 < thrust < 100  # the prototype at 4 Hz: about 11 mN per flap
    assert positive_finite(number_after("energy/revolution =", text))
    assert number_after("beats per minute  =", text) == pytest.approx(960)  # one beat per magnet pass at 4 Hz
    assert positive_finite(number_after("25 mm flap:", text))
    assert "thrust_per_flap_N" in text and "energy_per_revolution_per_flap_J" in text  # the table of all scalars
    assert n_images(nb) >= 2  # Fig. 6 and the torque figure


def test_frequency_sweep(tmp_path):
    nb = run_notebook("02-frequency-sweep.ipynb", tmp_path)
    text = text_of(nb)
    assert "['ok']" in text, text[:2000]  # every frequency solved
    rows = re.findall(r"^\s*" + NUMBER + r"\s+" + NUMBER + r"\s+" + NUMBER + r"\s+" + NUMBER + r"\s+" + NUMBER + r"\s*$",
                      text, re.M)
    freqs = [float(r[0]) for r in rows]
    assert freqs == pytest.approx(list(2.0 + 0.5 * k for k in range(11))), rows
    for f, thrust, energy, bpm, cc in (map(float, r) for r in rows):
        assert positive_finite(thrust) and positive_finite(energy) and positive_finite(cc), (f, thrust, energy, cc)
        assert bpm == pytest.approx(4 * 60 * f)  # one beat per rotor-magnet pass (N_m = 4)
    assert positive_finite(number_after("largest thrust per flap:", text))
    assert n_images(nb) >= 1


def test_calibration(tmp_path):
    nb = run_notebook("03-calibration.ipynb", tmp_path)
    text = text_of(nb)
    moment = number_after("m~ =", text)  # A m^2
    assert 0.0125 < moment < 0.0170, moment  # docs/calibration.md: 0.01475 for the bundled ideal-cuboid table
    assert "'magnets.dipole_moment': 0.01475" in text
    assert positive_finite(number_after("thrust per flap, paper's m~:", text))
    assert positive_finite(number_after("thrust per flap, m~ of the table:", text))
    assert re.search(r'^dipole_moment = "0\.01475 A\*m\^2" # calibrated ', text, re.M), text[-2000:]
    assert n_images(nb) >= 1
