"""Whole-model physics: energy balance, convergence, periodicity, beats, thrust."""

import math

import numpy as np
from scipy.integrate import trapezoid
import pytest

import magswim
from magswim.analysis.frozen import frozen_robot_energy, frozen_torque_series
from magswim.physics import model


def _sim(design, **changes):
    changes.setdefault("solver.engine", "reference")
    return magswim.simulate(design.with_changes(changes))


def test_energy_balance_over_a_steady_period(prototype_result):
    """Mean magnetic power into the flap = fluid + contact dissipation; with the complete
    torque the motor's net work per period equals it too; the paper's torque does not."""
    s = prototype_result.scalars
    w_mag = s["magnetic_work_per_revolution_J"]
    diss = s["flap_dissipation_per_revolution_J"]
    motor = s["motor_work_per_revolution_per_flap_J"]
    assert w_mag > 0 and diss > 0
    assert diss == pytest.approx(w_mag, rel=1e-6)
    assert motor == pytest.approx(w_mag, rel=1e-6)
    assert abs(s["motor_work_per_revolution_paper_torque_per_flap_J"] - motor) > 0.05 * motor


def test_energy_balance_from_samples_independently(prototype_result):
    """The same balance from the sampled time series (trapezoid rule), not from the integrals."""
    ts = prototype_result.timeseries
    t = ts["time"].values
    zd = ts["zdot"].values
    work = trapezoid(ts["F_m"].values * zd, t)
    fluid = trapezoid(-ts["F_f"].values * zd, t)
    f = prototype_result.design.drive.frequency
    per_rev = 1 / f / (t[-1] - t[0])
    s = prototype_result.scalars
    assert work * per_rev == pytest.approx(s["magnetic_work_per_revolution_J"], rel=5e-3)
    # the fluid part is smooth enough for the samples (the contact impact lasts ~ m/C_c, shorter than a sample)
    expected_fluid = s["flap_dissipation_per_revolution_J"] - s["contact_dissipation_per_revolution_J"]
    assert fluid * per_rev == pytest.approx(expected_fluid, rel=5e-3)


def test_absorbed_energy_bounds(prototype_result):
    s = prototype_result.scalars
    # the spindle absorbs at least the net work of eq. (10) and at most the positive part over a period
    assert s["energy_per_revolution_per_flap_J"] >= s["motor_work_per_revolution_paper_torque_per_flap_J"] * (1 - 1e-9)
    assert s["energy_per_revolution_robot_J"] == pytest.approx(4 * s["energy_per_revolution_per_flap_J"], rel=1e-12)


def test_outputs_converge_as_rtol_tightens(prototype):
    d = prototype.with_changes({"contact.damping": "4.3 N*s/m"})
    keys = ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "peak_torque_moving_Nm", "amplitude_m")
    res = {rtol: _sim(d, **{"solver.rtol": rtol}).scalars for rtol in (1e-5, 1e-7, 1e-9, 1e-11)}
    for k in keys:
        errs = [abs(res[r][k] - res[1e-11][k]) / abs(res[1e-11][k]) for r in (1e-5, 1e-7, 1e-9)]
        assert errs[2] < 1e-6, (k, errs)
        assert errs[2] <= errs[0], (k, errs)
        assert errs[0] < 1e-2, (k, errs)


@pytest.mark.parametrize("n_magnets", [2, 3])
def test_response_is_periodic_in_one_over_nm_f(prototype, n_magnets):
    r = _sim(prototype, **{"rotor.n_magnets": n_magnets, "drive.frequency": 3.0, "solver.average_cycles": 2,
                           "magnets.orientation": "repulsive"})
    assert r.ok
    assert r.cycle_periods == 1
    n = r.design.solver.samples_per_period
    z = r.timeseries["z"].values
    tau = 1 / (n_magnets * 3.0)
    assert r.timeseries["time"].values[n] - r.timeseries["time"].values[0] == pytest.approx(tau, rel=1e-12)
    np.testing.assert_allclose(z[:n], z[n:2 * n], rtol=0, atol=1e-6 * (z.max() - z.min()))


@pytest.mark.parametrize("n_magnets, f", [(4, 2.0), (4, 3.0), (2, 2.5), (3, 2.0)])
def test_beats_per_minute_is_60_nm_f_at_low_frequency(prototype, n_magnets, f):
    r = _sim(prototype, **{"rotor.n_magnets": n_magnets, "drive.frequency": f})
    assert r.beats_per_minute == pytest.approx(60 * n_magnets * f, rel=1e-12)


