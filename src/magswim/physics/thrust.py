"""Lighthill's elongated-body thrust, eq. (9) (Sec. III-A7). SI.

For the tethered flap the tip moves along e_z with speed zeta_T'; with slope
tan(theta_T), the normal velocity is v_n = zeta_T' cos(theta_T). The mean thrust
(propulsive, along -e_x, reported positive) is

    F = m_v < v_n zeta_T' + sign * 1/2 v_n^2 cos(theta_T) >,

with sign = +1 for eq. (9) as printed and -1 for Lighthill's own result (which
reduces to 1/2 m_v <zeta_T'^2> for small slopes). m_v = rho_f w t_v [kg/m].
"""

from __future__ import annotations

import math

from ._jit import kernel
from .parameters import virtual_mass  # noqa: F401 (the design-time formula)

PRINTED = 1.0
LIGHTHILL = -1.0


@kernel
def thrust_integrand(tip_velocity, tip_slope, sign):
    """The bracket of eq. (9) [m^2/s^2]; multiply its mean by m_v for the thrust [N]."""
    cos_t = 1.0 / math.sqrt(1.0 + tip_slope * tip_slope)
    vn = tip_velocity * cos_t
    return vn * tip_velocity + sign * 0.5 * vn * vn * cos_t
