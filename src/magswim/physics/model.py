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

import math

import numpy as np
from scipy.optimize import brentq

from ._jit import kernel
from .beam import elastic_force, tip_displacement, tip_slope
from .contact import contact_force, contact_indicator
from .fluid import fluid_force
from .magnets import rotor_sum
from .power import absorbed_power
from .thrust import LIGHTHILL, PRINTED, thrust_integrand

N_STATE = 9
# parameter indices
P_Z0, P_KB, P_MBAR, P_CF, P_CC, P_BAND, P_OMEGA, P_PHI0, P_NM, P_RM, P_MROT, P_MFLAP, P_S0, P_LAM, P_LEN, P_MV, P_TSIGN, P_PENTOL = range(18)
N_SCALAR = 18  # rotor-magnet signs follow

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
    p[N_SCALAR:] = d.rotor_signs
    return p


@kernel
def magnetic(z, t, p):
    """(F_m, T_paper, T_complete, U) at position z [m] and time t [s]."""
    return rotor_sum(z, p[P_PHI0] + p[P_OMEGA] * t, int(p[P_NM]), p[P_RM], p[P_MROT], p[P_MFLAP], p[P_S0], p, N_SCALAR)


@kernel
def rhs(t, y, p, contact, h, out):
    """Right-hand side of eq. (2) and of the running integrals, in mode (contact, h)."""
    z = y[0]
    zd = y[1]
    fm, tp, tc, _u = magnetic(z, t, p)
    fe = elastic_force(z, p[P_Z0], p[P_KB])
    ff = fluid_force(zd, p[P_CF])
    fc = -contact * p[P_CC] * zd
    omega = p[P_OMEGA]
    lam = p[P_LAM]
    d = z - p[P_Z0]
    tipv = tip_displacement(zd, lam, p[P_LEN])
    slope = tip_slope(d, lam)
    out[0] = zd
    out[1] = (fm - fe + ff + fc) / p[P_MBAR]
    out[2] = fm * zd
    out[3] = -ff * zd
    out[4] = -fc * zd
    out[5] = thrust_integrand(tipv, slope, p[P_TSIGN])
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


@kernel
def initial_mode(t, y, p):
    """(contact, h) consistent with the state at time t."""
    z = y[0]
    zd = y[1]
    c = 1 if (zd < 0.0 and abs(z - p[P_Z0]) < p[P_BAND]) else 0
    fm, tp, tc, u = magnetic(z, t, p)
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
    tipv = tip_displacement(zd, lam, p[P_LEN])
    slope = tip_slope(d, lam)
    out[0] = fm
    out[1] = elastic_force(z, z0, p[P_KB])
    out[2] = fluid_force(zd, p[P_CF])
    out[3] = contact_force(z, zd, z0, p[P_BAND], p[P_CC])
    out[4] = tp
    out[5] = tc
    out[6] = u
    out[7] = d
    out[8] = tip_displacement(d, lam, p[P_LEN])
    out[9] = tipv
    out[10] = slope
    out[11] = thrust_integrand(tipv, slope, p[P_TSIGN])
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


@kernel
def frozen_torque_series(phi, p):
    """(F_m, T_paper, T_complete) with the flap frozen at z0, for rotor angles phi [rad]."""
    n = phi.shape[0]
    res = np.empty((n, 3))
    nm = int(p[P_NM])
    for i in range(n):
        fm, tp, tc, u = rotor_sum(p[P_Z0], phi[i], nm, p[P_RM], p[P_MROT], p[P_MFLAP], p[P_S0], p, N_SCALAR)
        res[i, 0] = fm
        res[i, 1] = tp
        res[i, 2] = tc
    return res


_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
_FROZEN_GRID = 128  # sign-scan points per sector
_FROZEN_PANELS = 4  # Gauss-Legendre panels per interval of one sign


@kernel
def _frozen_tp(phi, p):
    return rotor_sum(p[P_Z0], phi, int(p[P_NM]), p[P_RM], p[P_MROT], p[P_MFLAP], p[P_S0], p, N_SCALAR)[1]


@kernel
def _frozen_root(a, b, fa, fb, p):
    """Root of the frozen torque in [a, b] (fa, fb of opposite signs): Illinois false position."""
    side = 0
    for _ in range(100):
        c = (a * fb - b * fa) / (fb - fa)
        fc = _frozen_tp(c, p)
        if fc == 0.0 or abs(b - a) < 1e-15 * (1.0 + abs(c)):
            return c
        if fc * fb > 0.0:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return 0.5 * (a + b)


