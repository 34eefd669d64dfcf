"""Point-dipole magnetics (Sec. III-A2, eqs. 3, 4, 10, 11).

Scalar kernels work on vector components (SI: positions in m, moments in A m^2,
fields in T, forces in N, torques in N m). ``rotor_interaction`` superposes the
N_m rotor magnets acting on the flap magnet.

Geometry: the rotor turns about the x axis through C_m = 0 in the plane x = lambda
(the flap magnet's plane). Rotor magnet k sits at angle phi_k = phi + 2 pi k / N_m,
at P_k = (0, -r_m sin phi_k, r_m cos phi_k), i.e. the flap (on +e_z) faces a
magnet when phi_k = 0 mod 2 pi, and positive omega turns the rotor about +e_x.
Moments: m_k = s_k m~ e_r,k (s_k = +1 outward), flap m_0 = -s_0 m~_f e_z.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.constants import mu_0

from ._jit import kernel

#: mu_0 / (4 pi) [T m / A]
MU0_4PI = mu_0 / (4.0 * math.pi)


@kernel
def dipole_field(rx, ry, rz, mx, my, mz):
    """Eq. (3): field B [T] at offset r [m] from a dipole m [A m^2]."""
    r2 = rx * rx + ry * ry + rz * rz
    r = math.sqrt(r2)
    mr = mx * rx + my * ry + mz * rz
    c = MU0_4PI / (r2 * r2 * r)
    return c * (3.0 * mr * rx - mx * r2), c * (3.0 * mr * ry - my * r2), c * (3.0 * mr * rz - mz * r2)


@kernel
def dipole_force(rx, ry, rz, mkx, mky, mkz, m0x, m0y, m0z):
    """Force [N] on dipole m0 at offset r = P - P_k [m] from dipole m_k (the equation after (3))."""
    r2 = rx * rx + ry * ry + rz * rz
    r = math.sqrt(r2)
    c = 3.0 * MU0_4PI / (r2 * r2 * r)
    mkr = mkx * rx + mky * ry + mkz * rz
    m0r = m0x * rx + m0y * ry + m0z * rz
    mm = mkx * m0x + mky * m0y + mkz * m0z
    q = 5.0 * mkr * m0r / r2
    return (
        c * (mkr * m0x + m0r * mkx + mm * rx - q * rx),
        c * (mkr * m0y + m0r * mky + mm * ry - q * ry),
        c * (mkr * m0z + m0r * mkz + mm * rz - q * rz),
    )


@kernel
def dipole_energy(rx, ry, rz, mkx, mky, mkz, m0x, m0y, m0z):
    """Interaction energy U = -m0 . B_k(P) [J] of dipole m0 at offset r from m_k."""
    bx, by, bz = dipole_field(rx, ry, rz, mkx, mky, mkz)
    return -(m0x * bx + m0y * by + m0z * bz)


@kernel
def coaxial_force(moment_a, moment_b, distance):
    """Eq. (11): |F| = mu0/(4 pi) 6 m_a m_b / delta^4 [N], two coaxial facing dipoles."""
    return MU0_4PI * 6.0 * moment_a * moment_b / distance**4


@kernel
def rotor_interaction(z, phi, n_magnets, radius, m_rotor, m_flap, flap_sign, signs):
    """Superposed interaction of the rotor magnets with the flap magnet; see :func:`rotor_sum`
    (``signs`` holds the N_m signs s_k)."""
    return rotor_sum(z, phi, n_magnets, radius, m_rotor, m_flap, flap_sign, signs, 0)


_N_TABLE = 64
_COS_PITCH = np.cos(2.0 * np.pi / np.maximum(np.arange(_N_TABLE + 1), 1))
_SIN_PITCH = np.sin(2.0 * np.pi / np.maximum(np.arange(_N_TABLE + 1), 1))


@kernel
def rotor_sum(z, phi, n_magnets, radius, m_rotor, m_flap, flap_sign, signs, offset):
    """Superposed interaction of the rotor magnets with the flap magnet at (lambda, 0, z).

    Parameters: z [m]; phi [rad] rotor angle of magnet 0; n_magnets N_m; radius r_m [m];
    m_rotor, m_flap [A m^2]; flap_sign s_0; signs[offset + k] = s_k (an array holding the
    N_m signs from ``offset``, so that a packed parameter array can be passed without a slice).

    Returns (F_z, T_paper, T_complete, U):
      F_z        eq. (4), z-force on the flap magnet [N];
      T_paper    x-component of eq. (10), the MR torque on the rotor [N m];
      T_complete T_paper plus the couples m_k x B_0(P_k) on the rotor dipoles [N m]
                 (equals -dU/dphi);
      U          magnetic interaction energy [J].

    This is ``dipole_force``, ``dipole_field`` and ``dipole_energy`` written out for the
    geometry (all offsets in the plane x = lambda, flap dipole along e_z), sharing the
    distance powers; tests check it against the general kernels term by term.
    """
    fz = 0.0
    tp = 0.0
    tc = 0.0
    u = 0.0
    m0z = -flap_sign * m_flap
    c = math.cos(phi)
    s = math.sin(phi)
    if n_magnets <= _N_TABLE:  # the rotation by one magnet pitch 2 pi / N_m, tabulated
        cs = _COS_PITCH[n_magnets]
        ss = _SIN_PITCH[n_magnets]
    else:
        cs = math.cos(2.0 * math.pi / n_magnets)
        ss = math.sin(2.0 * math.pi / n_magnets)
    for k in range(n_magnets):
        if k > 0:  # rotate (c, s) by one step
            c, s = c * cs - s * ss, s * cs + c * ss
        py = -radius * s
        pz = radius * c
        mk = signs[offset + k] * m_rotor
        mky = -mk * s
        mkz = mk * c
        ry = -py  # offset P - P_k (x component 0)
        rz = z - pz
        r2 = ry * ry + rz * rz
        inv_r2 = 1.0 / r2
        inv_r5 = inv_r2 * inv_r2 / math.sqrt(r2)
        mkr = mky * ry + mkz * rz
        m0r = m0z * rz
        mm = mkz * m0z
        q = 5.0 * mkr * m0r * inv_r2
        cf = 3.0 * MU0_4PI * inv_r5
        fy = cf * (m0r * mky + mm * ry - q * ry)
        fzk = cf * (mkr * m0z + m0r * mkz + mm * rz - q * rz)
        fz += fzk
        # eq. (10): T = -sum (P_k - C) x F_k ; x-component
        tx = -(py * fzk - pz * fy)
        tp += tx
        # couple m_k x B_0(P_k), B_0 the flap dipole's field at offset -r
        cb = MU0_4PI * inv_r5
        by = cb * 3.0 * m0r * ry
        bz = cb * (3.0 * m0r * rz - m0z * r2)
        tc += tx + (mky * bz - mkz * by)
        # U = -m0 . B_k(P)
        u -= m0z * cb * (3.0 * mkr * rz - mkz * r2)
    return fz, tp, tc, u


# ------------------------------------------------------------- vectorised API
def field_of_dipole(r, m):
    """B [T] at offsets ``r`` ((n, 3) m) from dipoles ``m`` ((n, 3) or (3,) A m^2); (n, 3)."""
    r = np.atleast_2d(np.asarray(r, float))
    m = np.broadcast_to(np.asarray(m, float), r.shape)
    out = np.empty_like(r)
    for i in range(r.shape[0]):
        out[i] = dipole_field(*r[i], *m[i])
    return out


def force_between_dipoles(r, m_source, m_target):
    """Force [N] on ``m_target`` at offsets ``r`` ((n, 3) m) from ``m_source`` (A m^2); (n, 3)."""
    r = np.atleast_2d(np.asarray(r, float))
    ms = np.broadcast_to(np.asarray(m_source, float), r.shape)
    mt = np.broadcast_to(np.asarray(m_target, float), r.shape)
    out = np.empty_like(r)
    for i in range(r.shape[0]):
        out[i] = dipole_force(*r[i], *ms[i], *mt[i])
    return out


def energy_between_dipoles(r, m_source, m_target):
    """U = -m_target . B_source [J] at offsets ``r`` ((n, 3) m); shape (n,)."""
    r = np.atleast_2d(np.asarray(r, float))
    ms = np.broadcast_to(np.asarray(m_source, float), r.shape)
    mt = np.broadcast_to(np.asarray(m_target, float), r.shape)
    return np.array([dipole_energy(*r[i], *ms[i], *mt[i]) for i in range(r.shape[0])])
