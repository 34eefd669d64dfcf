"""Hypothesis strategies for designs (one place, as in PyBaMM)."""

from hypothesis import strategies as st

import magswim


def _between(lo, hi):
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


@st.composite
def valid_designs(draw):
    """Random valid designs around the prototype (SI values)."""
    length = draw(_between(0.012, 0.03))
    mag_len = draw(_between(0.002, 0.004))
    thickness = draw(_between(0.001, 0.002))
    changes = {
        "flap.length": length,
        "flap.width": draw(_between(0.005, 0.015)),
        "flap.thickness": draw(_between(0.001, 0.002)),
        "flap.youngs_modulus": draw(_between(1e6, 3e6)),
        "flap.magnet_position": length - mag_len / 2,
        "magnets.length": mag_len,
        "magnets.width": mag_len,
        "magnets.thickness": thickness,
        "magnets.dipole_moment": draw(_between(5e-3, 1.2e-2)),
        "rotor.closest_distance": draw(_between(max(thickness, 0.0025), 0.0045)),
        "rotor.n_magnets": draw(st.sampled_from([2, 3, 4])),
        "drive.frequency": draw(_between(2.0, 6.0)),
        "fluid.drag_coefficient": draw(_between(0.1, 1.0)),
    }
    return magswim.Design().with_changes(changes)