@kernel
def frozen_summary(p):
    """Flap frozen at z0 (Fig. 7), over one revolution: (absorbed energy per revolution [J],
    peak resisting torque [N m], peak absorbed power [W]).

    E = int max(-T_paper(phi), 0) dphi (d phi = omega dt). The torque is smooth between its
    zeros, which are bracketed on a grid and refined; each stretch where T < 0 is integrated
    with composite 16-point Gauss-Legendre, and the peak is refined by golden-section search.
    With equal rotor-magnet signs the torque repeats every 2 pi / N_m, and one sector is done."""
    nm = int(p[P_NM])
    same = True
    for k in range(1, nm):
        if p[N_SCALAR + k] != p[N_SCALAR]:
            same = False
    reps = nm if same else 1
    width = 2.0 * math.pi / reps
    ng = _FROZEN_GRID
    h = width / ng
    # sign scan, roots, and the grid minimum of T
    bounds = np.empty(ng + 2)
    nb = 0
    bounds[nb] = 0.0
    nb += 1
    f_prev = _frozen_tp(0.0, p)
    imin = 0
    fmin = f_prev
    for i in range(1, ng + 1):
        x = i * h
        f = _frozen_tp(x, p)
        if f < fmin:
            fmin, imin = f, i
        if (f_prev < 0.0) != (f < 0.0) and f != 0.0 and f_prev != 0.0:
            bounds[nb] = _frozen_root(x - h, x, f_prev, f, p)
            nb += 1
        f_prev = f
    bounds[nb] = width
    nb += 1
    energy = 0.0
    for j in range(nb - 1):
        a = bounds[j]
        b = bounds[j + 1]
        if b <= a:
            continue
        if _frozen_tp(0.5 * (a + b), p) >= 0.0:
            continue
        hp = (b - a) / _FROZEN_PANELS
        for q in range(_FROZEN_PANELS):
            a0 = a + q * hp
            for g in range(_GL_X.shape[0]):
                x = a0 + 0.5 * hp * (_GL_X[g] + 1.0)
                energy += 0.5 * hp * _GL_W[g] * max(-_frozen_tp(x, p), 0.0)
    # golden-section refinement of the minimum of T around the grid minimum
    lo = (imin - 1) * h
    hi = (imin + 1) * h
    gr = 0.6180339887498949
    x1 = hi - gr * (hi - lo)
    x2 = lo + gr * (hi - lo)
    f1 = _frozen_tp(x1, p)
    f2 = _frozen_tp(x2, p)
    for _ in range(80):
        if hi - lo < 1e-13:
            break
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - gr * (hi - lo)
            f1 = _frozen_tp(x1, p)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + gr * (hi - lo)
            f2 = _frozen_tp(x2, p)
    tmin = min(fmin, f1, f2)
    peak = max(0.0, -tmin)
    return energy * reps, peak, peak * p[P_OMEGA]


@kernel
def frozen_robot_energy(p, n_flaps, e_flap):
    """Absorbed energy per revolution [J] of the robot with every flap frozen at z0: flap j sits at
    angle 2 pi j / n_flaps, so it sees the rotor turned back by that angle; the Heaviside of
    eq. (12) acts on the summed torque. Exact (n_flaps e_flap) when the flaps' torques are in phase
    (equal rotor signs and n_flaps dividing N_m); otherwise a midpoint rule on 7200 N_m points."""
    nm = int(p[P_NM])
    same = True
    for k in range(1, nm):
        if p[N_SCALAR + k] != p[N_SCALAR]:
            same = False
    if same and nm % n_flaps == 0:
        return n_flaps * e_flap
    n = 7200 * nm
    h = 2.0 * math.pi / n
    e = 0.0
    for i in range(n):
        phi = (i + 0.5) * h
        tot = 0.0
        for j in range(n_flaps):
            tot += _frozen_tp(phi - 2.0 * math.pi * j / n_flaps, p)
        if tot < 0.0:
            e -= tot
    return e * h


def auto_initial_phase(p: np.ndarray) -> float:
    """Rotor angle phi_0 (of magnet 0) at which F_m(z0) turns from attraction to repulsion
    as that magnet approaches the flap; -pi/N_m (mid-way) when F_m(z0) never changes sign."""
    nm = int(p[P_NM])
    half = math.pi / nm
    alphas = np.linspace(half, 0.0, 401)  # angle still to go before facing (sign scan; brentq refines)
    f = frozen_torque_series(-alphas, p)[:, 0]
    # last change from attraction (F<0) to repulsion (F>0) before facing
    idx = np.nonzero((f[:-1] < 0.0) & (f[1:] >= 0.0))[0]
    if idx.size == 0:
        return -half
    i = idx[-1]
    g = lambda a: frozen_torque_series(np.array([-a]), p)[0, 0]
    a = brentq(g, alphas[i + 1], alphas[i], xtol=1e-15, rtol=1e-14)
    return -a
