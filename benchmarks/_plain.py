"""A plain scipy + Python implementation of the whole magswim pipeline for one design.

The baseline that ``benchmarks/end_to_end.py`` times magswim against. It shares no code
with magswim at run time: from magswim it only reads the design's numbers
(``design.derived`` and the design's fields) and takes the initial phase as an argument
(``magswim.simulate(design).scalars["initial_phase_rad"]``). Everything else is written
here from the paper's equations (Valdastri et al., Sec. III):

    m_bar z'' = F_m(z, phi) - k_b (z - z0) + F_f(z') + F_c(z, z'),   phi = phi0 + omega t

* F_m: z-force on the flap dipole from the N_m point-dipole rotor magnets (eq. 4);
  T: the x-torque on the rotor, -sum (P_k x F_k)_x (eq. 10).
* F_f = -C_f |z'| z' (eq. 7); F_c = -C_c z' while in contact mode (eq. 8).
* Running integrals: int thrust bracket dt (eq. 9) and int h (-T omega) dt (eq. 12),
  h = H(-T), so period averages come out of the state.

Contact mode and h are held fixed inside a ``solve_ivp`` (RK45) segment; every switch is a
terminal event and the integration restarts from it in the new mode. The periodic steady
state is found by marching period by period (tau_m = 1/(N_m f)) until the state after a
period repeats the one a period earlier to ``solver.steady_tolerance`` of its range (cycle
of one period). C_c "auto" is the paper's rule: the smallest C_c (to
``contact.damping_precision``) that keeps the flap above z0 - tolerance, by bracketing
(x4 / 4) and geometric bisection, each failing run stopped at the first penetration.

Entry points: :func:`plain_simulate`; :func:`plain_initial_phase` (the "auto" initial phase,
written here too, only as a fallback and a cross-check: the benchmark passes magswim's).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.constants import mu_0
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

MU0_4PI = mu_0 / (4.0 * math.pi)  # [T m/A]

# event kinds
ENTER_TOP, ENTER_ZD, EXIT_ZD, EXIT_BOTTOM, TORQUE, ZMAX, PENETRATION = range(7)


class Flap:
    """The numbers of one design, in SI, and the model's functions in plain Python."""

    def __init__(self, design, phase0: float, contact_damping: float):
        d = design.derived
        self.z0 = float(d.rest_position)
        self.kb = float(d.stiffness)
        self.mbar = float(d.equivalent_mass)
        self.cf = float(d.fluid_coefficient)
        self.cc = float(contact_damping)
        self.band = float(d.contact_band)
        self.omega = float(d.omega)
        self.phase0 = float(phase0)
        self.nm = int(design.rotor.n_magnets)
        self.rm = float(d.magnet_radius)
        self.m_rotor = float(design.magnets.dipole_moment)
        self.m0z = -float(d.flap_sign) * float(d.flap_dipole_moment)  # flap dipole along -s0 e_z
        self.lam = float(d.magnet_position)
        self.length = float(design.flap.length)
        self.mv = float(d.virtual_mass)
        self.tsign = 1.0 if design.thrust.sign == "printed" else -1.0
        self.pentol = float(d.penetration_tolerance)
        self.tau = float(d.tau_m)
        self.signs = [float(s) for s in d.rotor_signs]
        self.offsets = [2.0 * math.pi * k / self.nm for k in range(self.nm)]
        self.tip_gain = 1.0 + 1.5 * (self.length - self.lam) / self.lam  # tip displacement / deflection
        w = self.omega * self.nm
        # absolute-tolerance scales of (z, z', int thrust bracket, absorbed energy)
        self.scales = np.array([self.z0, self.z0 * w, (self.z0 * w) ** 2 / w, self.kb * self.z0 ** 2])

    # ------------------------------------------------------------------ physics
    def magnetic(self, z, t):
        """(F_z on the flap [N], x-torque on the rotor [N m]) at position z and time t."""
        phi = self.phase0 + self.omega * t
        m0z = self.m0z
        fz_tot = 0.0
        torque = 0.0
        for off, sk in zip(self.offsets, self.signs):
            a = phi + off
            c = math.cos(a)
            s = math.sin(a)
            py = -self.rm * s  # rotor magnet k at (0, -r_m sin phi_k, r_m cos phi_k)
            pz = self.rm * c
            mk = sk * self.m_rotor  # its moment s_k m~ e_r,k
            mky = -mk * s
            mkz = mk * c
            ry = -py  # r = P - P_k, flap magnet at (0, 0, z)
            rz = z - pz
            r2 = ry * ry + rz * rz
            coef = 3.0 * MU0_4PI / (r2 * r2 * math.sqrt(r2))
            mkr = mky * ry + mkz * rz
            m0r = m0z * rz
            mm = mkz * m0z
            q = 5.0 * mkr * m0r / r2
            fy = coef * (m0r * mky + mm * ry - q * ry)
            fz = coef * (mkr * m0z + m0r * mkz + mm * rz - q * rz)
            fz_tot += fz
            torque -= py * fz - pz * fy  # -(P_k x F_k)_x
        return fz_tot, torque

    def rhs(self, t, y, contact, h):
        z, zd = y[0], y[1]
        fm, tq = self.magnetic(z, t)
        fc = -self.cc * zd if contact else 0.0
        acc = (fm - self.kb * (z - self.z0) - self.cf * abs(zd) * zd + fc) / self.mbar
        tipv = self.tip_gain * zd
        slope = 1.5 * (z - self.z0) / self.lam
        cos_t = 1.0 / math.sqrt(1.0 + slope * slope)
        vn = tipv * cos_t
        thr = vn * tipv + self.tsign * 0.5 * vn * vn * cos_t
        pabs = -tq * self.omega if h else 0.0
        return [zd, acc, thr, pabs]

    def event_function(self, kind):
        z0, band = self.z0, self.band
        if kind == ENTER_TOP:
            return lambda t, y: y[0] - (z0 + band)
        if kind == ENTER_ZD:
            return lambda t, y: y[1] if abs(y[0] - z0) < band else 1.0
        if kind in (EXIT_ZD, ZMAX):
            return lambda t, y: y[1]
        if kind == EXIT_BOTTOM:
            return lambda t, y: y[0] - (z0 - band)
        if kind == TORQUE:
            return lambda t, y: self.magnetic(y[0], t)[1]
        if kind == PENETRATION:
            return lambda t, y: y[0] - (z0 - self.pentol)
        raise ValueError(kind)

    def watched(self, contact, h, stop_on_penetration, record_zmax):
        """[(kind, direction, terminal)] in mode (contact, h)."""
        torque = (TORQUE, 1 if h else -1, True)  # h = 1 while T < 0: watch T rising through 0
        if contact:
            ev = [(EXIT_ZD, 1, True), (EXIT_BOTTOM, -1, True), torque]
        else:
            ev = [(ENTER_TOP, -1, True), (ENTER_ZD, -1, True), torque]
            if record_zmax:
                ev.append((ZMAX, -1, False))
        if stop_on_penetration:
            ev.append((PENETRATION, -1, True))
        return ev

    def initial_mode(self, t, y):
        contact = 1 if (y[1] < 0.0 and abs(y[0] - self.z0) < self.band) else 0
        h = 1 if self.magnetic(y[0], t)[1] < 0.0 else 0
        return contact, h

    # --------------------------------------------------------------- integration
    def advance(self, y, contact, h, t0, t1, rtol, stop_on_penetration=False, record_zmax=False, last_step=None):
        """Integrate from t0 to t1, switching modes at events. Returns a dict. ``last_step``: the
        step size to start with (each segment restarts with the size the solver was using)."""
        atol = rtol * self.scales
        y = np.array(y, float)
        t = float(t0)
        events = []  # (t, kind, z)
        zmin = zmax = y[0]
        zdmin = zdmax = y[1]
        nfev = nsteps = 0
        status = "ok"
        cache = {}
        while t < t1:
            key = (contact, h)
            if key not in cache:
                watched = self.watched(contact, h, stop_on_penetration, record_zmax)
                funcs = []
                for kind, direction, terminal in watched:
                    g = self.event_function(kind)
                    g.direction = direction
                    g.terminal = terminal
                    funcs.append(g)
                cache[key] = (watched, funcs)
            watched, funcs = cache[key]
            c_, h_ = contact, h
            first_step = min(last_step, t1 - t) if last_step else None
            sol = solve_ivp(lambda tt, yy: self.rhs(tt, yy, c_, h_), (t, t1), y, method="RK45", rtol=rtol, atol=atol,
                            events=funcs, first_step=first_step)
            nfev += sol.nfev
            nsteps += len(sol.t) - 1
            if sol.status == -1:
                status = "failed"
                break
            zmin, zmax = min(zmin, sol.y[0].min()), max(zmax, sol.y[0].max())
            zdmin, zdmax = min(zdmin, sol.y[1].min()), max(zdmax, sol.y[1].max())
            fired = []
            for (kind, _direction, terminal), te, ye in zip(watched, sol.t_events, sol.y_events):
                for ti, yi in zip(te, ye):
                    fired.append((float(ti), kind, float(yi[0]), terminal))
            fired.sort()
            for ti, kind, zi, _term in fired:
                zmin, zmax = min(zmin, zi), max(zmax, zi)
                events.append((ti, kind, zi))
            y = sol.y[:, -1].copy()
            t = float(sol.t[-1])
            if len(sol.t) > 2:  # the last step is cut short by the event or by t1: take the one before
                last_step = float(sol.t[-2] - sol.t[-3])
            if sol.status == 1:  # a terminal event ended the segment
                kind = [e for e in fired if e[3]][-1][1]
                if kind == PENETRATION:
                    status = "stopped"
                    break
                if kind == EXIT_BOTTOM:
                    status = "penetrated"
                    break
                if kind in (ENTER_TOP, ENTER_ZD):
                    contact = 1
                elif kind == EXIT_ZD:
                    contact = 0
                elif kind == TORQUE:
                    h = 1 - h
                if t1 - t <= 1e-15 * max(abs(t1), 1.0):
                    t = t1
        return dict(y=y, contact=contact, h=h, t=t, events=events, zmin=zmin, zmax=zmax, zdmin=zdmin, zdmax=zdmax,
                    nfev=nfev, nsteps=nsteps, status=status, last_step=last_step)


