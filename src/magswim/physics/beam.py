"""Beam reduction of the flap (Sec. III-A1, eqs. 1, 5, 6).

Coordinates: ``z`` is the absolute position of the flap-magnet centre, measured
from the rotor axis along e_z; the rest position (and wall) is ``z0``. The beam
deflection at the magnet abscissa is ``d = z - z0``. All SI.
"""

from __future__ import annotations

from ._jit import kernel
from .parameters import BETA1, beam_time, equivalent_mass, second_moment, stiffness  # noqa: F401 (the design-time formulas)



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


@kernel
def elastic_force(z, z0, kb):
    """Eq. (5): F_e = k_b (z - z0) [N]; it enters m z'' with a minus sign."""
    return kb * (z - z0)
