"""Bounded solves: the work budget, the quasi-static regime (issue: every input ends in bounded time)."""

import math

import numpy as np
import pytest

import magswim
from magswim.analysis import pipeline as pl
from magswim.batch import simulate_many
from magswim.physics import model as m
from scipy.optimize import brentq

#: the design the fuzzing report found running for minutes: a short, thick, stiff flap with a small
#: magnet, one rotor magnet, driven slowly (its own oscillation ~4,000 times faster than the drive)
SHORT_STIFF = {"flap.length": "5 mm", "flap.thickness": "3 mm", "flap.youngs_modulus": "10 MPa",
               "magnets.length": "1 mm", "magnets.width": "1 mm", "magnets.thickness": "0.5 mm",
               "magnets.mass": "0.004 g", "rotor.n_magnets": 1, "drive.frequency": "0.5 Hz"}


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_budget_ends_the_solve_with_a_status_that_says_what_to_change(prototype, engine):
    d = prototype.with_changes({"solver.max_steps": 1000, "contact.damping": 4.22, "solver.rtol": 1e-11})
    r = magswim.simulate(d, engine=engine)
    assert r.status == "budget"
    assert "solver.max_steps = 1000" in r.message and "raise solver.max_steps" in r.message
    # the last step, or (reference) the last solve_ivp segment, may overshoot a little
    assert r.solver["nsteps"] + r.solver["nevents"] <= 1.1 * 1000 + 50


def test_budget_bounds_the_whole_contact_rule(prototype):
    """The budget counts every run of the C_c search, not each run alone: a budget between the
    largest run (the chosen one, a march at the chosen C_c) and the whole solve stops it."""
    # at rtol 1e-10 the runs take more than the smallest budget allowed (1,000)
    design = prototype.with_changes({"solver.rtol": 1e-10})
    full = magswim.simulate(design)
    assert full.status == "ok" and full.solver["contact_rule_solves"] >= 2
    total = full.solver["nsteps"] + full.solver["nevents"]
    chosen = pl.solve(design.with_changes({"contact.damping": full.contact_damping_Ns_per_m}), "fast", shoot=False)
    largest = chosen.stat(pl.Stats.NSTEPS) + chosen.stat(pl.Stats.N_EVENTS)
    cap = int((largest + total) / 2)
    assert 1000 < largest < cap < total
    r = magswim.simulate(design.with_changes({"solver.max_steps": cap}))
    assert r.status == "budget"
    assert r.solver["nsteps"] <= cap * 1.05


def test_a_failed_run_reads_no_event_past_the_buffer(over_budget):
    """A run of the C_c rule that fails (the budget, or too many events) may have counted more
    events than the buffer holds. The rule must not read its depth from them: compiled, that read
    ran past the buffer (a user trial's segfault); interpreted, the same pipeline source raised
    IndexError, which is what this test would see. The compiled pipeline must then end the same."""
    from magswim.engine import get_engine

    d = over_budget
    p, q = pl.parameters(d), pl.settings(d)
    n_win = d.solver.samples_per_period + 1
    got = {}
    for engine in ("reference", "fast"):
        eng = get_engine(engine)
        fn = pl.solve_design if eng.compiled else pl.interpreted().solve_design
        ev = np.empty((2, 4))  # room for two events; the first period alone has more
        stats = np.zeros(pl.N_STATS)
        args = (p, q, ev, np.full(pl.N_SC, np.nan), stats, np.empty(n_win), np.empty((n_win, 2)),
                np.empty((2, m.N_STATE)), -1.0, -1.0, np.full(pl.N_STATIC, np.nan))
        code = int(fn(*args, eng.handle(lambda: pl.compile_for(pl.solve_design, *args, 0))))
        assert code in (int(pl.Status.BUDGET), int(pl.Status.TOO_MANY_EVENTS))
        assert stats[pl.Stats.N_EVENTS] > ev.shape[0]
        got[engine] = code
    assert got["fast"] == got["reference"]


def test_a_sweep_records_a_budget_point_and_goes_on(prototype, over_budget):
    ds = simulate_many([prototype, over_budget, prototype])
    assert ds["status"].values.tolist() == ["ok", "budget", "ok"]
    assert math.isfinite(float(ds["thrust_per_flap_N"].values[2]))


