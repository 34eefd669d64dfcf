"""The engines: the compiled loop and its steppers against exact solutions and scipy, and the one
pipeline run by both engines."""

import math

import numpy as np
import pytest

import magswim
from magswim.analysis import pipeline as pl
from magswim.analysis.frozen import frozen_torque_series
from magswim.analysis.outputs import frozen_outputs
from magswim.api import initial_phase
from magswim.engine import ENGINES, _dopri5, _radau, get_engine, integrate
from magswim.physics import model as m

KEYS = ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "peak_torque_moving_Nm", "beats_per_minute")
CC = 4.22  # N s/m, close to the prototype's rule value


def _params(design, cc):
    return m.pack_parameters(design, cc, initial_phase(design))


def _rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def test_prototype_agrees_with_reference_including_contact_rule(prototype, prototype_result):
    fast = magswim.simulate(prototype.with_changes({"solver.engine": "fast", "solver.average_cycles": 2}))
    ref = prototype_result
    assert fast.status == ref.status == "ok"
    assert fast.solver["engine"] == "fast" and ref.solver["engine"] == "reference"
    assert fast.solver["steady_path"] in ("march", "shooting")
    assert _rel(fast.contact_damping_Ns_per_m, ref.contact_damping_Ns_per_m) < 1e-6
    for k in KEYS:
        assert _rel(fast.scalars[k], ref.scalars[k]) < 1e-6, k


def test_same_step_sequence_as_scipy(prototype):
    """Mirroring scipy's RK45 step for step: identical numbers of steps and evaluations."""
    d = prototype.with_changes({"contact.damping": CC})
    rf = pl.solve(d, "fast", shoot=False, stepper="dopri5")
    rr = pl.solve(d, "reference", shoot=False)
    assert rf.status == rr.status == "ok"
    for k in (pl.Stats.PERIODS, pl.Stats.CYCLE, pl.Stats.NSTEPS, pl.Stats.NFEV):
        assert rf.stat(k) == rr.stat(k), k
    np.testing.assert_allclose(rf.y_ends, rr.y_ends, rtol=1e-10, atol=1e-16)
    assert np.all(np.isfinite(rf.window_zzd))
    np.testing.assert_allclose(rf.window_zzd, rr.window_zzd, rtol=1e-9, atol=1e-12)


def test_stiff_contact_design_agrees(prototype):
    """C_c = 50 N s/m: the contact phase is stiff (rate C_c / m-bar ~ 2.6e5 1/s)."""
    d = prototype.with_changes({"contact.damping": 50.0})
    sf = magswim.simulate(d, engine="fast")
    sr = magswim.simulate(d, engine="reference")
    assert sf.status == sr.status == "ok"
    for k in KEYS:
        assert _rel(sf.scalars[k], sr.scalars[k]) < 1e-6, k


def test_penetration_reported_by_both(prototype):
    d = prototype.with_changes({"contact.damping": 0.05})
    sf = magswim.simulate(d, engine="fast")
    sr = magswim.simulate(d, engine="reference")
    assert sf.status == sr.status == "penetrated"


def test_mode_logic_table():
    """Every (contact, h) mode: the events watched and the mode after each terminal event."""
    expected = {
        0: [m.EV_ENTER_TOP, m.EV_ENTER_ZD, m.EV_TORQUE, m.EV_ZMIN, m.EV_ZMAX],
        1: [m.EV_EXIT_ZD, m.EV_EXIT_BOTTOM, m.EV_TORQUE],
    }
    for contact in (0, 1):
        for h in (0, 1):
            for stop in (False, True):
                ev = m.active_events(contact, h, stop)
                kinds = [k for k, _d, _t in ev]
                assert kinds == expected[contact] + ([m.EV_PENETRATION] if stop else [])
                for kind, direction, terminal in ev:
                    assert terminal == (kind not in (m.EV_ZMIN, m.EV_ZMAX))
                    if kind == m.EV_TORQUE:
                        assert direction == (1 if h else -1)  # T_paper leaves the sign the mode assumes
                    nc, nh = m.next_mode(kind, contact, h)
                    if kind in (m.EV_ENTER_TOP, m.EV_ENTER_ZD):
                        assert (nc, nh) == (1, h)
                    elif kind in (m.EV_EXIT_ZD, m.EV_EXIT_BOTTOM):
                        assert (nc, nh) == (0, h)
                    elif kind == m.EV_TORQUE:
                        assert (nc, nh) == (contact, 1 - h)
                    else:
                        assert (nc, nh) == (contact, h)


