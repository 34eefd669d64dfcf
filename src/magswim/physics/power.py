"""Absorbed power and energy of the spindle (Sec. III-C3, eq. 12). SI.

Eq. (12) as printed, P = T omega H(-T), is never positive; magswim reports the
absorbed power as the positive number -T omega H(-T) [W] (the motor supplies it,
and cannot recover the power returned when T > 0).
"""

from __future__ import annotations

from ._jit import kernel


@kernel
def absorbed_power(torque, omega):
    """P_abs = max(-T omega, 0) [W] for rotor torque T [N m] and speed omega [rad/s]."""
    p = -torque * omega
    return p if p > 0.0 else 0.0