def run_to_steady_state(flap: Flap, solver, stop_on_penetration=False, with_window=True):
    """March period by period until the state repeats after one period (to steady_tolerance of
    its range over that period). Returns a dict with the window's start and end states."""
    tau = flap.tau
    rtol = solver.rtol
    y = np.zeros(4)
    y[0] = flap.z0
    contact, h = flap.initial_mode(0.0, y)
    prev = (y.copy(), (contact, h))
    events = []
    zmin_run = y[0]
    nfev = nsteps = 0
    last_step = None
    status = "not_periodic"
    n = 0
    y_begin = y.copy()
    for n in range(1, solver.max_periods + 1):
        y_begin = y.copy()  # state at the start of this period
        adv = flap.advance(y, contact, h, (n - 1) * tau, n * tau, rtol, stop_on_penetration=stop_on_penetration,
                           record_zmax=with_window, last_step=last_step)
        nfev += adv["nfev"]
        nsteps += adv["nsteps"]
        events.extend(adv["events"])
        zmin_run = min(zmin_run, adv["zmin"])
        if adv["status"] != "ok":
            return dict(status=adv["status"], periods=n, zmin_run=zmin_run, nfev=nfev, nsteps=nsteps)
        y, contact, h, last_step = adv["y"], adv["contact"], adv["h"], adv["last_step"]
        if n >= 2 and prev[1] == (contact, h):  # never compare with the initial state
            rz = (adv["zmax"] - adv["zmin"]) or 1.0
            rzd = (adv["zdmax"] - adv["zdmin"]) or 1.0
            err = max(abs(y[0] - prev[0][0]) / rz, abs(y[1] - prev[0][1]) / rzd)
            if err <= solver.steady_tolerance:
                status = "ok"
                break
        prev = (y.copy(), (contact, h))
    out = dict(status=status, periods=n, zmin_run=zmin_run, nfev=nfev, nsteps=nsteps)
    if not with_window:
        return out
    # the window: the last period, then average_cycles - 1 more
    y_start, t_start = y_begin, (n - 1) * tau
    extra = solver.average_cycles - 1
    y_end = y
    if extra:
        adv = flap.advance(y, contact, h, n * tau, (n + extra) * tau, rtol, record_zmax=True, last_step=last_step)
        nfev += adv["nfev"]
        nsteps += adv["nsteps"]
        events.extend(adv["events"])
        if adv["status"] != "ok":
            out["status"] = adv["status"]
        y_end = adv["y"]
    out.update(nfev=nfev, nsteps=nsteps, y_start=y_start, y_end=y_end, t_start=t_start, t_end=(n + extra) * tau,
               events=events)
    return out


