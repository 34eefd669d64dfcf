"""The lumped flap model, eq. (2), assembled from the effect modules.

    m-bar z'' = F_m(z, phi) - F_e(z) + F_f(z') + F_c(z, z'),   phi = phi_0 + omega t

The state carries, besides (z, z'), running integrals used for exact period
averages (each integrand is continuous inside an integration segment because the
switches of the model are discrete *modes*, changed only at located events):

    y[0] z [m]              y[1] z' [m/s]
    y[2] W_mag  = int F_m z' dt            magnetic work on the flap [J]
    y[3] W_fluid = int -F_f z' dt          fluid dissipation [J]
    y[4] W_cont = int -F_c z' dt           contact dissipation [J]
    y[5] I_thr  = int (eq. 9 bracket) dt   [m^2/s]
    y[6] E_abs  = int h (-T_paper omega) dt, h = H(-T_paper)  absorbed energy [J]
    y[7] W_mot  = int -T_complete omega dt  net motor work, complete torque [J]
    y[8] W_motp = int -T_paper omega dt     net motor work, paper's torque [J]

Modes: ``contact`` (chi of eq. 8, frozen within a segment) and ``h`` (the
Heaviside of eq. 12). Parameters are packed in one float64 array (see ``P_*``).
"""

from __future__ import annotations


import numpy as np
from . import effects
from ._jit import inline_kernel, kernel
from .beam import CLAMPED_CLAMPED, elastic_force, support_tip_displacement, support_tip_slope
from .contact import contact_indicator
from .cuboid import cuboid_sum
from .fluid import fluid_force
from .magnets import rotor_sum
from .power import absorbed_power
from .thrust import LIGHTHILL, PRINTED, thrust_integrand

N_STATE = 9
# parameter indices
(P_Z0, P_KB, P_MBAR, P_CF, P_CC, P_BAND, P_OMEGA, P_PHI0, P_NM, P_RM, P_MROT, P_MFLAP, P_S0, P_LAM, P_LEN, P_MV,
 P_TSIGN, P_PENTOL, P_MAGNETS, P_FLUID, P_CONTACT, P_SUPPORT, P_MTAB) = range(23)
# P_SUPPORT: the flap's support code (0 = the paper's clamped-free beam); P_MTAB: where a tabulated
# magnet model's table starts in p (0 = none; tables are appended after the rotor-magnet signs)
N_SCALAR = 23  # rotor-magnet signs follow

# the codes of the plug-in effects (physics/effects.py: the position in each registry)
MAGNETS_DIPOLE = effects.code("magnets.model", "dipole")
MAGNETS_CUBOID = effects.code("magnets.model", "cuboid")
FLUID_QUADRATIC = effects.code("fluid.model", "quadratic")
CONTACT_DAMPER = effects.code("contact.law", "damper")

# event kinds (the same codes in every engine)
EV_ENTER_TOP = 0  # z crosses z0 + band downward: contact on
EV_ENTER_ZD = 1  # z' turns negative inside the band: contact on
EV_EXIT_ZD = 2  # z' turns positive: contact off (a minimum of z)
EV_EXIT_BOTTOM = 3  # z crosses z0 - band downward: contact off (fell through the band)
EV_TORQUE = 4  # T_paper changes sign: h flips
EV_ZMIN = 5  # local minimum of z outside contact (record only)
EV_ZMAX = 6  # local maximum of z (record only)
EV_PENETRATION = 7  # z crosses z0 - tolerance downward (stop, used by the C_c search)


def pack_parameters(design, contact_damping: float, phase0: float) -> np.ndarray:
    """Flatten a design into the parameter array the kernels read (SI)."""
    d = design.derived
    p = np.zeros(N_SCALAR + design.rotor.n_magnets)
    p[P_Z0] = d.rest_position
    p[P_KB] = d.stiffness
    p[P_MBAR] = d.equivalent_mass
    p[P_CF] = d.fluid_coefficient
    p[P_CC] = contact_damping
    p[P_BAND] = d.contact_band
    p[P_OMEGA] = d.omega
    p[P_PHI0] = phase0
    p[P_NM] = design.rotor.n_magnets
    p[P_RM] = d.magnet_radius
    p[P_MROT] = design.magnets.dipole_moment
    p[P_MFLAP] = d.flap_dipole_moment
    p[P_S0] = d.flap_sign
    p[P_LAM] = d.magnet_position
    p[P_LEN] = design.flap.length
    p[P_MV] = d.virtual_mass
    p[P_TSIGN] = PRINTED if design.thrust.sign == "printed" else LIGHTHILL
    p[P_PENTOL] = d.penetration_tolerance
    p[P_MAGNETS] = effects.code("magnets.model", design.magnets.model)
    p[P_FLUID] = effects.code("fluid.model", design.fluid.model)
    p[P_CONTACT] = effects.code("contact.law", design.contact.law)
    p[P_SUPPORT] = effects.code("flap.support", design.flap.support)
    p[N_SCALAR:] = d.rotor_signs
    if design.magnets.model == "cuboid":  # the finite magnets' table (physics/magnet_tables.py)
        from .magnet_tables import packed_table

        p[P_MTAB] = p.shape[0]
        p = np.concatenate([p, packed_table(design)])
    return p


