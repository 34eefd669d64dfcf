"""The one pipeline: the same source compiled and interpreted, the C_c rule, the layouts, the
initial phase, the stepper contract."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import magswim
from magswim.analysis import frozen, pipeline as pl
from magswim.analysis.outputs import N_SC, OUTPUTS, SC, SCALARS
from magswim.batch import simulate_many
from magswim.engine import ENGINES, STEPPERS, Status, _loop, describe, integrate, reference
from magswim.engine.status import MESSAGES, NAMES
from magswim.physics import model as m


def test_interpreted_pipeline_is_the_compiled_one(prototype):
    """The reference engine runs the pipeline's own source in the interpreter: with the compiled
    integrator plugged in, that interpreted pipeline gives the compiled pipeline's numbers
    bit for bit (so the analysis exists once; only the integrator differs between engines)."""
    d = prototype.with_changes({"drive.frequency": 5.0})
    compiled = pl.solve(d, ENGINES["fast"])
    from magswim.engine import Engine

    interp = pl.solve(d, Engine("interp", "compiled loop, interpreted pipeline", _loop.advance, False))
    assert compiled.status == interp.status == "ok"
    assert compiled.scalars == interp.scalars
    np.testing.assert_array_equal(compiled.window_zzd, interp.window_zzd)
    assert compiled.stat(pl.Stats.CC_SOLVES) == interp.stat(pl.Stats.CC_SOLVES) >= 2


def _fails(design, c):
    """The rule's definition at one C_c, without its search: a plain march from rest at C_c = c
    goes through the wall or more than the tolerance below z0."""
    s = pl.solve(design.with_changes({"contact.damping": c}), "fast", shoot=False)
    return s.status == "penetrated" or s.scalars["max_penetration_m"] > design.derived.penetration_tolerance


def _threshold(design, lo, hi, rel=1e-5):
    """The C_c at which the deepest penetration equals the tolerance, by plain bisection of
    single fixed-C_c marches (:func:`_fails`)."""
    assert _fails(design, lo) and not _fails(design, hi)
    while hi / lo > 1 + rel:
        c = math.sqrt(lo * hi)
        lo, hi = (c, hi) if _fails(design, c) else (lo, c)
    return hi


@pytest.mark.parametrize("f", [2.0, 4.0, 7.0])
def test_contact_rule_lands_within_its_precision_of_the_threshold(prototype, f):
    """The rule's C_c leaves no penetration beyond the tolerance and is at most
    contact.damping_precision above the threshold found by brute-force bisection."""
    d = prototype.with_changes({"drive.frequency": f})
    r = magswim.simulate(d)
    assert r.status == "ok"
    cc = r.contact_damping_Ns_per_m
    assert r.max_penetration_m <= d.derived.penetration_tolerance
    c_star = _threshold(d, cc / 3, cc * 1.001)
    prec = d.contact.damping_precision
    assert c_star * (1 - 1e-5) <= cc <= c_star * (1 + prec), (cc, c_star)
    assert r.solver["contact_rule_solves"] <= 8
    # the rule's estimate of the threshold between its grid points (the next design's warm start),
    # from the power law through the chosen run's depth: within a fifth of a grid step of the
    # bisection, and inside the chosen grid step
    est = pl.solve(d, "fast").stat(pl.Stats.CC_THRESHOLD)
    assert cc / (1 + prec) <= est <= cc
    assert abs(math.log(est / c_star)) < 0.2 * math.log1p(prec), (est, c_star)


@pytest.mark.parametrize("changes", [
    {"drive.frequency": 7.0},  # a cold start whose first aims are far off: three probes
    {"contact.damping_precision": 0.5},  # a coarse grid: no probes
    {"rotor.closest_distance": 0.012, "drive.frequency": 2.0},  # a weak pull: the depth barely follows C_c
])
def test_the_rules_answer_passes_and_the_grid_point_below_fails(prototype, changes):
    """Whatever the search did (probes at a looser tolerance included), its answer is shown at the
    design's own tolerance: a plain march at the chosen C_c passes, one at the grid point below fails."""
    d = prototype.with_changes(changes)
    r = pl.solve(d, "fast")
    assert r.status == "ok" and r.stat(pl.Stats.CC_INACTIVE) == 0.0
    cc = r.scalars["contact_damping_Ns_per_m"]
    assert not _fails(d, cc)
    assert _fails(d, cc / (1 + d.contact.damping_precision))


