"""The lumped parameters of the model that follow from a design's geometry and materials
(eqs. 5-7, 9 and Sec. III-A1): plain Python, no compiled code, so that the design layer can
derive them without loading numba. The force kernels that use them live in the effect modules
(``beam``, ``fluid``, ``thrust``), which re-export these. SI units.
"""

from __future__ import annotations

#: clamped-free beam, first root of 1 + cos(b) cosh(b) = 0
BETA1 = 1.8751040687119611


def second_moment(width, thickness):
    """I = w t_h^3 / 12 [m^4]."""
    return width * thickness**3 / 12.0


def stiffness(youngs_modulus, second_moment_, lam):
    """Eq. (6): k_b = 3 E I / lambda^3 [N/m]."""
    return 3.0 * youngs_modulus * second_moment_ / lam**3


def equivalent_mass(magnet_mass, beam_mass):
    """m-bar = m_m + 33/140 m_b [kg] (Rayleigh's energy argument for the cubic shape)."""
    return magnet_mass + 33.0 / 140.0 * beam_mass


def beam_time(length, youngs_modulus, density):
    """tau_p = l / sqrt(E/rho) [s]."""
    return length / (youngs_modulus / density) ** 0.5


def fluid_coefficient(drag_coefficient, density, length, width):
    """C_d rho_f l w [kg/m]."""
    return drag_coefficient * density * length * width


def reynolds_estimate(l_ref, s_ref, t_ref, nu):
    """Re = l_ref s_ref / (nu t_ref) (paper: l_ref = 1e-2 m, s_ref = 5e-3 m, t_ref = tau_m/2)."""
    return l_ref * s_ref / (nu * t_ref)


def virtual_mass(fluid_density, width, virtual_thickness):
    """m_v = rho_f w t_v [kg/m]."""
    return fluid_density * width * virtual_thickness
