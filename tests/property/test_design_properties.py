"""Property-based tests of the design loader: round trips, and clear errors for any invalid value."""

import math
import string

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import magswim
from magswim import DesignError, DesignFileError
from magswim.design import Design, design_to_toml
from magswim.design.io import design_from_mapping
from magswim.design.schema import SECTIONS

import tomllib

from ..strategies import valid_designs

QUANTITY_FIELDS = [f"{s}.{n}" for s, c in SECTIONS.items() for n, sp in c.specs().items() if sp.kind == "quantity" and sp.unit]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_designs())
def test_round_trip(design):
    text = design_to_toml(design)
    assert design_from_mapping(tomllib.loads(text)) == design


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from(QUANTITY_FIELDS),
    st.one_of(
        st.floats(max_value=0.0, allow_nan=False),
        st.just(float("nan")),
        st.just(float("inf")),
        st.text(alphabet=string.ascii_letters + string.digits + " .*/-", max_size=12),
        st.sampled_from(["20 kg", "3 s", "1.76 MPa", "4 Hz", "2 N*s/m", "-5 mm", "nan mm", "", "mm", "auto"]),
        st.booleans(),
        st.lists(st.integers(), max_size=3),
    ),
)
def test_invalid_values_give_a_design_error(path, value):
    try:
        d = Design().with_changes({path: value})
    except DesignError as err:
        assert err.field.startswith(path.split(".")[0])
        assert "must be" in str(err)
        return
    # a few random values are valid (e.g. "4 Hz" for a frequency): then they must be stored finite and in range
    v = d.get(path)
    assert isinstance(v, float) and math.isfinite(v)


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=200))
def test_any_file_text_gives_a_clear_error_or_a_design(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("f") / "d.toml"
    p.write_text(text, encoding="utf-8")
    try:
        magswim.load_design(p)
    except (DesignError, DesignFileError):
        pass
