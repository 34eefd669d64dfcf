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


# ------------------------------------------------------------------ varied fields as coordinates, ds.magswim
def test_varied_fields_are_coordinates_with_an_attribute_accessor(prototype, tmp_path):
    import xarray as xr

    base = prototype.with_changes({"solver.engine": "fast", "contact.damping": 4.22})
    designs = [base.with_changes({"drive.frequency": 4.0, "name": "a"}),
               base.with_changes({"drive.frequency": 5.0, "contact.damping": 3.0, "name": "b"})]
    ds = simulate_many(designs, n_workers=1)
    assert ds["drive.frequency"].dims == ("design",) and "drive.frequency" in ds.coords
    assert ds["drive.frequency"].values.tolist() == [4.0, 5.0] and ds["drive.frequency"].attrs["units"] == "Hz"
    assert ds["contact.damping"].values.tolist() == [4.22, 3.0]
    assert ds["design_name"].values.tolist() == ["a", "b"]
    assert "flap.length" not in ds.coords  # only what differs
    assert ds["frequency_Hz"].values.tolist() == ds["drive.frequency"].values.tolist()
    # the accessor: same objects as the dotted names, names that work as attributes
    xr.testing.assert_identical(ds.magswim.drive_frequency, ds["drive.frequency"])
    xr.testing.assert_identical(ds.magswim["drive.frequency"], ds["drive.frequency"])
    xr.testing.assert_identical(ds.magswim["contact_damping"], ds["contact.damping"])
    xr.testing.assert_identical(ds.magswim.thrust_per_flap_N, ds["thrust_per_flap_N"])
    assert ds.magswim.varied == ("drive.frequency", "contact.damping")
    assert {"drive_frequency", "contact_damping", "thrust_total_N", "status"} <= set(dir(ds.magswim))
    with pytest.raises(AttributeError, match="drive_frequency"):
        ds.magswim.drive_freq
    with pytest.raises(KeyError, match="ds.magswim.names"):
        ds.magswim["nothing.here"]
    # the variables are unchanged and the Dataset still writes and reads back
    assert set(SCALARS) | {"status", "message", "motor_stalled", "over_max_frequency", "torque_over_stall",
                           "warnings"} == set(ds.data_vars)
    ds.to_netcdf(tmp_path / "b.nc")
    back = xr.load_dataset(tmp_path / "b.nc")
    assert back["drive.frequency"].values.tolist() == [4.0, 5.0] and "drive.frequency" in back.coords


def test_varied_fields_of_other_kinds():
    from magswim import Design
    from magswim.batch import results_to_dataset, varied_fields

    a = Design()
    designs = [a, a.with_changes({"solver.engine": "reference", "body.n_flaps": 3, "contact.damping": 2.0})]
    assert set(varied_fields(designs)) == {"solver.engine", "body.n_flaps", "contact.damping"}
    assert varied_fields(designs[:1]) == {} and varied_fields([a, a]) == {}
    ds = results_to_dataset([({}, "failed", "x"), ({}, "failed", "y")], designs)
    assert ds["solver.engine"].values.tolist() == ["fast", "reference"]
    assert ds["body.n_flaps"].dtype.kind == "i" and ds["body.n_flaps"].values.tolist() == [a.body.n_flaps, 3]
    assert ds["contact.damping"].values.tolist() == [str(a.contact.damping), "2.0"]  # 'auto' and a number: text
    assert ds.magswim.body_n_flaps.values.tolist() == [a.body.n_flaps, 3]


def test_a_block_shares_the_magnet_analyses_only_between_designs_with_the_same_magnets(prototype):
    """In a batch, the frozen-flap values and the initial phase are worked out once for designs
    that differ only in frequency, C_c or phase (pipeline.Static), and afresh where the magnets
    change in between: every design gets exactly the values it gets alone, whatever its neighbour."""
    base = prototype.with_changes({"contact.damping": 4.22})
    designs = [base.with_changes({"drive.frequency": 3.0}), base.with_changes({"drive.frequency": 4.0}),
               base.with_changes({"drive.frequency": 4.0, "magnets.dipole_moment": 0.0075}),
               base.with_changes({"drive.frequency": 5.0, "magnets.dipole_moment": 0.0075}),
               base.with_changes({"drive.frequency": 5.5, "body.n_flaps": 3}),
               base.with_changes({"drive.frequency": 6.0})]
    ds = simulate_many(designs, n_workers=1)  # one block: each design follows the one before
    keys = ("initial_phase_rad", "energy_per_revolution_frozen_per_flap_J", "peak_torque_frozen_Nm",
            "peak_absorbed_power_frozen_W", "energy_per_revolution_frozen_robot_J", "peak_torque_frozen_robot_Nm")
    alone = [magswim.simulate(d).scalars for d in designs]
    for i, sc in enumerate(alone):
        for k in keys:
            assert float(ds[k].values[i]) == sc[k], (i, k)
    # the weaker magnets change the frozen energy, and three flaps out of phase the robot's
    assert alone[2]["energy_per_revolution_frozen_per_flap_J"] < 0.8 * alone[1]["energy_per_revolution_frozen_per_flap_J"]
    assert alone[4]["energy_per_revolution_frozen_robot_J"] != 3 * alone[4]["energy_per_revolution_frozen_per_flap_J"]
    # and the peak power follows the frequency with the same peak torque
    assert alone[1]["peak_absorbed_power_frozen_W"] == pytest.approx(
        alone[0]["peak_absorbed_power_frozen_W"] * 4.0 / 3.0, rel=1e-12)


def test_the_batch_warnings_are_each_designs_own(prototype):
    """The batch's warning text and flags are those of limits.warnings_of / motor_check on each
    design alone (the batch looks up shared design sections once)."""
    from magswim.analysis import limits

    base = prototype.with_changes({"contact.damping": 4.22})
    designs = [base.with_changes({"drive.frequency": f}) for f in (2.0, 4.0, 9.5)]
    designs.append(base.with_changes({"drive.stall_torque": 2e-5, "flap.youngs_modulus": 9e6}))
    ds = simulate_many(designs, n_workers=2)
    for i, d in enumerate(designs):
        r = magswim.simulate(d)
        assert str(ds["warnings"].values[i]) == " | ".join(limits.warnings_of(d, r)), i
        for k, v in limits.flags(limits.motor_check(d, r)).items():
            assert int(ds[k].values[i]) == v, (i, k)
    assert int(ds["over_max_frequency"].values[2]) == 1 and int(ds["motor_stalled"].values[3]) == 1
