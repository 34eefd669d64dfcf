"""Shared fixtures. Hypothesis strategies live in tests/strategies.py."""

from pathlib import Path

import pytest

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
def prototype_result(prototype):
    """The prototype at 4 Hz with the reference engine and the paper's C_c rule."""
    return magswim.simulate(prototype.with_changes({"solver.engine": "reference", "solver.average_cycles": 2}))
