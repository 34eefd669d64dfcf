"""Fluid force on the flap, eq. (7), and the paper's Reynolds estimate (Sec. III-A4). SI."""

from __future__ import annotations

from ._jit import kernel
from .parameters import fluid_coefficient, reynolds_estimate  # noqa: F401 (the design-time formulas)


@kernel
def fluid_force(zdot, coefficient):
    """Eq. (7): F_f = -C_d rho_f l w |z'| z' [N]; ``coefficient`` = C_d rho_f l w [kg/m]."""
    return -coefficient * abs(zdot) * zdot
