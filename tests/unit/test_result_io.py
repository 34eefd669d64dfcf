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