def contact_rule(design, phase0):
    """The paper's C_c rule. Returns (C_c, solves)."""
    d = design.derived
    prec = design.contact.damping_precision
    v = max(design.fluid.reference_stroke, d.contact_band) / (d.tau_m / 2)  # ~ the stroke speed
    c0 = d.equivalent_mass * v / d.contact_band  # stops it within the band
    solves = 0

    def fails(c):
        run = run_to_steady_state(Flap(design, phase0, c), design.solver, stop_on_penetration=True, with_window=False)
        return run["status"] in ("stopped", "penetrated")

    lo = hi = None
    c = c0
    for _ in range(60):
        solves += 1
        if fails(c):
            lo = c
            if hi is not None:
                break
            c *= 4.0
        else:
            hi = c
            if lo is not None:
                break
            if c < c0 * 1e-4:
                return c, solves  # no C_c needed
            c /= 4.0
    if hi is None:
        raise RuntimeError(f"no C_c up to {c:g} N s/m prevents penetration")
    while hi / lo > 1.0 + prec:
        c = math.sqrt(lo * hi)
        solves += 1
        if fails(c):
            lo = c
        else:
            hi = c
    return hi, solves


def count_beats(events, z0, threshold, t_start, t_end):
    """Returns into the contact band after a rise of more than ``threshold`` above z0."""
    risen = False
    beats = 0
    for t, kind, z in sorted(events):
        if kind == ZMAX and z - z0 > threshold:
            risen = True
        elif kind in (ENTER_TOP, ENTER_ZD):
            if risen and t_start <= t < t_end:
                beats += 1
            risen = False
    return beats