def test_default_budget_leaves_the_prototype_alone(prototype):
    r = magswim.simulate(prototype)
    assert r.status == "ok" and r.solver["regime"] == "dynamic"
    assert r.solver["nsteps"] < prototype.solver.max_steps / 50


def test_short_stiff_flap_is_solved_as_quasi_static():
    d = magswim.Design().with_changes(SHORT_STIFF)
    assert d.derived.natural_frequency * d.derived.tau_m > 1000  # far beyond the regime's threshold
    r = magswim.simulate(d)
    assert r.status == "ok" and r.solver["regime"] == "quasi_static"
    assert "Radau" in r.solver["method"]
    # within its budget by a wide margin (the full integration took 60 million steps)
    assert r.solver["nsteps"] < 0.6 * d.solver.max_steps
    # energy balance over the cycle: the magnetic work goes into the fluid and the contact, to the
    # tolerance times the energy exchanged with the rotor
    s = r.scalars
    # flap_dissipation is the fluid's and the contact's together (contact_dissipation is its share)
    gap = s["magnetic_work_per_revolution_J"] - s["flap_dissipation_per_revolution_J"]
    assert 0.0 <= s["contact_dissipation_per_revolution_J"] <= s["flap_dissipation_per_revolution_J"]
    assert abs(gap) <= 1e-6 * s["energy_per_revolution_per_flap_J"]
    # quasi-static: the flap follows the static balance F_m(z, phi) = k_b (z - z0); its largest
    # deflection is the balance's, found here independently (scipy's brentq over the rotor angle)
    p = pl.parameters(d)
    z0, kb = p[m.P_Z0], p[m.P_KB]
    static_max = 0.0
    for phi in np.linspace(0.0, 2 * np.pi, 2001):
        def g(z, phi=phi):
            return m.magnetic_at(z, phi, p)[0] - kb * (z - z0)
        if g(z0) > 0:
            static_max = max(static_max, brentq(g, z0, z0 + 0.01, xtol=1e-15) - z0)
    assert static_max > 0
    assert abs(s["max_deflection_m"] - static_max) <= 1e-4 * static_max


@pytest.mark.parametrize("frequency", ["60 Hz", "20 Hz"])
def test_quasi_static_agrees_with_the_full_integration(frequency):
    """Where both are affordable (the flap's oscillation 36 and 108 times faster than the drive, at a
    fixed C_c), the quasi-static solve and the full Dormand-Prince integration agree on the scalars:
    the fast oscillation the first keeps out is a transient of the second."""
    d = magswim.Design().with_changes({**SHORT_STIFF, "drive.frequency": frequency, "contact.damping": 1e-3,
                                       "solver.max_periods": 3000, "solver.max_steps": 20_000_000})
    qs = pl.solve(d, "fast", stepper="quasi_static")
    dyn = pl.solve(d, "fast", stepper="radau")
    assert qs.code == 0
    for k in ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "amplitude_m", "peak_torque_moving_Nm",
              "mean_absorbed_power_per_flap_W"):
        a, b = qs.scalars[k], dyn.scalars[k]
        assert abs(a - b) <= 1e-3 * abs(b), (k, a, b)


def test_quasi_static_reference_engine_agrees_with_fast():
    d = magswim.Design().with_changes({**SHORT_STIFF, "contact.damping": 1e-3})
    f = magswim.simulate(d)
    r = magswim.simulate(d, engine="reference")
    assert f.solver["regime"] == r.solver["regime"] == "quasi_static"
    assert f.status == r.status == "ok"
    for k in ("thrust_per_flap_N", "amplitude_m", "energy_per_revolution_per_flap_J"):
        assert abs(f.scalars[k] - r.scalars[k]) <= 1e-5 * abs(r.scalars[k]), k