def test_beats_stop_at_high_frequency(prototype):
    """Paper Sec. V-A: the model predicts the end of wall contacts between 7 and 8 Hz."""
    low = _sim(prototype, **{"drive.frequency": 7.0})
    high = _sim(prototype, **{"drive.frequency": 8.0})
    assert low.beats_per_minute == pytest.approx(60 * 4 * 7.0)
    assert high.beats_per_minute < 0.5 * 60 * 4 * 8.0


def test_no_penetration_beyond_tolerance_with_the_rule(prototype_result):
    tol = prototype_result.design.derived.penetration_tolerance
    assert prototype_result.max_penetration_m <= tol
    # and the rule is tight: 10% less damping penetrates further than the tolerance
    cc = prototype_result.contact_damping_Ns_per_m
    lower = _sim(prototype_result.design, **{"contact.damping": 0.9 * cc})
    assert lower.status == "penetrated" or lower.max_penetration_m > tol


def test_a_flap_pushed_into_the_wall_from_rest_is_in_contact_from_the_start(prototype):
    """Eq. (8): chi = 1 where z' < 0 in the band. A flap at rest at z0 whose net force points into
    the wall moves inward at once, so it starts in contact; no event could see its z' turn, since
    z' = 0 at the start. Before, such a flap fell through the wall undamped and on towards the
    rotor magnets, where a 0.1 mm band made the integration chatter until its budget ran out."""
    y0 = np.zeros(model.N_STATE)
    at_40 = prototype.with_changes({"drive.initial_phase": "40 deg"})
    p = model.pack_parameters(at_40, 4.22, math.radians(40))
    y0[0] = p[model.P_Z0]
    assert model.magnetic(p[model.P_Z0], 0.0, p)[0] < 0  # the rotor pulls the flap into the wall
    assert model.initial_mode(0.0, y0, p)[0] == 1
    p_out = model.pack_parameters(at_40, 4.22, math.radians(0))  # phase 0: pushed away from the wall
    assert model.magnetic(p_out[model.P_Z0], 0.0, p_out)[0] > 0
    assert model.initial_mode(0.0, y0, p_out)[0] == 0
    # the automatic phase starts where F_m(z0) crosses zero from attraction to repulsion: the force
    # there is round-off of either sign, and the drive turns it outward just after: no contact,
    # also for thin flaps and thin bands, where k_b delta_c is far below the prototype's
    from magswim.analysis.frozen import initial_phase

    for changes in ({}, {"flap.thickness": "0.3 mm", "magnets.thickness": "0.25 mm", "contact.band": "0.01 mm",
                         "flap.youngs_modulus": "0.5 MPa", "magnets.dipole_moment": "5e-3 A*m^2"}):
        d = prototype.with_changes(changes)
        p_auto = model.pack_parameters(d, 4.22, 0.0)
        p_auto[model.P_PHI0] = initial_phase(p_auto)
        y0[0] = p_auto[model.P_Z0]
        assert abs(model.magnetic(p_auto[model.P_Z0], 0.0, p_auto)[0]) < 1e-12
        assert model.initial_mode(0.0, y0, p_auto)[0] == 0
    # where F_m(z0) never changes sign (alternating rotor magnets far away), the automatic phase
    # falls back to -pi/N_m, where it pulls the flap in: in contact from the start
    far = prototype.with_changes({"magnets.orientation": [-1, -1, 1, 1], "rotor.closest_distance": "10 mm"})
    p_far = model.pack_parameters(far, 4.22, 0.0)
    p_far[model.P_PHI0] = initial_phase(p_far)
    y0[0] = p_far[model.P_Z0]
    assert p_far[model.P_PHI0] == pytest.approx(-math.pi / 4) and model.magnetic(p_far[model.P_Z0], 0.0, p_far)[0] < 0
    assert model.initial_mode(0.0, y0, p_far)[0] == 1
    # the run the user trial found (before: 874,140 steps and the budget spent in period 1): the
    # rule now finds a C_c that holds the flap at the wall, in a few thousand steps like its neighbours
    band = at_40.with_changes({"contact.band": "0.1 mm"})
    for engine in ("fast", "reference"):
        res = magswim.simulate(band, engine=engine)
        assert res.status == "ok", res.message
        assert res.max_penetration_m <= band.derived.penetration_tolerance
        assert res.solver["nsteps"] < 20_000
    # started in contact, the flap needs far more damping than from the automatic phase, where it
    # first swings out and returns to the wall with the drive
    auto_band = magswim.simulate(prototype.with_changes({"contact.band": "0.1 mm"}))
    assert res.contact_damping_Ns_per_m > 3 * auto_band.contact_damping_Ns_per_m


