"""Dipole magnetics against analytic results and an independent library (magpylib)."""

import math

import numpy as np
import pytest

from magswim.analysis.frozen import frozen_robot_energy, frozen_torque_series
from magswim.physics import magnets as mg
from magswim.physics import model

rng = np.random.default_rng(1)


def _grad(f, x, h=1e-7):
    g = np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        g[i] = (f(x + e) - f(x - e)) / (2 * h)
    return g


@pytest.mark.parametrize("trial", range(10))
def test_force_is_minus_gradient_of_energy(trial):
    mk = rng.normal(size=3) * 1e-2
    m0 = rng.normal(size=3) * 1e-2
    r = rng.normal(size=3)
    r *= rng.uniform(3e-3, 2e-2) / np.linalg.norm(r)
    f = np.array(mg.dipole_force(*r, *mk, *m0))
    energy = lambda x: mg.dipole_energy(*x, *mk, *m0)
    g = _grad(energy, r, h=1e-6 * np.linalg.norm(r))
    np.testing.assert_allclose(f, -g, rtol=1e-6, atol=1e-9 * np.abs(f).max())


@pytest.mark.parametrize("delta", [2e-3, 3.2e-3, 5e-3, 1e-2])
def test_coaxial_facing_magnets_give_eq_11(delta):
    m = 9.11e-3
    # rotor-like dipole pointing +z at the origin, flap dipole at +delta pointing -z: repulsion
    f = mg.dipole_force(0.0, 0.0, delta, 0.0, 0.0, m, 0.0, 0.0, -m)
    assert f[0] == pytest.approx(0.0, abs=1e-15) and f[1] == pytest.approx(0.0, abs=1e-15)
    from scipy.constants import mu_0

    expected = mu_0 / (4 * math.pi) * 6 * m * m / delta**4
    assert f[2] > 0  # pushes the flap magnet away
    assert f[2] == pytest.approx(expected, rel=1e-8)
    assert mg.coaxial_force(m, m, delta) == pytest.approx(expected, rel=1e-8)


def test_field_agrees_with_magpylib_dipole():
    magpy = pytest.importorskip("magpylib")
    m = np.array([1e-3, -2e-3, 9e-3])
    obs = rng.normal(size=(20, 3)) * 1e-2
    src = magpy.misc.Dipole(moment=m)
    b_ref = src.getB(obs)
    b = mg.field_of_dipole(obs, m)
    np.testing.assert_allclose(b, b_ref, rtol=1e-9)


def _p(design):
    return model.pack_parameters(design, 1.0, 0.0)


def test_rotor_torque_complete_is_minus_dU_dphi_and_force_minus_dU_dz(prototype):
    p = _p(prototype)
    nm = int(p[model.P_NM])
    args = (nm, p[model.P_RM], p[model.P_MROT], p[model.P_MFLAP], p[model.P_S0], p[model.N_SCALAR:])
    z = p[model.P_Z0] + 1.3e-3
    for phi in np.linspace(-0.7, 0.7, 9):
        fz, tp, tc, u = mg.rotor_interaction(z, phi, *args)
        h = 1e-6
        dudphi = (mg.rotor_interaction(z, phi + h, *args)[3] - mg.rotor_interaction(z, phi - h, *args)[3]) / (2 * h)
        dudz = (mg.rotor_interaction(z + 1e-9, phi, *args)[3] - mg.rotor_interaction(z - 1e-9, phi, *args)[3]) / 2e-9
        assert tc == pytest.approx(-dudphi, rel=1e-6, abs=1e-12)
        assert fz == pytest.approx(-dudz, rel=1e-5, abs=1e-10)


def test_paper_torque_misses_the_couples(prototype):
    """Eq. (10) alone is not -dU/dphi: the couples on the rotor dipoles matter."""
    p = _p(prototype)
    res = frozen_torque_series(np.array([-0.3]), p)
    assert abs(res[0, 1] - res[0, 2]) > 0.05 * abs(res[0, 2])


def test_frozen_torque_is_odd_and_conservative(prototype):
    p = _p(prototype)
    phi = np.linspace(0.01, math.pi / 4, 50)
    a = frozen_torque_series(phi, p)
    b = frozen_torque_series(-phi, p)
    np.testing.assert_allclose(a[:, 1], -b[:, 1], rtol=1e-10, atol=1e-18)
    full = frozen_torque_series((np.arange(4000) + 0.5) * 2 * math.pi / 4000, p)
    assert abs(full[:, 2].mean()) < 1e-9 * np.abs(full[:, 2]).max()


@pytest.mark.parametrize("s", [0.5, 2.0])
def test_frozen_torque_scales_with_moment_squared(prototype, s):
    from magswim.analysis.outputs import frozen_outputs

    m = prototype.magnets.dipole_moment
    base = frozen_outputs(_p(prototype))
    scaled = frozen_outputs(_p(prototype.with_changes({"magnets.dipole_moment": s * m})))
    assert scaled[4] == pytest.approx(s * s * base[4], rel=1e-12)
    assert scaled[3] == pytest.approx(s * s * base[3], rel=1e-12)


@pytest.mark.parametrize("n_magnets, signs", [(4, (1, 1, 1, 1)), (3, (1, -1, 1)), (5, (1, 1, -1, 1, -1)),
                                              (1, (1,)), (8, (1, -1) * 4), (12, (1,) * 12)])
def test_rotor_interaction_equals_the_general_dipole_sums(n_magnets, signs):
    """The specialised rotor kernel is the general dipole formulas summed over the rotor magnets."""
    r_m, m_r, m_f = 5.0e-3, 9e-3, 8e-3
    sg = np.array(signs, float)
    for z, phi in [(8.2e-3, 0.0), (9.7e-3, 0.4), (1.3e-2, -1.1), (7.5e-3, 2.9)]:
        fz, tp, tc, u = mg.rotor_interaction(z, phi, n_magnets, r_m, m_r, m_f, 1.0, sg)
        P = np.array([0.0, 0.0, z])
        m0 = np.array([0.0, 0.0, -m_f])
        F_tot = np.zeros(3)
        T_p = 0.0
        T_c = 0.0
        U = 0.0
        scale = 0.0  # size of the single terms: sums that cancel by symmetry are compared to it
        for k in range(n_magnets):
            a = phi + 2 * math.pi * k / n_magnets
            Pk = np.array([0.0, -r_m * math.sin(a), r_m * math.cos(a)])
            mk = sg[k] * m_r * Pk / r_m
            F = mg.force_between_dipoles(P - Pk, mk, m0)[0]
            F_tot += F
            tk = -np.cross(Pk, F)[0]
            scale = max(scale, abs(tk))
            B0 = mg.field_of_dipole(Pk - P, m0)[0]
            T_p += tk
            T_c += tk + np.cross(mk, B0)[0]
            U += mg.energy_between_dipoles(P - Pk, mk, m0)[0]
        assert fz == pytest.approx(F_tot[2], rel=1e-12, abs=1e-18)
        assert tp == pytest.approx(T_p, rel=1e-11, abs=1e-13 * scale)
        assert tc == pytest.approx(T_c, rel=1e-11, abs=1e-13 * scale)
        assert u == pytest.approx(U, rel=1e-12, abs=1e-20)