def _linear_oscillator(prototype, c):
    """Magnetic and fluid forces off, contact mode: m z'' = -k (z - z0) - c z' (exact solution known)."""
    p = m.pack_parameters(prototype, c, 0.0)
    p[m.P_MROT] = 0.0
    p[m.P_CF] = 0.0
    k, mb = p[m.P_KB], p[m.P_MBAR]
    w0 = math.sqrt(k / mb)
    g = c / (2 * mb)
    wd = math.sqrt(w0**2 - g**2)
    a = 1e-3
    z = lambda t: a * math.exp(-g * t) * (math.cos(wd * t) + g / wd * math.sin(wd * t))
    y0 = np.zeros(m.N_STATE)
    y0[0] = p[m.P_Z0] + a
    return p, y0, z


@pytest.mark.parametrize("stepper, counts", [("dopri5", (20, 40, 80)), ("radau", (10, 20, 40))])
def test_order_of_convergence_is_five(prototype, stepper, counts):
    """Both steppers (Dormand-Prince; the resting-contact Radau IIA) on the damped oscillator with a
    known solution, fixed steps: the error falls by 2^5 when the step halves."""
    fixed_steps = _dopri5.fixed_steps if stepper == "dopri5" else _radau.fixed_steps
    p, y0, z = _linear_oscillator(prototype, 0.02)
    T = 0.05
    errs = []
    for n in counts:
        y = fixed_steps(p, y0, 1, 0, 0.0, T, n)
        errs.append(abs(y[0] - p[m.P_Z0] - z(T)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 5.0) < 0.5), orders