def test_lighthill_sign_option(prototype):
    """Printed eq. (9) minus Lighthill's form = m_v <v_n^2 cos(theta)> > 0; for small slopes
    Lighthill's reduces to 1/2 m_v <zeta_T'^2>."""
    d = prototype.with_changes({"contact.damping": "4.3 N*s/m"})
    printed = _sim(d)
    light = _sim(d, **{"thrust.sign": "lighthill"})
    ts = printed.timeseries
    v, s = ts["tip_velocity"].values, ts["tip_slope"].values
    c = 1 / np.sqrt(1 + s * s)
    t = ts["time"].values
    mv = d.derived.virtual_mass
    diff = mv * trapezoid((v * c) ** 2 * c, t) / (t[-1] - t[0])
    assert printed.thrust_per_flap_N - light.thrust_per_flap_N == pytest.approx(diff, rel=5e-3)
    half = 0.5 * mv * trapezoid(v * v, t) / (t[-1] - t[0])
    # c - c^3/2 >= 1/2 on [0.6, 1] and <= sqrt(2/3)(1 - 1/3) = 0.544: within 9% of 1/2 m_v <v^2>
    assert half * (1 - 5e-3) <= light.thrust_per_flap_N <= 1.09 * half


def test_thrust_grows_with_frequency_below_the_transition(prototype):
    thrusts = [_sim(prototype, **{"drive.frequency": f}).thrust_total_N for f in (2.0, 3.5, 5.0)]
    assert thrusts[0] < thrusts[1] < thrusts[2]


def test_frozen_torque_below_stall_and_larger_than_moving(prototype_result):
    """Sec. III-C3: freezing the flap gives a conservative (larger) torque estimate."""
    s = prototype_result.scalars
    assert s["peak_torque_frozen_Nm"] > s["peak_torque_moving_Nm"]
    assert s["peak_torque_frozen_Nm"] < prototype_result.design.drive.stall_torque


def test_attractive_orientation_reverses_the_force(prototype):
    p_rep = model.pack_parameters(prototype, 1.0, 0.0)
    p_att = model.pack_parameters(prototype.with_changes({"magnets.orientation": "attractive"}), 1.0, 0.0)
    z = p_rep[model.P_Z0]
    for t in (0.0, 0.01, 0.02):
        assert model.magnetic(z, t, p_att)[0] == pytest.approx(-model.magnetic(z, t, p_rep)[0], rel=1e-12)


def test_frozen_robot_energy(prototype):
    """Four flaps in phase with four rotor magnets: the robot absorbs exactly 4x one flap. Out of
    phase (N_m = 2 with 4 flaps), the Heaviside of the summed torque absorbs less than the sum of
    the flaps' parts, and the summed torque of a conservative frozen system averages to zero."""
    from magswim.analysis.outputs import frozen_outputs

    p = model.pack_parameters(prototype, 1.0, 0.0)
    e_flap = frozen_outputs(p)[3]
    assert frozen_robot_energy(p, 4, e_flap) == 4 * e_flap
    d2 = prototype.with_changes({"rotor.n_magnets": 2})
    p2 = model.pack_parameters(d2, 1.0, 0.0)
    e2 = frozen_outputs(p2)[3]
    e_robot = frozen_robot_energy(p2, 4, e2)
    assert 0 < e_robot < 4 * e2
    n = 4000
    phi = (np.arange(n) + 0.5) * 2 * math.pi / n
    tot = sum(frozen_torque_series(phi - 2 * math.pi * j / 4, p2)[:, 1] for j in range(4))
    assert abs(tot.mean()) < 1e-9 * np.abs(tot).max()
    assert e_robot == pytest.approx(np.maximum(-tot, 0).sum() * 2 * math.pi / n, rel=1e-4)
