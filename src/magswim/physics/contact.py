"""Wall contact, eq. (8): a one-sided damper acting in a band around the rest position.

chi(z, z') = 1 if z' < 0 and |z - z0| < delta_c, else 0;  F_c = -chi C_c z'  [N].
The damper is continuous in z' at z' = 0; it switches on or off when z crosses
z0 + delta_c (inward) or z0 - delta_c (penetration beyond the band).
"""

from __future__ import annotations

from ._jit import kernel


@kernel
def contact_indicator(z, zdot, z0, band):
    """chi of eq. (8) (0.0 or 1.0)."""
    if zdot < 0.0 and abs(z - z0) < band:
        return 1.0
    return 0.0


@kernel
def contact_force(z, zdot, z0, band, damping):
    """F_c = -chi C_c z' [N]."""
    return -contact_indicator(z, zdot, z0, band) * damping * zdot
