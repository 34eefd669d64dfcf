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
