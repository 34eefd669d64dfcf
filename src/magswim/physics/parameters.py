"""The lumped parameters of the model that follow from a design's geometry and materials
(eqs. 5-7, 9 and Sec. III-A1): plain Python, no compiled code, so that the design layer can
derive them without loading numba. The force kernels that use them live in the effect modules
(``beam``, ``fluid``, ``thrust``), which re-export these. SI units.
"""

from __future__ import annotations

import math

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


#: the Reynolds estimate below which the quadratic drag of eq. (7) is no longer the paper's regime
#: (Sec. III-A4 argues for it from Re ~ 2e3, "high enough not to justify a linear damping model")
RE_QUADRATIC = 100.0


def quadratic_drag_holds(reynolds) -> bool:
    """Whether eq. (7)'s quadratic drag is in its regime at this Reynolds estimate (False for NaN)."""
    return reynolds >= RE_QUADRATIC


def reynolds_estimate(l_ref, s_ref, t_ref, nu):
    """Re = l_ref s_ref / (nu t_ref) (paper: l_ref = 1e-2 m, s_ref = 5e-3 m, t_ref = tau_m/2)."""
    return l_ref * s_ref / (nu * t_ref)


def virtual_mass(fluid_density, width, virtual_thickness):
    """m_v = rho_f w t_v [kg/m]."""
    return fluid_density * width * virtual_thickness


# ---------------------------------------------------------------- the flap clamped at both ends
#: clamped-clamped beam, first root of cos(b) cosh(b) = 1
BETA1_CLAMPED_CLAMPED = 4.730040744862704

#: Rayleigh's equivalent-mass fraction of the beam, (1/l) int_0^l (zeta/d)^2 dx of the static shape
#: under the point load: 33/140 for the cantilever's cubic (eq. 1); 13/35 for the clamped-clamped
#: beam loaded at mid-span (half-span shape zeta/d = 3 xi^2 - 2 xi^3, xi = x/(l/2)):
#: 9/5 - 2 + 4/7 = 13/35; :func:`rayleigh_clamped_clamped` for any load position
RAYLEIGH_CLAMPED_FREE = 33.0 / 140.0
RAYLEIGH_CLAMPED_CLAMPED = 13.0 / 35.0

#: what the thrust outputs mean for each support (empty: eq. 9 applies)
THRUST_NOTES = {
    "clamped-free": "",
    "clamped-clamped": ("flap.support = 'clamped-clamped': thrust_* = 0, since a flap clamped at both ends has no "
                        "free trailing edge and eq. (9)'s elongated-body thrust does not apply"),
}


def stiffness_clamped_clamped(youngs_modulus, second_moment_, lam, length):
    """k = 3 E I l^3 / (a^3 b^3) [N/m], a = lambda, b = l - lambda: a beam of span l clamped at both
    ends under a point load at x = lambda (192 E I / l^3 at mid-span)."""
    b = length - lam
    return 3.0 * youngs_modulus * second_moment_ * length**3 / (lam**3 * b**3)


def rayleigh_clamped_clamped(lam, length):
    """(1/l) int_0^l (zeta/d)^2 dx [-] for the clamped-clamped static shape under a point load at
    x = lambda = a (b = l - a): zeta/d = x^2 (3 a l - (3a + b) x) / (2 a^3 b) for x <= a, and the
    same with a and b exchanged, measured from the other clamp, beyond. 13/35 at mid-span."""
    def part(a, b):  # int_0^a [x^2 (A - B x)]^2 dx / (2 a^3 b)^2
        aa, bb = 3.0 * a * length, 3.0 * a + b
        return (aa * aa * a**5 / 5 - aa * bb * a**6 / 3 + bb * bb * a**7 / 7) / (2 * a**3 * b) ** 2

    b = length - lam
    return (part(lam, b) + part(b, lam)) / length


# ---------------------------------------------------------------- added mass of the flap
#: Potential-flow added mass of a thin rectangular plate, sides a <= b, moving normal to itself:
#: m_a = C_A rho_f (pi/4) a^2 b, C_A against b/a (C_A -> 1, the 2-D strip value rho_f pi a^2/4 per
#: unit length, as b/a -> infinity). Values from Brennen, "A review of added mass and fluid inertial
#: forces", NCEL CR 82.010 (1982), table for rectangular plates (after Patton 1965; the same values
#: as DNV-RP-H103 (2011), App. A, Table A-2, "flat plates, rectangular")
PLATE_ASPECT = (1.0, 1.25, 1.5, 1.59, 2.0, 2.5, 3.0, 4.0, 5.0, 6.25, 8.0, 10.0, math.inf)
PLATE_CA = (0.579, 0.642, 0.690, 0.704, 0.757, 0.801, 0.830, 0.872, 0.897, 0.917, 0.934, 0.947, 1.000)


def plate_added_mass_coefficient(length, width):
    """The added mass of the l x w flap as a multiple of the strip value rho_f pi w^2/4 per unit
    length (times l): C_A(b/a) (pi/4) a^2 b / ((pi/4) w^2 l), a = min(l, w), b = max(l, w), with C_A
    interpolated linearly in a/b between the tabulated plates (:data:`PLATE_CA`) [-]."""
    a, b = min(length, width), max(length, width)
    x = a / b
    xs = [1.0 / r for r in PLATE_ASPECT]  # decreasing from 1 to 0
    ca = PLATE_CA[-1]
    for i in range(len(xs) - 1):
        if xs[i + 1] <= x <= xs[i]:
            t = (x - xs[i + 1]) / (xs[i] - xs[i + 1])
            ca = PLATE_CA[i + 1] + t * (PLATE_CA[i] - PLATE_CA[i + 1])
            break
    return ca * a * a * b / (width * width * length)


def added_mass(coefficient, fluid_density, width, length, rayleigh):
    """Added mass of water in the lumped model [kg]: ``coefficient`` x the strip value rho_f pi
    w^2/4 per unit length, spread along the flap and weighted like the beam's mass (``rayleigh``)."""
    return coefficient * fluid_density * math.pi * width**2 / 4 * length * rayleigh