# ---------------------------------------------------------------- the plug-in effects' dispatch
@inline_kernel
def magnetic_at(z, phi, p):
    """(F_m, T_paper, T_complete, U) at flap-magnet position z [m] and rotor angle phi [rad], by
    the law ``magnets.model`` (physics/effects.py)."""
    # one branch per registered magnet model; the dipole model is the paper's (and the fallback)
    if p[P_MAGNETS] == MAGNETS_CUBOID:
        return cuboid_sum(z, phi, int(p[P_NM]), p[P_RM], p[P_S0], p, N_SCALAR, int(p[P_MTAB]))
    return rotor_sum(z, phi, int(p[P_NM]), p[P_RM], p[P_MROT], p[P_MFLAP], p[P_S0], p, N_SCALAR)


@inline_kernel
def magnetic(z, t, p):
    """(F_m, T_paper, T_complete, U) at position z [m] and time t [s]."""
    return magnetic_at(z, p[P_PHI0] + p[P_OMEGA] * t, p)


@inline_kernel
def fluid(zd, p):
    """F_f [N] at velocity z' [m/s], by the law ``fluid.model``."""
    # one branch per registered fluid model; 'quadratic' is eq. (7)
    return fluid_force(zd, p[P_CF])


@inline_kernel
def contact_force_in_mode(z, zd, contact_mode, p):
    """F_c [N] in contact mode ``contact_mode`` (chi of eq. 8, held in a segment), by the law
    ``contact.law``."""
    # one branch per registered contact law; 'damper' is eq. (8)
    return -contact_mode * p[P_CC] * zd


@inline_kernel
def thrust_bracket(tip_velocity, slope, p):
    """The bracket of eq. (9) [m^2/s^2] by the support (``flap.support``): Lighthill's elongated-body
    thrust of the free trailing edge; 0 for a flap clamped at both ends, which has none."""
    if p[P_SUPPORT] == CLAMPED_CLAMPED:
        return 0.0
    return thrust_integrand(tip_velocity, slope, p[P_TSIGN])


@kernel
def rhs(t, y, p, contact, h, out):
    """Right-hand side of eq. (2) and of the running integrals, in mode (contact, h)."""
    z = y[0]
    zd = y[1]
    fm, tp, tc, _u = magnetic(z, t, p)
    fe = elastic_force(z, p[P_Z0], p[P_KB])
    ff = fluid(zd, p)
    fc = contact_force_in_mode(z, zd, contact, p)
    omega = p[P_OMEGA]
    lam = p[P_LAM]
    d = z - p[P_Z0]
    tipv = support_tip_displacement(zd, lam, p[P_LEN], p[P_SUPPORT])
    slope = support_tip_slope(d, lam, p[P_SUPPORT])
    out[0] = zd
    out[1] = (fm - fe + ff + fc) / p[P_MBAR]
    out[2] = fm * zd
    out[3] = -ff * zd
    out[4] = -fc * zd
    out[5] = thrust_bracket(tipv, slope, p)
    out[6] = -h * tp * omega
    out[7] = -tc * omega
    out[8] = -tp * omega


@kernel
def event_value(kind, t, y, p):
    """The function whose root is the event ``kind`` (see EV_*)."""
    z = y[0]
    zd = y[1]
    z0 = p[P_Z0]
    band = p[P_BAND]
    if kind == EV_ENTER_TOP:
        return z - (z0 + band)
    if kind == EV_ENTER_ZD:
        return zd if abs(z - z0) < band else 1.0
    if kind == EV_EXIT_ZD or kind == EV_ZMIN or kind == EV_ZMAX:
        return zd
    if kind == EV_EXIT_BOTTOM:
        return z - (z0 - band)
    if kind == EV_TORQUE:
        fm, tp, tc, u = magnetic(z, t, p)
        return tp
    if kind == EV_PENETRATION:
        return z - (z0 - p[P_PENTOL])
    return 1.0


@kernel
def watched_events(contact, h, stop_on_penetration, kinds, dirs, terms):
    """Fill ``kinds``/``dirs``/``terms`` (int arrays of length >= 6) with the events watched
    in mode (contact, h); returns how many. The one definition of the mode logic: the
    reference engine (through :func:`active_events`) and the compiled engine both use it."""
    torque_dir = 1 if h else -1
    n = 0
    if contact:
        kinds[0], dirs[0], terms[0] = EV_EXIT_ZD, 1, 1
        kinds[1], dirs[1], terms[1] = EV_EXIT_BOTTOM, -1, 1
        kinds[2], dirs[2], terms[2] = EV_TORQUE, torque_dir, 1
        n = 3
    else:
        kinds[0], dirs[0], terms[0] = EV_ENTER_TOP, -1, 1
        kinds[1], dirs[1], terms[1] = EV_ENTER_ZD, -1, 1
        kinds[2], dirs[2], terms[2] = EV_TORQUE, torque_dir, 1
        kinds[3], dirs[3], terms[3] = EV_ZMIN, 1, 0
        kinds[4], dirs[4], terms[4] = EV_ZMAX, -1, 0
        n = 5
    if stop_on_penetration:
        kinds[n], dirs[n], terms[n] = EV_PENETRATION, -1, 1
        n += 1
    return n


