"""Shared fixtures. Hypothesis strategies live in tests/strategies.py."""

import os
from pathlib import Path

import pytest
from hypothesis import settings

# CI runs the same examples every time (reproducible verdicts); local runs explore new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

import magswim

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper-prototype.toml"


@pytest.fixture(scope="session")
def example_path():
    return EXAMPLE


@pytest.fixture(scope="session")
def prototype():
    return magswim.load_design(EXAMPLE)


@pytest.fixture(scope="session")
def over_budget(prototype):
    """The prototype with the smallest work budget allowed (1,000 steps + events), at an rtol
    (1e-10) whose solve needs about three times that: it ends with status 'budget'."""
    return prototype.with_changes({"solver.max_steps": 1000, "solver.rtol": 1e-10})


@pytest.fixture(scope="session")
def prototype_result(prototype):
    """The prototype at 4 Hz with the reference engine and the paper's C_c rule."""
    return magswim.simulate(prototype.with_changes({"solver.engine": "reference", "solver.average_cycles": 2}))
