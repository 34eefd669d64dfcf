"""Result files: netCDF and CSV load back to the same numbers."""

import json

import numpy as np

import magswim
from magswim.analysis.outputs import SCALARS


def test_scalars_named_with_units(prototype_result):
    for key in prototype_result.scalars:
        assert key in SCALARS
    assert prototype_result.thrust_per_flap_N == prototype_result.scalars["thrust_per_flap_N"]
    d = json.loads(prototype_result.to_json())
    for key in ("thrust_per_flap_N", "energy_per_revolution_per_flap_J", "peak_torque_frozen_Nm", "beats_per_minute"):
        assert key in d and isinstance(d[key], float)


def test_netcdf_round_trip(tmp_path, prototype_result):
    path = prototype_result.to_netcdf(tmp_path / "r.nc")
    back = magswim.load_result(path)
    assert back.design == prototype_result.design
    assert back.scalars == prototype_result.scalars
    assert back.status == prototype_result.status
    np.testing.assert_array_equal(back.timeseries["z"].values, prototype_result.timeseries["z"].values)
    assert back.timeseries["F_m"].attrs["units"] == "N"


def test_csv_round_trip(tmp_path, prototype_result):
    path = prototype_result.to_csv(tmp_path / "r.csv")
    header = [l for l in path.read_text().splitlines() if not l.startswith("#")][0]
    assert "z [m]" in header and "F_m [N]" in header
    back = magswim.load_result(path)
    assert back.design == prototype_result.design
    assert back.scalars == prototype_result.scalars
    np.testing.assert_array_equal(back.timeseries["F_c"].values, prototype_result.timeseries["F_c"].values)


# ------------------------------------------------------------------ notebooks: repr, html, dir, plot, pickle
def _named(result, name, status="ok", message="", scalars=None):
    import xarray as xr

    from magswim.result import SimulationResult

    return SimulationResult(result.design.with_changes({"name": name}),
                            dict(result.scalars if scalars is None else scalars), xr.Dataset(), status, message, True)


def test_repr_is_short_and_says_name_status_and_key_scalars(prototype_result):
    text = repr(prototype_result)
    assert len(text) < 400 and text.count("\n") <= 1
    assert repr(prototype_result.design.name) in text and "status='ok'" in text and "4 Hz" in text
    assert "thrust_per_flap_N=" in text and "mN" in text
    # a failed run with the longest name allowed stays short; the status and the message are said
    failed = _named(prototype_result, "x" * 200, "failed", "integration failed at t = 1 s; " * 20, scalars={})
    text = repr(failed)
    assert len(text) < 400 and "status='failed'" in text and "integration failed" in text


def test_repr_html_is_a_table_with_units_and_escapes_names(prototype_result):
    r = _named(prototype_result, "<b>&", message="a < b & c")
    html = r._repr_html_()
    assert "&lt;b&gt;&amp;" in html and "<b>&" not in html
    assert "a &lt; b &amp; c" in html and "a < b" not in html
    assert html.count("<tr>") == len(r.scalars) + 1  # header + one row per scalar
    assert "<code>thrust_per_flap_N</code>" in html and "<td>N*m</td>" in html


def test_scalars_are_attributes_that_tab_completion_finds(prototype_result):
    names = dir(prototype_result)
    assert set(prototype_result.scalars) <= set(names)
    assert "thrust_per_flap_N" in names and "timeseries" in names and "to_netcdf" in names
    assert prototype_result.beats_per_minute == prototype_result.scalars["beats_per_minute"]


def test_unknown_attribute_names_close_matches_and_where_all_names_are(prototype_result):
    import pytest

    with pytest.raises(AttributeError) as exc:
        prototype_result.thrust
    msg = str(exc.value)
    assert "thrust_per_flap_N" in msg and "thrust_total_N" in msg and "result.scalars" in msg
    assert not hasattr(prototype_result, "thrust")
    with pytest.raises(AttributeError, match="result.scalars"):
        prototype_result.completely_unrelated
    # a real scalar name that a failed run did not compute says so
    failed = _named(prototype_result, "f", "failed", "went through the wall", scalars={})
    with pytest.raises(AttributeError, match="not computed.*went through the wall"):
        failed.thrust_per_flap_N
    with pytest.raises(AttributeError):
        prototype_result._private_probe  # private names are never looked up among the scalars


def test_a_result_pickles_and_copies(prototype_result):
    import copy
    import pickle

    for back in (pickle.loads(pickle.dumps(prototype_result)), copy.deepcopy(prototype_result)):
        assert back.design == prototype_result.design
        assert back.scalars == prototype_result.scalars
        assert (back.status, back.message, back.solver) == (prototype_result.status, prototype_result.message,
                                                            prototype_result.solver)
        assert back.thrust_per_flap_N == prototype_result.thrust_per_flap_N
        np.testing.assert_array_equal(back.timeseries["z"].values, prototype_result.timeseries["z"].values)
    # a result whose time series was not built yet pickles too (the builder is a plain object)
    fresh = magswim.simulate(prototype_result.design.with_changes({"solver.engine": "fast"}))
    back = pickle.loads(pickle.dumps(fresh))
    np.testing.assert_array_equal(back.timeseries["z"].values, fresh.timeseries["z"].values)


def test_plot_delegates_to_viz(tmp_path, prototype_result):
    import pytest

    from magswim import MagswimError

    for kind in ("dynamics", "torque"):
        path = prototype_result.plot(kind, path=tmp_path / f"{kind}.png")
        assert path.exists() and path.stat().st_size > 1000
    with pytest.raises(MagswimError, match="'dynamics', 'torque'"):
        prototype_result.plot("phase")
    with pytest.raises(MagswimError, match="no time series"):
        _named(prototype_result, "f", "failed", "x", scalars={}).plot()


def test_package_ships_py_typed():
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    assert (Path(magswim.__file__).parent / "py.typed").is_file()
    data = tomllib.loads((root / "pyproject.toml").read_text())
    assert "py.typed" in data["tool"]["setuptools"]["package-data"]["magswim"]