def test_dense_output_is_accurate_inside_a_step(prototype):
    """Dense output error at mid-step falls by ~2^5 when the step halves (4th-order-or-better interpolant)."""
    p, y0, z = _linear_oscillator(prototype, 0.02)
    errs = []
    for hh in (4e-3, 2e-3, 1e-3):
        y = _dopri5.dense_eval(p, y0, 1, 0, 0.0, hh, 0.37)
        errs.append(abs(y[0] - p[m.P_Z0] - z(0.37 * hh)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 4.5), orders


def test_adaptive_error_follows_tolerance(prototype):
    """Whole adaptive integration with events (z crosses the band, z' changes sign) on the exact problem."""
    p, y0, z = _linear_oscillator(prototype, 0.0)  # undamped: the same law in both contact modes
    p[m.P_BAND] = 2e-3  # the oscillation stays inside the band: no penetration stop
    # a vanishing but nonzero rotor moment: the torque (and its sign events) exist, the force is ~1e-18 N
    p[m.P_MROT] = prototype.magnets.dipole_moment * 1e-15
    T = 0.2
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        adv = integrate("fast", p, y0, 0, 0, 0.0, T, rtol)
        assert adv.status == "ok" and len(adv.events) > 0
        errs.append(abs(adv.y[0] - p[m.P_Z0] - z(T)))
    assert errs[2] < errs[1] < errs[0]
    assert errs[2] < 1e-7 * 1e-3  # amplitude 1 mm
    assert errs[0] / errs[2] > 100  # the error follows the tolerance


def test_events_match_a_much_finer_reference(prototype):
    """Coarse fast integration (rtol 1e-5) finds every contact switch a reference at rtol 1e-11 finds."""
    d = prototype
    p = _params(d, CC)
    tau = d.derived.tau_m
    y0 = np.zeros(m.N_STATE)
    y0[0] = p[m.P_Z0]
    c, h = m.initial_mode(0.0, y0, p)
    coarse = integrate("fast", p, y0, c, h, 0.0, 2 * tau, 1e-5)
    fine = integrate("reference", p, y0, c, h, 0.0, 2 * tau, 1e-11)
    sw = (m.EV_ENTER_TOP, m.EV_ENTER_ZD, m.EV_EXIT_ZD, m.EV_EXIT_BOTTOM, m.EV_TORQUE)
    ec = [e for e in coarse.events if e[1] in sw]
    ef = [e for e in fine.events if e[1] in sw]
    assert len(ef) >= 6
    assert [e[1] for e in ec] == [e[1] for e in ef]
    for a, b in zip(ec, ef):
        # z' = 0 at the end of the resting phase is a slow crossing: its time is ill-conditioned
        assert abs(a[0] - b[0]) < (2e-4 if a[1] == m.EV_EXIT_ZD else 1e-5) * tau
        assert abs(a[2] - b[2]) < 5e-5 * p[m.P_Z0]  # rtol 1e-5 on z


def test_shooting_finds_the_cycle_of_a_slow_transient(prototype):
    """Weakly damped (no wall contact at 9 Hz, low drag): the march needs tens of periods."""
    d = prototype.with_changes({"drive.frequency": 9.0, "fluid.drag_coefficient": 0.02, "contact.damping": 1.0,
                                "solver.max_periods": 4000})
    shoot = pl.solve(d, "fast", shoot=True)
    march = pl.solve(d, "fast", shoot=False)
    assert shoot.status == march.status == "ok"
    assert shoot.stat(pl.Stats.PATH) == pl.PATH_SHOOTING
    assert shoot.stat(pl.Stats.PERIODS) < march.stat(pl.Stats.PERIODS) / 2
    truth = pl.solve(d.with_changes({"solver.steady_tolerance": 1e-10}), "fast", shoot=False)
    s_sh, s_tr, s_ma = shoot.scalars, truth.scalars, march.scalars
    for k in ("thrust_per_flap_N", "energy_per_revolution_per_flap_J"):
        err_shoot = _rel(s_sh[k], s_tr[k])
        assert err_shoot < 1e-5, k
        assert err_shoot <= 2 * _rel(s_ma[k], s_tr[k]) + 1e-7, k


def test_strongly_damped_design_marches(prototype):
    """Wall contact resets the flap each period: the march converges in a few periods, no shooting."""
    r = magswim.simulate(prototype.with_changes({"contact.damping": CC}), engine="fast")
    assert r.solver["steady_path"] == "march"
    assert r.periods_to_steady_state <= 5


def test_compiled_helpers_equal_python_definitions(prototype):
    for orient in ("repulsive", "attractive", [1, -1, 1, -1]):
        d = prototype.with_changes({"magnets.orientation": orient})
        p = _params(d, CC)
        # the frozen-flap summary (root-bracketed Gauss-Legendre) against a dense midpoint rule
        _phi, _tp, _tc, e, peak, ppeak = frozen_outputs(p)
        n = 400_000
        phi = (np.arange(n) + 0.5) * (2 * np.pi / n)
        tp = frozen_torque_series(phi, p)[:, 1]
        assert e == pytest.approx(np.maximum(-tp, 0.0).sum() * (2 * np.pi / n), rel=1e-8)
        assert peak == pytest.approx(max(0.0, -tp.min()), rel=1e-9)
        assert ppeak == pytest.approx(peak * p[m.P_OMEGA], rel=1e-14)
    # beats: one per wall contact after a rise above the threshold, as many as flapping periods
    r = pl.solve(prototype.with_changes({"contact.damping": CC}), "fast")
    t0, t1 = r.window_t[0], r.window_t[-1]
    enters = [e for e in r.events if e[1] in (m.EV_ENTER_TOP, m.EV_ENTER_ZD) and t0 <= e[0] < t1]
    beats = pl.count_beats(r.events, len(r.events), r.p[m.P_Z0], prototype.derived.beat_threshold, t0, t1)
    assert beats == len(enters) == round((t1 - t0) / prototype.derived.tau_m)


def test_engine_registry_and_errors():
    assert get_engine("fast") is ENGINES["fast"] and get_engine("fast").compiled
    assert not get_engine("reference").compiled
    with pytest.raises(magswim.DesignError, match="solver.engine"):
        get_engine("rk4")
    with pytest.raises(magswim.DesignError, match="solver.engine"):
        magswim.Design().with_changes({"solver.engine": "turbo"})


def test_radau_tableau_is_radau_iia():
    """C, A of the transformed Newton iteration are the Radau IIA(5) collocation tableau."""
    c, A, b = _radau.tableau()
    s6 = math.sqrt(6.0)
    np.testing.assert_allclose(c, [(4 - s6) / 10, (4 + s6) / 10, 1.0], rtol=1e-15)
    np.testing.assert_allclose(A.sum(axis=1), c, rtol=1e-14)  # row sums
    for k in range(1, 6):  # quadrature b exact for polynomials of degree < 2s - 1 = 5
        assert b @ c ** (k - 1) == pytest.approx(1.0 / k, rel=1e-13)
    for k in range(1, 4):  # stage order 3: A c^(k-1) = c^k / k
        np.testing.assert_allclose(A @ c ** (k - 1), c**k / k, rtol=1e-13)


def test_radau_is_stable_for_the_pure_damper_at_huge_steps(prototype):
    """k_b = 0, no forces, m z'' = -C_c z': one step with c h = 200 (60 times DP5's stability limit)
    gives z' = R(-c h) v0 with R the Radau IIA stability function (|R| ~ 3/(c h)): stable and
    damped, the travel right to O(1/(c h)). The transient itself is not resolved by such a step
    (the running integral of C_c z'^2 from the stage values is then far from the kinetic
    energy), which is why the engine steps the impact transient with Dormand-Prince and only
    the resting phase with Radau, both under error control that includes the integrals."""
    p = m.pack_parameters(prototype, 4.0, 0.0)
    p[m.P_MROT] = 0.0
    p[m.P_CF] = 0.0
    p[m.P_KB] = 0.0
    c = p[m.P_CC] / p[m.P_MBAR]
    y0 = np.zeros(m.N_STATE)
    y0[0] = p[m.P_Z0]
    y0[1] = -0.3
    x = -200.0
    T = -x / c
    y = _radau.fixed_steps(p, y0, 1, 0, 0.0, T, 1)
    R = (1 + 2 * x / 5 + x**2 / 20) / (1 - 3 * x / 5 + 3 * x**2 / 20 - x**3 / 60)
    assert y[1] == pytest.approx(-0.3 * R, rel=1e-8)
    assert abs(y[1]) < 0.02 * 0.3
    travel = -0.3 / c
    assert abs((y[0] - p[m.P_Z0]) - travel) < 5 / 200 * abs(travel)


def test_hermite_dense_output_is_sixth_order_in_z(prototype):
    """Radau steps' dense output: quintic Hermite of z through (z, z', z'') at both ends."""
    p, y0, z = _linear_oscillator(prototype, 0.02)
    zd = lambda t, e=1e-9: (z(t + e) - z(t - e)) / (2 * e)
    errs, errs_v = [], []
    out = np.empty(2)
    for hh in (4e-3, 2e-3, 1e-3):
        ya, yb = y0.copy(), y0.copy()
        yb[0] = p[m.P_Z0] + z(hh)
        yb[1] = zd(hh)
        fa, fb = np.empty(m.N_STATE), np.empty(m.N_STATE)
        m.rhs(0.0, ya, p, 1, 0, fa)
        m.rhs(hh, yb, p, 1, 0, fb)
        _radau.hermite(0.37 * hh, 0.0, hh, ya, fa, yb, fb, out)
        errs.append(abs(out[0] - p[m.P_Z0] - z(0.37 * hh)))
        errs_v.append(abs(out[1] - zd(0.37 * hh)))
    assert np.all(np.log2(np.array(errs[:-1]) / np.array(errs[1:])) > 5.5), errs
    assert np.all(np.log2(np.array(errs_v[:-1]) / np.array(errs_v[1:])) > 4.5), errs_v


@pytest.mark.parametrize("cc", [4.22, 15.0, 50.0])
def test_radau_contact_phase_agrees_with_reference(prototype, cc):
    """The default fast engine (Radau IIA once the impact transient has decayed): another step
    sequence, the same answers as scipy's RK45 to 1e-6, with far fewer steps when C_c is large."""
    d = prototype.with_changes({"contact.damping": cc})
    rs = pl.solve(d, "fast", shoot=False, stepper="radau")
    rr = pl.solve(d, "reference", shoot=False)
    assert rs.status == rr.status == "ok"
    assert rs.stat(pl.Stats.PERIODS) == rr.stat(pl.Stats.PERIODS) and rs.stat(pl.Stats.CYCLE) == rr.stat(pl.Stats.CYCLE)
    a, b = rs.scalars, rr.scalars
    for k in KEYS + ("contact_dissipation_per_revolution_J", "magnetic_work_per_revolution_J",
                     "flap_dissipation_per_revolution_J", "amplitude_m", "max_penetration_m"):
        assert _rel(a[k], b[k]) < 1e-6, k
    assert rs.stat(pl.Stats.NSTEPS) < (0.6 if cc < 10 else 0.35 if cc < 30 else 0.2) * rr.stat(pl.Stats.NSTEPS)


def test_radau_is_accurate_where_the_explicit_steps_pile_up(prototype):
    """C_c = 5000 N s/m (C_c/m-bar ~ 2.6e7 1/s): scipy's RK45 needs ~4e5 steps at its stability limit
    and its error accumulates; the Radau default at rtol 1e-8 (a few hundred steps) agrees with
    Dormand-Prince at rtol 1e-10 to 2e-7, independent methods converging to the same cycle."""
    d = prototype.with_changes({"contact.damping": 5000.0})
    ra = magswim.simulate(d)
    dp = magswim.simulate(d.with_changes({"solver.contact_stepper": "dopri5", "solver.rtol": 1e-10}))
    assert ra.status == dp.status == "ok"
    assert ra.solver["nsteps"] < 1000 < 100_000 < dp.solver["nsteps"]
    for k in KEYS + ("contact_dissipation_per_revolution_J",):
        assert _rel(ra.scalars[k], dp.scalars[k]) < 2e-7, k


_CLOSE_ZEROS = {"flap.width": 0.0078125, "flap.thickness": 0.002, "magnets.dipole_moment": 0.005,
                "magnets.length": 0.00390625, "magnets.width": 0.00390625, "rotor.n_magnets": 3,
                "rotor.closest_distance": 0.0025, "contact.damping": 1.0}


@pytest.mark.parametrize("changes", [
    {"flap.length": 0.02787581458458039, "flap.youngs_modulus": 1759986.0, "flap.magnet_position": 0.02592268958458039,
     "magnets.thickness": 0.001953125, "fluid.drag_coefficient": 0.125, "drive.frequency": 5.625},
    {"flap.length": 0.02734375, "flap.youngs_modulus": 1759779.0, "flap.magnet_position": 0.025390625,
     "magnets.thickness": 0.0018192404963855702, "fluid.drag_coefficient": 0.5, "drive.frequency": 5.5},
])
def test_two_torque_zeros_close_together_are_both_found(changes):
    """Designs whose rotor torque changes sign twice within 0.7-0.9 ms, right before the wall
    contact: both engines must find both zeros. A segment starts on the zero that ended the last
    one, where the torque is zero to round-off with either sign; the scipy engine used to find
    that zero again and flip the Heaviside back, the compiled loop to miss a second zero inside
    the segment's first step. Either put the absorbed energy 2 % off; found by the random-design
    comparison. Now both agree to round-off."""
    d = magswim.Design().with_changes({**_CLOSE_ZEROS, **changes})
    runs = [pl.solve(d, "fast", shoot=False, stepper="dopri5"), pl.solve(d, "reference", shoot=False)]
    torque = []
    for r in runs:
        assert r.status == "ok"
        t = r.events[r.events[:, 1] == m.EV_TORQUE][:, 0]
        assert np.min(np.diff(t)) > 1e-4  # no zero found twice
        # the averaging window: both zeros of the pair, then the one inside the contact
        torque.append(t[(t >= r.window_t[0]) & (t < r.window_t[-1])])
        assert len(torque[-1]) == 4
    assert len(torque[0]) == len(torque[1])
    np.testing.assert_allclose(torque[0], torque[1], rtol=0, atol=1e-9)
    a, b = runs[0].scalars, runs[1].scalars
    for k in KEYS + ("motor_work_per_revolution_per_flap_J",):
        assert _rel(a[k], b[k]) < 1e-9, k
