"""The flap frozen at its rest position z0 (the paper's Fig. 7 and the energy of eq. 12 with
the flap held still), and the initial rotor phase: analyses of the magnetic kernel alone.

Each is compiled (``numba``), so the pipeline calls them inside its compiled solve. SI units.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine._common import N_BRENT, brent_next, brent_start
from ..physics._jit import kernel
from ..physics.model import N_SCALAR, P_NM, P_OMEGA, P_Z0, magnetic_at

@kernel
def frozen_torque_series(phi, p):
    """(F_m, T_paper, T_complete) with the flap frozen at z0, for rotor angles phi [rad]."""
    n = phi.shape[0]
    res = np.empty((n, 3))
    for i in range(n):
        fm, tp, tc, u = magnetic_at(p[P_Z0], phi[i], p)
        res[i, 0] = fm
        res[i, 1] = tp
        res[i, 2] = tc
    return res


def peak_push(p, n_phase: int = 2048) -> float:
    """The largest F_m [N] on the flap magnet held at z0, over ``n_phase`` rotor angles of a turn
    (the rotor's peak push on the flap at rest, by the design's magnet law)."""
    phi = np.linspace(0.0, 2.0 * math.pi, n_phase, endpoint=False)
    return float(frozen_torque_series(phi, p)[:, 0].max())


_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
_FROZEN_GRID = 128  # sign-scan points per sector
_FROZEN_PANELS = 4  # Gauss-Legendre panels per interval of one sign


@kernel
def _frozen_tp(phi, p):
    return magnetic_at(p[P_Z0], phi, p)[1]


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
        elif f == 0.0:  # a zero on the grid: a bound (without it, the stretch about it is judged by one side)
            bounds[nb] = x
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
    # (n_flaps = 0, not a literal: the golden section would be compiled for Literal[int](0) too)
    tmin = min(fmin, _golden_min((imin - 1) * h, (imin + 1) * h, p, np.int64(0)))
    peak = max(0.0, -tmin)
    return energy * reps, peak, peak * p[P_OMEGA]


@kernel
def frozen_robot_energy(p, n_flaps, e_flap):
    """Absorbed energy per revolution [J] of the robot with every flap frozen at z0: flap j sits at
    angle 2 pi j / n_flaps, so it sees the rotor turned back by that angle; the Heaviside of
    eq. (12) acts on the summed torque. Exact (n_flaps e_flap) when the flaps' torques are in phase
    (equal rotor signs and n_flaps dividing N_m); otherwise a midpoint rule on 7200 N_m points."""
    if _flaps_in_phase(p, n_flaps):
        return n_flaps * e_flap
    n = 7200 * int(p[P_NM])
    h = 2.0 * math.pi / n
    e = 0.0
    for i in range(n):
        tot = _frozen_robot_tp((i + 0.5) * h, p, n_flaps)
        if tot < 0.0:
            e -= tot
    return e * h


@kernel
def _flaps_in_phase(p, n_flaps):
    """True when every flap's frozen torque is in phase with flap 0's: equal rotor signs and
    n_flaps dividing N_m."""
    nm = int(p[P_NM])
    for k in range(1, nm):
        if p[N_SCALAR + k] != p[N_SCALAR]:
            return False
    return nm % n_flaps == 0


@kernel
def _frozen_robot_tp(phi, p, n_flaps):
    """The MR torque of every flap frozen at z0, summed: flap j sees the rotor at phi - 2 pi j / n_flaps."""
    tot = 0.0
    for j in range(n_flaps):
        tot += _frozen_tp(phi - 2.0 * math.pi * j / n_flaps, p)
    return tot


@kernel
def frozen_robot_peak(p, n_flaps, peak_flap):
    """Peak resisting torque [N m] of the robot with every flap frozen at z0 (the summed torque of
    :func:`frozen_robot_energy`). Exact (n_flaps peak_flap) when the flaps' torques are in phase
    (equal rotor signs and n_flaps dividing N_m); otherwise the minimum of the summed torque on
    720 N_m angles, refined by golden-section search."""
    if _flaps_in_phase(p, n_flaps):
        return n_flaps * peak_flap
    n = 720 * int(p[P_NM])
    h = 2.0 * math.pi / n
    imin = 0
    fmin = _frozen_robot_tp(0.0, p, n_flaps)
    for i in range(1, n):
        f = _frozen_robot_tp(i * h, p, n_flaps)
        if f < fmin:
            fmin, imin = f, i
    return max(0.0, -min(fmin, _golden_min((imin - 1) * h, (imin + 1) * h, p, n_flaps)))


@kernel
def _torque_of(phi, p, n_flaps):
    """The frozen MR torque at rotor angle phi: flap 0's (n_flaps = 0), or every flap's summed."""
    if n_flaps == 0:
        return _frozen_tp(phi, p)
    return _frozen_robot_tp(phi, p, n_flaps)


@kernel
def _golden_min(lo, hi, p, n_flaps):
    """The minimum of :func:`_torque_of` over [lo, hi] by golden-section search (at most 80 steps)."""
    gr = 0.6180339887498949
    x1 = hi - gr * (hi - lo)
    x2 = lo + gr * (hi - lo)
    f1 = _torque_of(x1, p, n_flaps)
    f2 = _torque_of(x2, p, n_flaps)
    for _ in range(80):
        if hi - lo < 1e-13:
            break
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - gr * (hi - lo)
            f1 = _torque_of(x1, p, n_flaps)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + gr * (hi - lo)
            f2 = _torque_of(x2, p, n_flaps)
    return min(f1, f2)


@kernel
def _force_at_rest(alpha, p):
    """F_m(z0) with rotor magnet 0 an angle alpha before facing the flap."""
    return magnetic_at(p[P_Z0], -alpha, p)[0]


@kernel
def initial_phase(p):
    """Rotor angle phi_0 (of magnet 0) at which F_m(z0) turns from attraction to repulsion as that
    magnet approaches the flap: a sign scan on 401 angles, refined by Brent's method (xtol 1e-15,
    rtol 1e-14); -pi/N_m (mid-way) when F_m(z0) never changes sign that way."""
    nm = int(p[P_NM])
    half = math.pi / nm
    ng = 401
    found = -1
    f_prev = _force_at_rest(half, p)
    f_lo = 0.0
    f_hi = 0.0
    for i in range(1, ng):
        a = half - i * (half / (ng - 1)) if i < ng - 1 else 0.0
        f = _force_at_rest(a, p)
        if f_prev < 0.0 and f >= 0.0:  # alphas decrease: attraction at i-1, repulsion at i
            found = i - 1
            f_hi = f_prev
            f_lo = f
        f_prev = f
    if found < 0:
        return -half
    a_hi = half - found * (half / (ng - 1))
    a_lo = half - (found + 1) * (half / (ng - 1)) if found + 1 < ng - 1 else 0.0
    s = np.empty(N_BRENT)
    done, x = brent_start(s, a_lo, a_hi, f_lo, f_hi, 1e-15, 1e-14)
    while not done:
        done, x = brent_next(s, _force_at_rest(x, p))
    return -x


@kernel
def mean_attraction(p):
    """Mean attraction max(-F_m, 0) [N] on the flap held at z0, over one revolution (128 points a
    sector): what pushes a resting flap into the wall, so what the contact damper must resist."""
    nm = int(p[P_NM])
    n = 128 * nm
    s = 0.0
    for i in range(n):
        s += max(-magnetic_at(p[P_Z0], (i + 0.5) * (2.0 * math.pi / n), p)[0], 0.0)
    return s / n
