"""simulate_many: the compiled batch gives simulate()'s scalars, per-design status, progress."""

import numpy as np
import pytest

import magswim
from magswim.analysis.outputs import SCALARS
from magswim.batch import simulate_many


def _designs(prototype, engine="fast"):
    base = prototype.with_changes({"solver.engine": engine})
    return [
        base.with_changes({"contact.damping": 4.22}),
        base.with_changes({"drive.frequency": 6.0, "contact.damping": 3.0}),
        base.with_changes({"drive.frequency": 2.5}),  # C_c by the paper's rule
        base.with_changes({"body.n_flaps": 3, "contact.damping": 5.0}),  # robot energy: non-trivial flap phases
        base.with_changes({"magnets.orientation": [1, -1, 1, -1], "contact.damping": 60.0}),
    ]


@pytest.mark.parametrize("stepper", ["radau", "dopri5"])
def test_batch_scalars_equal_simulate(prototype, stepper):
    """Either contact stepper (solver.contact_stepper) is honoured alike by the batch and simulate()."""
    designs = [d.with_changes({"solver.contact_stepper": stepper}) for d in _designs(prototype)]
    ds = simulate_many(designs, n_workers=2)
    assert set(SCALARS) <= set(ds.data_vars) and ds.sizes["design"] == len(designs)
    for i, d in enumerate(designs):
        r = magswim.simulate(d)
        assert ds.status.values[i] == r.status == "ok"
        for k in SCALARS:
            a, b = float(ds[k].values[i]), float(r.scalars[k])
            assert a == pytest.approx(b, rel=1e-12, abs=1e-300), (i, k)


def test_batch_equals_reference_engine(prototype):
    """The compiled batch against the old per-design reference path (a subset: the reference is slow)."""
    fast = _designs(prototype)[:2] + [_designs(prototype)[3]]
    ref = [d.with_changes({"solver.engine": "reference"}) for d in fast]
    a = simulate_many(fast, n_workers=1)
    b = simulate_many(ref, n_workers=1)
    for k in ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "energy_per_revolution_robot_J",
              "peak_torque_moving_Nm", "beats_per_minute"):
        np.testing.assert_allclose(a[k].values, b[k].values, rtol=1e-6)
    assert list(a.status.values) == list(b.status.values)


def test_one_failing_design_does_not_sink_the_batch(prototype):
    good = prototype.with_changes({"solver.engine": "fast", "contact.damping": 4.22})
    bad = good.with_changes({"contact.damping": 0.05})  # goes through the wall
    ds = simulate_many([good, bad, good], n_workers=2)
    assert list(ds.status.values) == ["ok", "penetrated", "ok"]
    assert "contact.damping" in ds.message.values[1]
    assert np.isnan(ds.thrust_per_flap_N.values[1]) and np.isfinite(ds.thrust_per_flap_N.values[0])
    assert ds.contact_damping_Ns_per_m.values[1] == 0.05
    assert ds.thrust_per_flap_N.values[0] == ds.thrust_per_flap_N.values[2]


def test_serial_equals_parallel_and_progress(prototype):
    designs = [prototype.with_changes({"solver.engine": "fast", "contact.damping": 4.22, "drive.frequency": f})
               for f in np.linspace(3.0, 6.0, 9)]
    seen = []
    a = simulate_many(designs, n_workers=2, progress=seen.append)
    b = simulate_many(designs, n_workers=1)
    assert seen and seen == sorted(seen) and seen[-1] == len(designs)
    for k in SCALARS:
        np.testing.assert_array_equal(a[k].values, b[k].values)


def test_mixed_engines_in_one_batch(prototype):
    d = prototype.with_changes({"contact.damping": 4.22})
    ds = simulate_many([d.with_changes({"solver.engine": "fast"}), d.with_changes({"solver.engine": "reference"})], n_workers=1)
    assert list(ds.status.values) == ["ok", "ok"]
    assert ds.thrust_per_flap_N.values[0] == pytest.approx(ds.thrust_per_flap_N.values[1], rel=1e-6)


def test_empty_batch():
    ds = simulate_many([])
    assert ds.sizes["design"] == 0


def test_contact_stepper_selects_the_step_sequence(prototype):
    """'dopri5' is scipy's RK45 step for step (the reference's step count); 'radau' takes fewer steps."""
    d = prototype.with_changes({"contact.damping": 4.22})
    ref = magswim.simulate(d, engine="reference")
    dp = magswim.simulate(d.with_changes({"solver.contact_stepper": "dopri5"}))
    ra = magswim.simulate(d.with_changes({"solver.contact_stepper": "radau"}))
    assert dp.solver["nsteps"] == ref.solver["nsteps"]
    assert ra.solver["nsteps"] < 0.7 * ref.solver["nsteps"]
    assert "Radau" in ra.solver["method"] and "Radau" not in dp.solver["method"]
