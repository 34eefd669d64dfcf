"""Shared fixtures of the operator tests: every test must leave no magswim thread running."""

import threading
import time

import pytest

import magswim.parameter_sets as ps


@pytest.fixture(autouse=True)
def no_leftover_threads():
    yield
    deadline = time.monotonic() + 3.0
    while True:
        left = [t.name for t in threading.enumerate() if t.name.startswith("magswim-")]
        if not left:
            return
        if time.monotonic() > deadline:
            pytest.fail(f"threads left running after the test: {left}")
        time.sleep(0.02)


@pytest.fixture(scope="session")
def prototype_design():
    return ps.design("paper-prototype")


def wait_for(predicate, timeout=5.0, step=0.01):
    """Poll ``predicate`` until it is truthy (returns its value) or ``timeout`` s pass (returns it falsy)."""
    end = time.monotonic() + timeout
    while True:
        v = predicate()
        if v or time.monotonic() > end:
            return v
        time.sleep(step)


def charge_balance(rows, drive):
    """(charge the reported state of charge fell by, integral of the reported current) [C] over
    telemetry ``rows`` (trapezoids; the electronics' draw added to the motor's)."""
    integral = 0.0
    for a, b in zip(rows, rows[1:]):
        ia = a.motor_current_mA * 1e-3 + drive.electronics_A
        ib = b.motor_current_mA * 1e-3 + drive.electronics_A
        integral += 0.5 * (ia + ib) * (b.t_ms - a.t_ms) * 1e-3
    drawn = (rows[0].state_of_charge - rows[-1].state_of_charge) * drive.capacity_C
    return drawn, integral