#: a corner of the plausible box (tests/fuzzing.py): a short, wide, thick, stiff flap with a 5 mm
#: magnet held against the wall by the rotor's static pull; its C_c search used to run out of
#: budget at very small damping, where the flap's own oscillation rings for hundreds of periods
PRESSED = {"flap.length": "5 mm", "flap.width": "15 mm", "flap.thickness": "3 mm", "flap.youngs_modulus": "10 MPa",
           "magnets.length": "5 mm", "magnets.width": "5 mm", "magnets.thickness": "0.5 mm",
           "magnets.mass": "0.09375 g", "magnets.dipole_moment": 1.32 * 12.5e-9 / (4e-7 * math.pi),
           "rotor.n_magnets": 1, "rotor.closest_distance": "2 mm", "drive.frequency": "20 Hz",
           "fluid.drag_coefficient": 0.1}


def test_quasi_static_rule_floor_is_a_fraction_of_the_flaps_critical_damping():
    d = magswim.Design().with_changes(PRESSED)
    r = magswim.simulate(d)
    assert r.status == "ok" and r.solver["regime"] == "quasi_static"
    # no damping is needed to keep this flap out: the rule ends on its floor, 1 % of the critical
    # damping 2 sqrt(k_b m-bar) of the flap's own oscillation, within one step of its grid
    c_crit = 2.0 * math.sqrt(d.derived.stiffness * d.derived.equivalent_mass)
    cc = r.scalars["contact_damping_Ns_per_m"]
    floor = 0.01 * c_crit  # the documented 1 % (docs/inputs.md), not read back from the code
    assert floor <= cc <= floor * (1 + d.contact.damping_precision)
    assert r.scalars["max_penetration_m"] <= d.derived.penetration_tolerance
    # and the floor is not what sets the answer: ten times the damping leaves thrust, energy and
    # amplitude within 1e-3 (the static pull, not the damper, holds the flap)
    r10 = magswim.simulate(d.with_changes({"contact.damping": 10 * cc}))
    for k in ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "amplitude_m"):
        assert r10.scalars[k] == pytest.approx(r.scalars[k], rel=1e-3), k


def test_quasi_static_creep_limited_threshold_is_found_and_is_the_grid_threshold():
    """A corner design (5 mm flap, 15 mm wide, 3 mm thick, 10 MPa, 5 x 5 x 3 mm magnet, 1 rotor
    magnet, 0.5 Hz) whose resting penetration lies within a few um of the tolerance: the depth
    hardly follows C_c, and the threshold is creep-limited (about 1,700 N s/m). The rule finds it
    within its budget, and it is what the rule defines: the grid point that passes with the one
    below it failing, checked here by plain solves at both fixed values."""
    from tests.fuzzing import corner_design

    d = corner_design((0, 1, 1, 1, 1, 1, 0, 0, 0))
    r = magswim.simulate(d)
    assert r.status == "ok" and r.solver["regime"] == "quasi_static"
    cc = r.scalars["contact_damping_Ns_per_m"]
    tol = d.derived.penetration_tolerance
    at = magswim.simulate(d.with_changes({"contact.damping": cc}))
    below = magswim.simulate(d.with_changes({"contact.damping": cc / (1 + d.contact.damping_precision)}))
    assert at.scalars["max_penetration_m"] <= tol < below.scalars["max_penetration_m"]
    assert r.scalars["thrust_per_flap_N"] == at.scalars["thrust_per_flap_N"]  # the chosen run is the result


def test_regime_field_forces_either_regime(prototype):
    stiff = magswim.Design().with_changes(SHORT_STIFF)
    assert not pl.quasi_static(prototype) and pl.quasi_static(stiff)  # "auto"
    assert pl.quasi_static(prototype.with_changes({"solver.regime": "quasi_static"}))
    assert not pl.quasi_static(stiff.with_changes({"solver.regime": "dynamic"}))


def test_an_arithmetic_failure_inside_the_solve_is_a_magswim_error(prototype, monkeypatch):
    """Should an admitted design ever break the numerics, simulate says so as a SimulationError
    (a magswim error the CLI prints on one line), not as a ZeroDivisionError traceback."""
    from magswim import api
    from magswim.errors import SimulationError

    def broken(*a, **k):
        return 1 / 0

    monkeypatch.setattr(api.pl, "solve", broken)
    with pytest.raises(SimulationError, match="ZeroDivisionError"):
        magswim.simulate(prototype)
