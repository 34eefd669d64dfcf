"""Random valid designs: the fast engine agrees with the reference engine.

Reference solves are slow (~0.1-0.5 s), so the reference comparison uses a fixed C_c
(drawn per design) and a plain march on 240 designs; the paper's C_c rule is compared on 4
designs; the fast engine alone (its compiled batch against simulate(), energy balance) runs
on 200 designs.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import magswim
from magswim.analysis import pipeline as pl
from magswim.analysis.outputs import SCALARS
from magswim.batch import simulate_many

from ..strategies import valid_designs

KEYS = ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "peak_torque_moving_Nm", "beats_per_minute")
SLOW = [HealthCheck.too_slow, HealthCheck.data_too_large]


def _rel(a, b):
    return abs(a - b) / max(abs(b), 1e-30)


@pytest.mark.slow  # about 60 s: 240 reference solves
@settings(max_examples=240, deadline=None, suppress_health_check=SLOW, derandomize=True)
@given(valid_designs(), st.floats(min_value=0.5, max_value=30.0))
def test_fast_agrees_with_reference_fixed_cc(design, cc):
    d = design.with_changes({"contact.damping": cc})
    rf = pl.solve(d, "fast", shoot=False)
    rr = pl.solve(d, "reference", shoot=False)
    assert rf.status == rr.status
    if rf.status != "ok":
        # penetrated, stopped, or no periodic cycle within max_periods (irregular motion, where
        # round-off differences grow): there is no steady cycle whose averages could agree
        return
    assert rf.stat(pl.Stats.PERIODS) == rr.stat(pl.Stats.PERIODS) and rf.stat(pl.Stats.CYCLE) == rr.stat(pl.Stats.CYCLE)
    a, b = rf.scalars, rr.scalars
    for k in KEYS:
        assert _rel(a[k], b[k]) < 1e-6 or abs(a[k] - b[k]) < 1e-12 * max(1.0, abs(b[k])), k


@settings(max_examples=4, deadline=None, suppress_health_check=SLOW, derandomize=True)
@given(valid_designs())
def test_contact_rule_agrees_with_reference(design):
    # shooting (fast) and marching (reference) stop at the same steady tolerance, each within it
    # of the cycle: compare at a tolerance tight enough for the 1e-6 agreement asked for
    # both engines run the same rule; the runs' depths agree to the integration's tolerance, so
    # the secant's C_c agree to about that (and always within the rule's precision)
    design = design.with_changes({"solver.steady_tolerance": 1e-9})
    rr = magswim.simulate(design, engine="reference")
    rf = magswim.simulate(design, engine="fast")
    assert rf.status == rr.status
    if rr.status == "failed":
        assert "contact.damping" in rr.message and "contact.damping" in rf.message
        return
    prec = design.contact.damping_precision
    assert _rel(rf.contact_damping_Ns_per_m, rr.contact_damping_Ns_per_m) < prec
    if rf.solver["contact_rule_solves"] == rr.solver["contact_rule_solves"]:
        assert _rel(rf.contact_damping_Ns_per_m, rr.contact_damping_Ns_per_m) < 1e-5
        if rr.ok:
            for k in KEYS:
                assert _rel(rf.scalars[k], rr.scalars[k]) < 1e-5 or abs(rf.scalars[k] - rr.scalars[k]) < 1e-15, k


@settings(max_examples=200, deadline=None, suppress_health_check=SLOW)
@given(valid_designs())
def test_compiled_batch_equals_python_driven_fast_path(design):
    d = design.with_changes({"solver.engine": "fast"})
    ds = simulate_many([d], n_workers=1)
    r = magswim.simulate(d)
    assert ds.status.values[0] == r.status
    for k in SCALARS:
        a = float(ds[k].values[0])
        b = float(r.scalars[k]) if k in r.scalars else np.nan
        assert (np.isnan(a) and np.isnan(b)) or abs(a - b) <= 1e-12 * max(abs(b), 1e-300) + 1e-300, k
    if r.ok:
        # energy balance over the averaging window: magnetic work - (fluid + contact dissipation)
        # = change of the flap's kinetic + elastic energy between the window's ends (zero on an
        # exact cycle; the cycle repeats only to solver.steady_tolerance, which matters for
        # weakly damped designs storing much more energy than they dissipate per period)
        ts = r.timeseries
        der = d.derived
        z, zd = ts["z"].values, ts["zdot"].values
        t = ts["time"].values
        e_mech = lambda i: 0.5 * der.equivalent_mass * zd[i] ** 2 + 0.5 * der.stiffness * (z[i] - der.rest_position) ** 2
        per_rev = 1.0 / d.drive.frequency / (t[-1] - t[0])
        w = r.magnetic_work_per_revolution_J
        gap = w - r.flap_dissipation_per_revolution_J
        # the running integrals carry atol = rtol * k_b z0^2 per step (engine._common.state_scales):
        # allow that absolute error over the window's steps, for designs whose work is tiny
        atol_energy = d.solver.rtol * der.stiffness * der.rest_position**2
        bound = 1e-6 * abs(w) + r.solver["nsteps"] * atol_energy * per_rev
        assert abs(gap - (e_mech(-1) - e_mech(0)) * per_rev) <= bound
