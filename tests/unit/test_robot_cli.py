"""`magswim swim` and the robot API's contract (magswim.robot): names, JSON, Dataset, errors."""

import json
import math
import warnings

import numpy as np
import pytest

import magswim
from magswim.robot import NUMBERS, SwimResult, swim, swim_many


def _cli(args):
    from typer.testing import CliRunner

    from magswim.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def test_swim_json_has_every_number_and_the_warnings(example_path):
    res = _cli(["swim", example_path, "--frequency", "4Hz", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert set(NUMBERS) <= set(d) and d["status"] == "ok" and d["frequency_Hz"] == 4.0
    assert d["speed_m_per_s"] > 0 and d["speed_body_lengths_per_s"] == pytest.approx(d["speed_m_per_s"] / 0.035)
    assert any("body.drag_coefficient is not set" in w for w in d["warnings"])


def _strict(text):
    """json.loads that rejects NaN and Infinity (not JSON)."""
    def reject(c):
        raise ValueError(c)

    return json.loads(text, parse_constant=reject)


def test_swim_json_is_strict_json_with_null_for_missing_numbers(example_path):
    res = _cli(["swim", example_path, "--frequency", "4Hz", "--json"])
    assert res.exit_code == 0, res.output
    d = _strict(res.stdout)
    assert d["recoil_mean_speed_m_per_s"] is None and d["recoil_speed_amplitude_m_per_s"] is None  # no --transient
    assert d["energetically_consistent"] is False  # C_D unset: the assumed 1 gives eq. (13) above 100 %
    assert any("NOT ENERGETICALLY CONSISTENT" in w for w in d["warnings"])


def test_swim_json_after_a_failed_solve_is_strict_json(over_budget):
    """Every number of a failed solve is NaN in SwimResult; the CLI's JSON writes null."""
    from magswim.cli_robot import _clean

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = swim(over_budget, frequency=4.0)
    assert r.status != "ok"
    d = _strict(json.dumps(_clean(r.to_dict()), allow_nan=False))
    assert d["speed_m_per_s"] is None and d["endurance_s"] is None and d["status"] == r.status


def test_swim_calibrates_from_a_measured_speed_and_warns(example_path):
    res = _cli(["swim", example_path, "-f", "5.2Hz", "--calibrate-speed", "37mm/s", "--at", "5.2Hz", "--transient"])
    assert res.exit_code == 0, res.output
    assert "calibrated body.drag_coefficient" in res.stdout and "swimming speed" in res.stdout
    assert "0.037 " in res.stdout and "body lengths/s" in res.stdout and "start-up from rest" in res.stdout
    assert "surge recoil" in res.stdout and "mean speed" in res.stdout and "oscillation +/-" in res.stdout
    assert "warning:" in res.output and res.output.count("outside 0.1-2") == 1  # said once
    assert "shorter than a few flap periods" in res.output


@pytest.mark.parametrize("args, pattern", [
    (["--calibrate-speed", "37mm/s"], r"--calibrate-speed and --at: give both"),
    (["--frequency", "fast"], r"--frequency"),
    (["--calibrate-speed", "37 furlongs", "--at", "5Hz"], r"--calibrate-speed"),
])
def test_swim_bad_options_are_one_line_errors(example_path, args, pattern):
    import re

    res = _cli(["swim", example_path, *args])
    assert res.exit_code == 2
    assert re.search(pattern, res.output) and "Traceback" not in res.output
    assert len([ln for ln in res.output.splitlines() if ln.startswith("error:")]) == 1


def test_calibrate_body_drag_prints_the_warning(example_path, tmp_path):
    res = _cli(["calibrate", "body-drag", "--design", example_path, "--frequency", "5.2Hz", "--speed", "37mm/s",
                "--report", tmp_path / "rep"])
    assert res.exit_code == 0, res.output
    assert "thrust at 37 mm/s" in res.stdout  # the speed-dependent balance
    assert "C_D = 45" in res.stdout and res.output.count("outside 0.1-2") == 1  # said once


def test_swim_result_contract(prototype):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = swim(prototype, frequency="3 Hz", drag_coefficient=300.0)
    assert isinstance(r, SwimResult) and r.ok and r.frequency_Hz == 3.0
    for name in ("speed_m_per_s", "speed_body_lengths_per_s", "thrust_tethered_N", "thrust_at_speed_N", "drag_at_speed_N",
                 "efficiency", "power_absorbed_W", "power_electrical_W", "endurance_s", "warnings", "status"):
        assert hasattr(r, name)
    assert isinstance(r.warnings, tuple)
    d = r.to_dict()
    json.dumps(d)
    assert d["speed_m_per_s"] == r.speed_m_per_s and isinstance(d["warnings"], list)
    with pytest.raises(Exception):
        r.speed_m_per_s = 1.0  # frozen
    assert magswim.swim is swim


def test_swim_reuses_a_given_result_without_solving_again(prototype):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = magswim.simulate(prototype, frequency=4.0)
        a = swim(prototype, res, drag_coefficient=100.0)
        b = swim(prototype, frequency=4.0, drag_coefficient=100.0)
    assert a.speed_m_per_s == b.speed_m_per_s and a.endurance_s == b.endurance_s


def test_swim_many_is_a_dataset_over_design(prototype):
    designs = [prototype.with_changes({"drive.frequency": f, "body.drag_coefficient": 50.0}) for f in (2.0, 4.0)]
    seen = []
    ds = swim_many(designs, progress=seen.append)
    assert ds.sizes["design"] == 2 and seen == [1, 2]
    assert set(NUMBERS) <= set(ds.data_vars) and ds["speed_m_per_s"].attrs["units"] == "m/s"
    assert list(ds["status"].values) == ["ok", "ok"]
    assert ds["speed_m_per_s"].values[0] < ds["speed_m_per_s"].values[1]
    assert np.all(np.isfinite(ds["endurance_s"].values))
    from magswim.batch import WARNING_SEPARATOR

    w = str(ds["warnings"].values[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lines = swim(designs[0]).warnings
    assert len(lines) > 1 and w.split(WARNING_SEPARATOR) == list(lines)
    assert ds["commanded_frequency_Hz"].values.tolist() == [2.0, 4.0]


def test_a_failed_solve_is_a_status_not_a_crash(over_budget):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = swim(over_budget, frequency=4.0)
    assert r.status != "ok" and math.isnan(r.speed_m_per_s) and any("status" in w for w in r.warnings)


def test_a_stalled_motor_gives_speed_zero(prototype):
    pytest.importorskip("magswim.analysis.limits")
    weak = prototype.with_changes({"drive.stall_torque": "0.05 mN*m", "body.drag_coefficient": 1.0})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = swim(weak, frequency=4.0)
    assert r.stalled and r.speed_m_per_s == 0.0 and r.efficiency == 0.0
    assert any("stall" in w for w in r.warnings)


def test_swim_imposed_flag_keeps_the_command(example_path):
    """--imposed passes motor_limited=False; the prototype reaches 4 Hz either way."""
    res = _cli(["swim", example_path, "--frequency", "4Hz", "--json", "--imposed"])
    assert res.exit_code == 0, res.output
    d = _strict(res.stdout)
    assert d["motor_limited"] is False and d["frequency_Hz"] == d["commanded_frequency_Hz"] == 4.0