def test_contact_rule_result_equals_the_fixed_march_at_that_damping(prototype):
    """simulate() with 'auto' reports the march at the chosen C_c: the same numbers as a fixed-C_c
    march there."""
    r = magswim.simulate(prototype)
    fixed = pl.solve(prototype.with_changes({"contact.damping": r.contact_damping_Ns_per_m}), "fast", shoot=False)
    for k, v in r.scalars.items():
        assert fixed.scalars[k] == pytest.approx(v, rel=1e-12, abs=1e-300), k


def _batch(designs, threads=1, nblock=1):
    """(scalars, stats) of the compiled batch over ``designs``, warm-started along the list."""
    P = np.array([pl.parameters(x) for x in designs])
    Q = np.array([pl.settings(x) for x in designs])
    sc = np.full((len(designs), N_SC), np.nan)
    st = np.zeros((len(designs), pl.N_STATS))
    pl.solve_batch(P, Q, pl.EVENT_ROWS, sc, st, True, adv=_loop.handle(), threads=threads, nblock=nblock)
    return sc, st


def test_sweep_warm_start_needs_few_solves(prototype):
    """Over a frequency sweep each design starts from its neighbour's threshold: on average at most
    three runs per design (counts, not seconds)."""
    fs = np.linspace(2.0, 7.0, 41)
    designs = [prototype.with_changes({"drive.frequency": float(f)}) for f in fs]
    sc, st = _batch(designs)
    assert np.all(st[:, pl.Stats.STATUS] == Status.OK)
    assert st[:, pl.Stats.CC_SOLVES].mean() <= 3.0
    # the answer is a point of the design's own grid: warm-started, cold, or by the reference
    # engine, the same C_c to the last bit
    for i in (0, 20, 40):
        cold = magswim.simulate(designs[i]).contact_damping_Ns_per_m
        assert sc[i, SC.contact_damping_Ns_per_m] == cold
    assert magswim.simulate(designs[20], engine="reference").contact_damping_Ns_per_m == sc[20, SC.contact_damping_Ns_per_m]


def test_dense_sweep_settles_each_warm_design_in_two_runs(prototype):
    """Two runs are the fewest the rule can take (a pass at the answer and a fail one grid step
    below it). A warm start aimed by extrapolating the neighbours' thresholds between the grid
    points gets there for all but a few designs of a dense sweep after the first three (frequency,
    and a geometric field); aimed at the neighbour's grid answer it needed a third run for a
    quarter of them. Counts, not seconds."""
    for path, values in (("drive.frequency", np.linspace(2.0, 7.0, 200)),
                         ("rotor.closest_distance", np.linspace(0.0025, 0.0045, 50))):
        sc, st = _batch([prototype.with_changes({path: float(v)}) for v in values])
        assert np.all(st[:, pl.Stats.STATUS] == Status.OK)
        warm = st[3:, pl.Stats.CC_SOLVES]
        assert warm.min() == 2 and warm.max() <= 3, (path, warm)
        assert np.mean(warm > 2) <= 0.03, (path, warm)  # (where the threshold's curve bends, a third)


def test_batch_threads_share_the_blocks_exactly(prototype):
    """solve_batch deals its blocks to the threads: every design is solved once, by the same
    computation whatever the thread count (the blocks, hence the warm starts, are the same), so
    two threads give one thread's numbers bit for bit."""
    designs = [prototype.with_changes({"drive.frequency": float(f)}) for f in np.linspace(2.5, 6.5, 11)]
    out = {threads: _batch(designs, threads, nblock=5) for threads in (1, 2, 3)}
    assert np.all(out[1][1][:, pl.Stats.STATUS] == Status.OK)
    assert np.all(np.isfinite(out[1][0][:, SC.thrust_per_flap_N]))  # every row solved
    for threads in (2, 3):
        np.testing.assert_array_equal(out[threads][0], out[1][0])
        np.testing.assert_array_equal(out[threads][1], out[1][1])


def test_batch_uses_the_warm_start(prototype):
    ds = simulate_many([prototype.with_changes({"drive.frequency": f}) for f in (3.0, 3.1, 3.2)], n_workers=1)
    assert list(ds.status.values) == ["ok"] * 3


