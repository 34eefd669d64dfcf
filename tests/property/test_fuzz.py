"""Fuzzing in CI (tests/fuzzing.py): every hostile input ends in a result or a magswim error.

A small, fixed set of seeds here (hypothesis draws them, derandomized so CI is reproducible); the
large run is ``python scripts/fuzz.py --cases 10000``.
"""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests import fuzzing as F

_SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=list(HealthCheck), database=None)


def _check(outcome):
    assert outcome.kind in ("result", "clean_error"), outcome
    if outcome.kind == "clean_error":  # a one-paragraph message, not a dump of the input
        assert 0 < len(outcome.detail) and "Traceback" not in outcome.detail


@pytest.mark.filterwarnings("ignore::magswim.MagswimWarning")  # files that leave tables out (by design)
@pytest.mark.parametrize("surface,n", [("design", 400), ("csv", 150), ("cli", 40), ("output", 40), ("corner", 20),
                                       ("frame", 100), ("form", 60)])
def test_every_input_ends_in_a_result_or_a_clean_error(surface, n, tmp_path_factory):
    folder = tmp_path_factory.mktemp(surface)

    @settings(max_examples=n, **_SETTINGS)
    @given(st.integers(min_value=0, max_value=2**31))
    def case(seed):
        _check(F.SURFACES[surface](seed, folder))

    case()


@pytest.mark.parametrize("text", [
    "[flap]\nlength = " + "[" * 3000 + "1" + "]" * 3000 + "\n",
    "[flap]\nlength = " + "9" * 5000 + "\n",
    "[flap]\nlength = \"" + "9" * 1_000_000 + " mm\"\n",
    "[magnets]\nmass = \"10**10**10 g\"\n",
    "[solver]\nrtol = 1e-300\n",
    "[drive]\nfrequency = \"1e-6 Hz\"\n",
    "[rotor]\nclosest_distance = 1e30\n",
])
def test_known_hostile_design_files_are_refused(text, tmp_path):
    """The inputs the fuzzing issue reported: each is refused with a magswim error (how fast:
    benchmarks/parsing.py, as a ratio to loading the prototype)."""
    import magswim
    from magswim.errors import MagswimError

    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(MagswimError):
        magswim.load_design(path)


@pytest.mark.filterwarnings("ignore::magswim.MagswimWarning")
@pytest.mark.parametrize("surface", sorted(F.SURFACES))
def test_every_surface_reaches_the_model_not_only_its_refusals(surface, tmp_path_factory):
    """A surface whose every case is refused tests nothing beyond the first check (a form case
    without a session, say): among 100 seeds some must get through to a result."""
    folder = tmp_path_factory.mktemp(f"reach-{surface}")
    kinds = [F.SURFACES[surface](seed, folder).kind for seed in range(100)]
    assert "result" in kinds, kinds
    assert all(k in ("result", "clean_error") for k in kinds), kinds
