"""Physics checks of the calibration workflow.

* The magpylib force table: independent surface-charge integral, far-field dipole
  limit with the expected (a/delta)^2 correction, length scaling F ~ L^2.
* The shipped sample table: made as its header says, and its eq. (11) fit.
* C_d recovered from a synthetic, noisy amplitude of the model itself.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.constants import mu_0

import magswim
from magswim.studies import calibration as cal

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "paper-prototype.toml"
SIZE = (3.18e-3, 3.18e-3, 1.59e-3)
BR = 1.32
M_VOLUME = BR * math.prod(SIZE) / mu_0  # Br V / mu0, A m^2


def surface_charge_force(delta, size=SIZE, br=BR, n=24):
    """z-force [N] on a target cuboid (polarisation -br e_z) centred at delta on the axis of a source (+br e_z).

    For a uniformly magnetised target in a curl-free field, F = sum over its faces of
    sigma_m B dA with sigma_m = M . n: only the top and bottom faces carry charge, so
    F_z = M_z [int_top B_z dA - int_bottom B_z dA], M_z = -br/mu0. B of the source from
    magpylib's analytic cuboid field, integrated by Gauss-Legendre (no finite differences).
    """
    import magpylib as magpy

    a, b, c = size
    src = magpy.magnet.Cuboid(dimension=size, polarization=(0, 0, br))
    x, w = np.polynomial.legendre.leggauss(n)
    X, Y = np.meshgrid(x * a / 2, x * b / 2)
    W = np.outer(w, w) * (a / 2) * (b / 2)
    total = 0.0
    for z, sign in ((delta + c / 2, 1.0), (delta - c / 2, -1.0)):
        pts = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)
        bz = src.getB(pts)[:, 2].reshape(X.shape)
        total += sign * float(np.sum(W * bz))
    return (-br / mu_0) * total  # the force on the target along +z (repulsion positive)


def test_table_matches_an_independent_surface_charge_integral():
    d = np.array([2.0e-3, 3.2e-3, 6e-3])
    table = cal.magnet_force_table(distances=d)
    ref = np.array([surface_charge_force(x) for x in d])
    assert np.all(ref > 0)
    np.testing.assert_allclose(table.force, ref, rtol=5e-4)
    assert table.mesh_error < 2e-3


def test_table_tends_to_the_point_dipole_force_far_away():
    d = np.array([20e-3, 40e-3, 80e-3, 160e-3])
    table = cal.magnet_force_table(distances=d, cells=256)
    dipole = 6 * mu_0 / (4 * math.pi) * M_VOLUME**2 / d**4
    dev = table.force / dipole - 1
    assert abs(dev[-1]) < 1e-3
    # finite size corrections fall like (a/delta)^2: a factor 4 per doubling of the distance
    np.testing.assert_allclose(dev[:-1] / dev[1:], 4.0, rtol=0.05)


def test_force_scales_with_length_squared():
    d = np.array([4e-3, 8e-3])
    small = cal.magnet_force_table(distances=d, cells=256)
    big = cal.magnet_force_table(size=tuple(2 * s for s in SIZE), distances=2 * d, cells=256)
    np.testing.assert_allclose(big.force / small.force, 4.0, rtol=1e-6)


def test_sample_table_is_what_its_header_says():
    table = cal.read_force_table(cal.SAMPLE_TABLE)
    text = " ".join(table.comments)
    for needed in ("magpylib", "getFT", "1.32 T", "3.18x3.18x1.59 mm", "mesh", "repelling"):
        assert needed in text
    assert table.distance.min() == pytest.approx(2e-3) and table.distance.max() == pytest.approx(20e-3)
    rows = [0, 15, len(table.distance) - 1]
    fresh = cal.magnet_force_table(distances=table.distance[rows])
    np.testing.assert_allclose(table.force[rows], fresh.force, rtol=1e-6)


def test_sample_table_dipole_fit():
    """The eq. (11) fit for delta >= 3.2 mm lies below Br V/mu0 (finite cuboids repel less than
    point dipoles at every distance) and above the moment implied by the closest point used.
    (The paper's 9.11e-3 A m^2 came from the manufacturer's measured table, not reproduced here.)"""
    table = cal.read_force_table(cal.SAMPLE_TABLE)
    assert np.all(table.force < 6 * mu_0 / (4 * math.pi) * M_VOLUME**2 / table.distance**4)
    for weighting in cal.WEIGHTINGS:
        fit = cal.fit_force_table(table, min_distance="3.2 mm", weighting=weighting)
        closest = math.sqrt(fit.force[0] * fit.distance[0] ** 4 / (6 * mu_0 / (4 * math.pi)))
        assert closest < fit.interval[0] < fit.moment < fit.interval[1] < M_VOLUME
        assert fit.n_points == int(np.sum(table.distance >= 3.2e-3 * (1 - 1e-12)))


@pytest.mark.slow
def test_drag_coefficient_recovered_from_a_noisy_model_amplitude():
    design = magswim.load_design(EXAMPLE)
    true_cd = 0.5
    res = magswim.simulate(design.with_changes({"fluid.drag_coefficient": true_cd}), frequency=4.0)
    assert res.ok
    measured = res.scalars["amplitude_m"] * 1.015  # a 1.5% measurement error
    r = cal.calibrate_drag(design, "4 Hz", measured, bracket=(0.15, 0.9), amplitude_uncertainty=0.02 * measured)
    assert r.interval[0] < true_cd < r.interval[1]
    assert r.sensitivity < 0  # more drag, smaller amplitude
    assert r.model_amplitude == pytest.approx(measured, rel=2e-3)
    assert r.solves <= 16


def test_rotor_and_pair_force_agree_at_rest_to_the_far_magnets_share():
    """At phi = 0 the facing rotor magnet dominates F_m; the others change it by a few per cent."""
    design = magswim.load_design(EXAMPLE)
    rotor = cal.stiffness_check(design, "5 mm", model="rotor")
    pair = cal.stiffness_check(design, "5 mm", model="pair")
    assert rotor.force_at_rest == pytest.approx(pair.force_at_rest, rel=0.05)
    assert rotor.force_at_rest != pair.force_at_rest
