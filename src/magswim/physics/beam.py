"""Beam reduction of the flap (Sec. III-A1, eqs. 1, 5, 6).

Coordinates: ``z`` is the absolute position of the flap-magnet centre, measured
from the rotor axis along e_z; the rest position (and wall) is ``z0``. The beam
deflection at the magnet abscissa is ``d = z - z0``. All SI.
"""

from __future__ import annotations

from ._jit import kernel

#: clamped-free beam, first root of 1 + cos(b) cosh(b) = 0
BETA1 = 1.8751040687119611


@kernel
def shape_function(xi):
    """Eq. (1): zeta/d = (3 - xi) xi^2 / 2 for 0 <= xi = x/lambda <= 1 (dimensionless)."""
    return 0.5 * (3.0 - xi) * xi * xi


@kernel
def deflection_at(x, d, lam):
    """Displacement zeta(x) [m] of the midline for a deflection d [m] at x = lambda [m].

    Cubic (eq. 1) for x <= lambda, straight with the slope at lambda beyond it.
    """
    if x <= lam:
        xi = x / lam
        return d * 0.5 * (3.0 - xi) * xi * xi
    return d + 1.5 * d / lam * (x - lam)


@kernel
def tip_displacement(d, lam, length):
    """Tip displacement zeta_T [m] of a flap of active length ``length`` [m]."""
    return d * (1.0 + 1.5 * (length - lam) / lam)


@kernel
def tip_slope(d, lam):
    """tan(theta_T) = d zeta/dx at the tip (equal to the slope at lambda) [-]."""
    return 1.5 * d / lam


def second_moment(width, thickness):
    """I = w t_h^3 / 12 [m^4]."""
    return width * thickness**3 / 12.0


def stiffness(youngs_modulus, second_moment_, lam):
    """Eq. (6): k_b = 3 E I / lambda^3 [N/m]."""
    return 3.0 * youngs_modulus * second_moment_ / lam**3


def equivalent_mass(magnet_mass, beam_mass):
    """m-bar = m_m + 33/140 m_b [kg] (Rayleigh's energy argument for the cubic shape)."""
    return magnet_mass + 33.0 / 140.0 * beam_mass


@kernel
def elastic_force(z, z0, kb):
    """Eq. (5): F_e = k_b (z - z0) [N]; it enters m z'' with a minus sign."""
    return kb * (z - z0)


def beam_time(length, youngs_modulus, density):
    """tau_p = l / sqrt(E/rho) [s]."""
    return length / (youngs_modulus / density) ** 0.5
