"""The twin's spindle stays stable at every speed-up (the backward-Euler spindle step)."""

import itertools
import math
import time
import warnings

import pytest

import magswim.parameter_sets as ps
from magswim.design.io import loads_design
from magswim.operator import robot as R
from magswim.operator.link import RobotLink, open_transport
from magswim.operator.predict import load_table
from magswim.operator.twin import Twin

from .conftest import charge_balance

SPEEDUPS = (1, 5, 20, 50)
WALL_STEPS = (0.002, 0.008, 0.01)


def _flap30():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return loads_design('[flap]\nlength = "30 mm"\n', name="flap-30mm")


DESIGNS = {**{n: (lambda n=n: ps.design(n)) for n in ps.PARAMETER_SETS}, "flap-30mm": _flap30}


def _settle(design, table, speedup, wall_step):
    """Run the twin's physics as its thread does (``wall_step`` s of wall time a loop, times the
    speed-up; the thread's loop waits at most 10 ms) at 300 rpm for 4 s of robot time; the
    measured rpm and motor current over the last 2 s."""
    twin = Twin(design, speedup=speedup, load_table=table)
    twin._cmd = 300 * 2 * math.pi / 60
    rpm, cur = [], []
    while twin._t < 4.0:
        twin._advance(wall_step * speedup, 0.0)
        if twin._t > 2.0:
            s = twin.state()
            rpm.append(s["rpm"])
            cur.append(s["motor_current_A"])
    return rpm, cur


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_the_spindle_settles_to_one_speed_at_every_speedup(name):
    design = DESIGNS[name]()
    table = load_table(design)
    means = []
    for su, wall_step in itertools.product(SPEEDUPS, WALL_STEPS):
        rpm, cur = _settle(design, table, su, wall_step)
        mean = sum(rpm) / len(rpm)
        assert 200 < mean < 300, (name, su, wall_step, mean)
        assert min(rpm) > 0.98 * mean and max(rpm) < 1.02 * mean, (name, su, wall_step, min(rpm), max(rpm))
        assert min(cur) > 0, (name, su, wall_step, min(cur))  # the motor draws current while it runs
        means.append(mean)
    assert max(means) - min(means) < 0.01 * min(means), (name, means)


def test_flap_30mm_at_speedup_50_holds_its_speed_and_balances_its_charge():
    design = _flap30()
    with RobotLink(open_transport("sim", speedup=50, design=design)).connect() as link:
        twin = link.transport.twin
        link.set_rpm(300)
        time.sleep(0.3)  # past the spin-up
        rows = []
        link.subscribe(rows.append)
        time.sleep(1.5)
    rows = [r for r in rows if r.rpm_command == 300]
    assert len(rows) > 50
    rpm = [r.rpm_measured for r in rows]
    mean = sum(rpm) / len(rpm)
    assert 290 < mean < 300
    assert min(rpm) > 0.98 * mean and max(rpm) < 1.02 * mean, (min(rpm), max(rpm))
    assert min(r.motor_current_mA for r in rows) > 0.1
    drv = R.Drive.of(design)
    drawn, integral = charge_balance(rows, drv)
    assert integral > 1.0
    assert drawn == pytest.approx(integral, rel=0.02)
    assert twin.error is None
