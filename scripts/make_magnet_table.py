"""Regenerate the sample repulsion table shipped with magswim (the paper's N42 magnets).

    .venv/bin/python scripts/make_magnet_table.py [OUT.csv]

Two 3.18 x 3.18 x 1.59 mm cuboids, Br 1.32 T, magnetised through the 1.59 mm
thickness, facing and repelling, centre distances 2-20 mm (60, geometric),
computed with magpylib.getFT (see the file's comment lines). Then prints the
eq. (11) fit for delta >= 3.2 mm beside the paper's m~ and Br V / mu0.
"""

import sys
from pathlib import Path

from magswim.studies import calibration as cal


def main(out: Path = cal.SAMPLE_TABLE) -> None:
    table = cal.magnet_force_table((3.18e-3, 3.18e-3, 1.59e-3), 1.32, start=2e-3, stop=20e-3, points=60)
    table.to_csv(out)
    print(f"wrote {out} (mesh {table.meshing}, mesh error estimate {table.mesh_error:.2g})")
    for weighting in cal.WEIGHTINGS:
        fit = cal.fit_force_table(cal.read_force_table(out), min_distance=3.2e-3, weighting=weighting)
        lo, hi = fit.interval
        print(f"{weighting:>8} fit, delta >= 3.2 mm: m~ = {fit.moment:.5g} A m^2 [{lo:.5g}, {hi:.5g}], "
              f"rms relative residual {fit.rms_relative_residual:.1%}")
    print(f"paper: {cal.PAPER_DIPOLE_MOMENT:g} A m^2; Br V / mu0 = {table.dipole_moments[0]:.5g} A m^2")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else cal.SAMPLE_TABLE)
