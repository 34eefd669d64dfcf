"""Plug-in effects: which law each force of eq. (2) follows, chosen in the design file.

Each effect has a registry below (option name -> what it is and where its kernel lives). The
option's code is its position in the registry; :func:`magswim.physics.model.pack_parameters`
packs the codes, and the dispatch kernels of :mod:`magswim.physics.model` (``magnetic_at``,
``fluid``, ``contact``) call the option's kernel. The engines and the pipeline see only those
dispatch kernels, so a new law is its module, its entry here, a design option, and one branch
in the dispatch kernel; nothing in ``engine/`` or ``analysis/`` changes.

This module imports nothing compiled (the design layer reads it to validate its options).
"""

from __future__ import annotations

#: design field -> {option: (what it is, kernel)}; the first option is the paper's and the default
EFFECTS = {
    "magnets.model": {
        "dipole": ("point dipoles with the fitted moment m~, eqs. (3), (4), (10) and the dipole couples",
                   "magswim.physics.magnets.rotor_sum"),
    },
    "fluid.model": {
        "quadratic": ("quadratic drag F_f = -C_d rho_f l w |z'| z', eq. (7)", "magswim.physics.fluid.fluid_force"),
    },
    "contact.law": {
        "damper": ("one-sided damper F_c = -chi C_c z' in the band |z - z0| < delta_c, eq. (8)",
                   "magswim.physics.contact.contact_force"),
    },
}


def options(field: str) -> tuple[str, ...]:
    """The option names of ``field`` (e.g. "magnets.model"), the default first."""
    return tuple(EFFECTS[field])


def code(field: str, option: str) -> int:
    """The packed code of ``option`` for ``field``."""
    return options(field).index(option)