def plain_simulate(design, phase0, contact_damping=None):
    """The whole pipeline for one design: C_c (the rule when ``contact_damping`` is None),
    periodic steady state, and the window's scalars. Returns a dict (SI)."""
    if contact_damping is None:
        cc, solves = contact_rule(design, phase0)
    else:
        cc, solves = float(contact_damping), 0
    flap = Flap(design, phase0, cc)
    run = run_to_steady_state(flap, design.solver)
    out = dict(status=run["status"], contact_damping_Ns_per_m=cc, solves=solves, periods=run["periods"],
               nfev=run["nfev"], nsteps=run["nsteps"])
    if "y_end" not in run:
        return out
    T = run["t_end"] - run["t_start"]
    dy = run["y_end"] - run["y_start"]
    f = design.drive.frequency
    beats = count_beats(run["events"], flap.z0, design.derived.beat_threshold, run["t_start"], run["t_end"])
    out.update(
        thrust_per_flap_N=flap.mv * dy[2] / T,
        energy_per_revolution_per_flap_J=dy[3] / (T * f),
        mean_absorbed_power_per_flap_W=dy[3] / T,
        beats_per_minute=60.0 * beats / T,
        max_penetration_m=max(0.0, flap.z0 - run["zmin_run"]),
    )
    return out


def plain_initial_phase(design):
    """Rotor angle phi0 of magnet 0 at t = 0 where F_m(z0) turns from attraction (< 0) to
    repulsion as magnet 0 approaches the flap (the last such change before it faces it);
    -pi/N_m when F_m(z0) never changes sign. A cross-check of magswim's "auto" phase."""
    flap = Flap(design, 0.0, 0.0)
    half = math.pi / flap.nm

    def force(alpha):  # rotor angle -alpha: magnet 0 still alpha short of facing the flap
        flap.phase0 = -alpha
        return flap.magnetic(flap.z0, 0.0)[0]

    alphas = np.linspace(half, 0.0, 401)
    f = np.array([force(a) for a in alphas])
    idx = np.nonzero((f[:-1] < 0.0) & (f[1:] >= 0.0))[0]
    if idx.size == 0:
        return -half
    i = idx[-1]
    return -brentq(force, alphas[i + 1], alphas[i], xtol=1e-15, rtol=1e-14)
