"""Beam reduction and time scales against beam theory and the paper's stated numbers."""

import numpy as np
import pytest
from scipy.integrate import quad

from magswim.physics import beam, model


def test_tau_p_and_tau_m_match_the_paper(prototype):
    d = prototype.derived
    assert d.tau_p == pytest.approx(4.84e-4, rel=5e-3)  # paper: 4.84e-4 s
    assert d.tau_m == pytest.approx(6.25e-2, rel=1e-12)  # paper: 6.25e-2 s at 4 magnets, 4 Hz


def test_equivalent_mass_fraction_is_the_shape_function_energy():
    # kinetic energy of the cubic shape: int_0^1 (zeta/z)^2 dxi = 33/140
    val, _ = quad(lambda xi: beam.shape_function(xi) ** 2, 0.0, 1.0)
    assert val == pytest.approx(33 / 140, rel=1e-12)


def test_stiffness_is_the_shear_of_the_shape_function(prototype):
    """EI zeta''' (the shear force) of the cubic, with zeta(lambda) = d, equals k_b d; the moment vanishes at lambda."""
    d = prototype.derived
    E = prototype.flap.youngs_modulus
    lam = d.magnet_position
    dz = 1e-3
    # zeta(x) = d (3 - x/lam)(x/lam)^2 / 2 has zeta''' = -3 d / lam^3 and zeta''(lam) = 0
    x = np.linspace(0, lam, 7)
    coeffs = np.polyfit(x, [beam.deflection_at(xi, dz, lam) for xi in x], 3)
    third = 6 * coeffs[0]
    second_at_lam = 6 * coeffs[0] * lam + 2 * coeffs[1]
    assert abs(E * d.second_moment * third) == pytest.approx(d.stiffness * dz, rel=1e-9)
    assert abs(second_at_lam) < 1e-9 * abs(third * lam)
    assert beam.deflection_at(0.0, dz, lam) == 0.0


def test_tip_continues_with_the_slope_at_lambda(prototype):
    d = prototype.derived
    lam, length, dz = d.magnet_position, prototype.flap.length, 2e-3
    h = 1e-7
    slope_left = (beam.deflection_at(lam, dz, lam) - beam.deflection_at(lam - h, dz, lam)) / h
    assert beam.tip_slope(dz, lam) == pytest.approx(slope_left, rel=1e-5)
    assert beam.tip_displacement(dz, lam, length) == pytest.approx(dz + slope_left * (length - lam), rel=1e-5)


def test_static_load_gives_force_over_stiffness(prototype):
    """With the rotor held still in front of the flap, the flap settles where z - z0 = F_m(z)/k_b."""
    from scipy.integrate import solve_ivp

    design = prototype.with_changes({"fluid.drag_coefficient": 20.0})
    p = model.pack_parameters(design, 0.0, 0.05)
    p[model.P_OMEGA] = 0.0  # rotor frozen at phi = 0.05 rad: a magnet (nearly) faces the flap
    out = np.empty(model.N_STATE)

    def f(t, y):
        model.rhs(t, y, p, 0, 0, out)
        return out.copy()

    y0 = np.zeros(model.N_STATE)
    y0[0] = p[model.P_Z0]
    sol = solve_ivp(f, (0.0, 15.0), y0, method="RK45", rtol=1e-10, atol=1e-14)
    z, zd = sol.y[0, -1], sol.y[1, -1]
    # quadratic damping leaves a small oscillation (amplitude |z'|/omega_n ~ 1e-7 m) about the equilibrium
    assert abs(zd) < 1e-4
    fm = model.magnetic(z, 0.0, p)[0]
    assert z - p[model.P_Z0] == pytest.approx(fm / p[model.P_KB], rel=1e-4)
    assert z - p[model.P_Z0] > 1e-3  # a real deflection, several mm