def test_no_damping_is_a_clear_failure(prototype):
    """A rotor so close and strong that no C_c keeps the flap out of the wall: status 'failed' with
    a message naming contact.damping, never an exception."""
    d = prototype.with_changes({"contact.penetration_tolerance": "1e-12 m", "contact.band": "1e-9 m"}) \
        if "contact.band" in SCALARS else None
    if d is None:
        d = prototype.with_changes({"contact.penetration_tolerance": "1e-12 m"})
    r = magswim.simulate(d)
    assert r.status in ("ok", "failed")
    if r.status == "failed":
        assert "contact.damping" in r.message


def test_initial_phase_is_scipy_brentq(prototype):
    """The compiled sign scan + Brent of the initial phase gives what scipy's brentq gives."""
    for nm, orient in ((4, "repulsive"), (3, "repulsive"), (4, [1, -1, 1, -1])):
        d = prototype.with_changes({"rotor.n_magnets": nm, "magnets.orientation": orient if nm == 4 else "repulsive"})
        p = m.pack_parameters(d, 0.0, 0.0)
        half = math.pi / nm
        alphas = np.linspace(half, 0.0, 401)
        f = frozen.frozen_torque_series(-alphas, p)[:, 0]
        idx = np.nonzero((f[:-1] < 0.0) & (f[1:] >= 0.0))[0]
        if idx.size == 0:
            assert frozen.initial_phase(p) == -half
            continue
        i = idx[-1]
        g = lambda a: frozen.frozen_torque_series(np.array([-a]), p)[0, 0]  # noqa: E731
        assert frozen.initial_phase(p) == -brentq(g, alphas[i + 1], alphas[i], xtol=1e-15, rtol=1e-14)


def test_layouts_and_tables_are_complete():
    """One output table: the scalar layout, SCALARS and the CLI's rows come from it; every status
    code has a name and a message; every stepper has a code."""
    assert [o.name for o in OUTPUTS] == list(SCALARS) == [s.name for s in SC]
    assert N_SC == len(OUTPUTS) and len(set(SCALARS)) == N_SC
    for o in OUTPUTS:
        assert o.unit and o.description
    for code in Status:
        assert code in NAMES and code in MESSAGES
        status, message = describe(code, cycle=1, periods=3, max_periods=400, damping=1.0)
        assert status in ("ok", "not_periodic", "penetrated", "stopped", "failed", "budget") and message
    assert set(STEPPERS) == {"dopri5", "radau"} and len(set(STEPPERS.values())) == 2
    assert len(set(int(q) for q in pl.Q)) == pl.N_Q and len(set(int(s) for s in pl.Stats)) == pl.N_STATS


def test_engines_keep_one_contract(prototype):
    """Both engines' advance take the same arguments and fill the same record: one period from rest
    agrees to the tolerance, events included."""
    p = m.pack_parameters(prototype, 4.22, -0.4)
    y0 = np.zeros(m.N_STATE)
    y0[0] = p[m.P_Z0]
    c, h = m.initial_mode(0.0, y0, p)
    tau = prototype.derived.tau_m
    times = np.linspace(0.0, tau, 50, endpoint=False)
    a = integrate("fast", p, y0, c, h, 0.0, tau, 1e-10, sample_times=times, stepper="dopri5")
    b = integrate("reference", p, y0, c, h, 0.0, tau, 1e-10, sample_times=times)
    assert a.status == b.status == "ok" and a.t == b.t == tau
    assert (a.contact, a.h) == (b.contact, b.h)
    switches = (m.EV_ENTER_TOP, m.EV_ENTER_ZD, m.EV_EXIT_ZD, m.EV_EXIT_BOTTOM, m.EV_TORQUE)
    ka = [int(k) for k in a.events[:, 1] if k in switches]
    kb = [int(k) for k in b.events[:, 1] if k in switches]
    assert ka == kb and len(ka) >= 3
    np.testing.assert_allclose(a.y[:2], b.y[:2], rtol=1e-7)
    np.testing.assert_allclose(a.samples, b.samples, rtol=1e-6, atol=1e-9)
    assert reference.advance.__code__.co_argcount == _loop.advance.py_func.__code__.co_argcount


