"""Fluid force on the flap, eq. (7), and the paper's Reynolds estimate (Sec. III-A4). SI."""

from __future__ import annotations

from ._jit import kernel


@kernel
def fluid_force(zdot, coefficient):
    """Eq. (7): F_f = -C_d rho_f l w |z'| z' [N]; ``coefficient`` = C_d rho_f l w [kg/m]."""
    return -coefficient * abs(zdot) * zdot


def fluid_coefficient(drag_coefficient, density, length, width):
    """C_d rho_f l w [kg/m]."""
    return drag_coefficient * density * length * width


def reynolds_estimate(l_ref, s_ref, t_ref, nu):
    """Re = l_ref s_ref / (nu t_ref) (paper: l_ref = 1e-2 m, s_ref = 5e-3 m, t_ref = tau_m/2)."""
    return l_ref * s_ref / (nu * t_ref)