@kernel
def mode_after(kind, contact, h):
    """(contact, h) after a terminal event of ``kind`` in mode (contact, h)."""
    if kind == EV_ENTER_TOP or kind == EV_ENTER_ZD:
        return 1, h
    if kind == EV_EXIT_ZD or kind == EV_EXIT_BOTTOM:
        return 0, h
    if kind == EV_TORQUE:
        return contact, 1 - h
    return contact, h


def active_events(contact: int, h: int, stop_on_penetration: bool):
    """[(kind, direction, terminal)] watched in mode (contact, h) (see :func:`watched_events`)."""
    kinds = np.zeros(8, np.int64)
    dirs = np.zeros(8, np.int64)
    terms = np.zeros(8, np.int64)
    n = watched_events(int(contact), int(h), bool(stop_on_penetration), kinds, dirs, terms)
    return [(int(kinds[i]), int(dirs[i]), bool(terms[i])) for i in range(n)]


def next_mode(kind: int, contact: int, h: int) -> tuple[int, int]:
    """The mode after a terminal event of ``kind`` (see :func:`mode_after`)."""
    c, hh = mode_after(int(kind), int(contact), int(h))
    return int(c), int(hh)


#: the net force on a flap at rest is read this fraction of a magnet-passing period after the start
#: (initial_mode): long enough for the drive to lift it well above round-off, too short to matter
REST_LOOK_AHEAD = 1e-9


@kernel
def initial_mode(t, y, p):
    """(contact, h) consistent with the state at time t. chi of eq. (8) needs z' < 0; a flap at
    rest (z' = 0) inside the band moves the way its net force points, so one pushed into the wall
    from rest is in contact from the start (its z' turns negative at once: no event could see it
    turn from exactly 0). The force is read :data:`REST_LOOK_AHEAD` of a magnet-passing period
    after t: the automatic initial phase starts on a zero of F_m(z0), where the force at t itself
    is round-off of either sign, and the drive turns it outward (repulsion) just after."""
    z = y[0]
    zd = y[1]
    fm, tp, tc, u = magnetic(z, t, p)
    inward = zd < 0.0
    if zd == 0.0:
        dt = REST_LOOK_AHEAD * 2.0 * np.pi / (p[P_NM] * p[P_OMEGA]) if p[P_OMEGA] > 0.0 else 0.0
        f_next = magnetic(z, t + dt, p)[0]
        inward = f_next - elastic_force(z, p[P_Z0], p[P_KB]) < 0.0
    c = 1 if (inward and abs(z - p[P_Z0]) < p[P_BAND]) else 0
    return c, (1 if tp < 0.0 else 0)


N_OUT = 16
OUT_NAMES = ("F_m", "F_e", "F_f", "F_c", "T_paper", "T_complete", "U", "deflection", "tip_displacement",
             "tip_velocity", "tip_slope", "thrust_integrand", "P_abs", "chi", "phase", "T_frozen")


@kernel
def outputs(t, z, zd, p, out):
    """Instantaneous outputs at (t, z, z'), in the order of OUT_NAMES (SI)."""
    fm, tp, tc, u = magnetic(z, t, p)
    z0 = p[P_Z0]
    lam = p[P_LAM]
    chi = contact_indicator(z, zd, z0, p[P_BAND])
    d = z - z0
    tipv = support_tip_displacement(zd, lam, p[P_LEN], p[P_SUPPORT])
    slope = support_tip_slope(d, lam, p[P_SUPPORT])
    out[0] = fm
    out[1] = elastic_force(z, z0, p[P_KB])
    out[2] = fluid(zd, p)
    out[3] = contact_force_in_mode(z, zd, chi, p)
    out[4] = tp
    out[5] = tc
    out[6] = u
    out[7] = d
    out[8] = support_tip_displacement(d, lam, p[P_LEN], p[P_SUPPORT])
    out[9] = tipv
    out[10] = slope
    out[11] = thrust_bracket(tipv, slope, p)
    out[12] = absorbed_power(tp, p[P_OMEGA])
    out[13] = chi
    out[14] = p[P_PHI0] + p[P_OMEGA] * t
    f2, tf, tc2, u2 = magnetic(z0, t, p)
    out[15] = tf


@kernel
def outputs_series(t, z, zd, p):
    """Outputs for arrays of samples: shape (len(t), N_OUT)."""
    n = t.shape[0]
    res = np.empty((n, N_OUT))
    for i in range(n):
        outputs(t[i], z[i], zd[i], p, res[i])
    return res