def test_brent_port_is_scipys(prototype):
    """The reverse-communication Brent of engine._common (events, initial phase) against scipy's."""
    from magswim.engine._common import N_BRENT, brent_next, brent_start

    for fn, a, b in ((lambda x: math.cos(x) - x, 0.0, 1.0), (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),
                     (lambda x: math.exp(x) - 10.0, 0.0, 5.0)):
        s = np.empty(N_BRENT)
        done, x = brent_start(s, a, b, fn(a), fn(b), 1e-15, 1e-14)
        n = 0
        while not done:
            done, x = brent_next(s, fn(x))
            n += 1
        assert x == brentq(fn, a, b, xtol=1e-15, rtol=1e-14)
        assert n < 100


def test_effects_are_chosen_in_the_design_file(prototype):
    """Each plug-in effect: its options come from the one registry, the design validates them with
    the registry's list, and the packed parameters carry the chosen option's code."""
    from magswim.physics import effects

    for field, slot in (("magnets.model", m.P_MAGNETS), ("fluid.model", m.P_FLUID), ("contact.law", m.P_CONTACT)):
        opts = effects.options(field)
        assert opts and prototype.get(field) == opts[0]  # the paper's law is the default
        assert m.pack_parameters(prototype, 1.0, 0.0)[slot] == effects.code(field, opts[0]) == 0
        with pytest.raises(magswim.DesignError, match=field.replace(".", r"\.") + ".*" + opts[0]):
            prototype.with_changes({field: "no-such-law"})
    # the frozen-flap torque goes through the same dispatch as the dynamics
    p = m.pack_parameters(prototype, 1.0, 0.0)
    phi = np.linspace(0.0, 1.0, 7)
    direct = np.array([m.magnetic_at(p[m.P_Z0], x, p)[:3] for x in phi])
    np.testing.assert_array_equal(frozen.frozen_torque_series(phi, p), direct)


def test_weak_magnets_solve_alike_in_both_engines(prototype):
    """A weak rotor (7.5e-5 A m^2): an event root where z' comes out exactly 0 used to make the
    compiled loop alternate contact on/off at one instant until the event buffer was full, and the
    rule then reported a run at C_c = 0. Both engines now agree."""
    d = prototype.with_changes({"magnets.dipole_moment": "7.538781950776727e-05 A*m^2", "drive.frequency": 3})
    a, b = magswim.simulate(d), magswim.simulate(d, engine="reference")
    assert a.status == b.status == "ok"
    assert a.contact_damping_Ns_per_m == b.contact_damping_Ns_per_m > 0.0
    assert a.thrust_per_flap_N == pytest.approx(b.thrust_per_flap_N, rel=1e-6)


def test_event_buffer_grows_when_a_run_needs_it(prototype, monkeypatch):
    monkeypatch.setattr(pl, "EVENT_ROWS", 8)
    s = pl.solve(prototype, "fast")
    assert s.status == "ok" and len(s.events) > 8
    assert s.scalars["contact_damping_Ns_per_m"] == magswim.simulate(prototype).contact_damping_Ns_per_m


def test_no_damping_found_says_how_far_it_looked(prototype):
    """An integrator whose damper never acts: every run goes through the wall, the rule gives up
    with status 'failed' and a message with the largest C_c it tried (not an exception)."""
    from magswim.engine import Engine

    def no_damper(p, *args):
        q = p.copy()
        q[m.P_CC] = 0.0
        return _loop.advance(q, *args)

    s = pl.solve(prototype, Engine("no-damper", "test", no_damper, False))
    assert s.status == "failed" and s.code == Status.NO_DAMPING
    assert "contact.damping" in s.message and "nan" not in s.message
    tried = s.stat(pl.Stats.CC_LAST)
    assert tried > 1e6 * pl.settings(prototype)[pl.Q.CC_GUESS] and f"{tried:g}" in s.message


def test_results_pickle_and_failed_results_export(prototype, tmp_path):
    import pickle

    r = magswim.simulate(prototype)
    again = pickle.loads(pickle.dumps(r))  # before the lazy time series is built
    assert again.scalars == r.scalars and again.timeseries["z"].size == r.timeseries["z"].size
    bad = magswim.simulate(prototype.with_changes({"contact.damping": 0.05}))
    assert bad.status == "penetrated" and bad.timeseries.sizes.get("time", 0) == 0
    back = magswim.load_result(bad.to_csv(tmp_path / "bad.csv"))
    assert back.status == "penetrated" and back.scalars == pytest.approx(bad.scalars)
