"""The Dask path: the same sweep on a LocalCluster (two worker processes) equals the local run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from magswim import load_design, save_design
from magswim.analysis.outputs import SCALARS
from magswim.studies import sweep as S
from magswim.studies.plans import SweepError

distributed = pytest.importorskip("distributed")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "paper-prototype.toml"
VARY = ["drive.frequency=4.5Hz:6Hz:0.5Hz", "flap.length=18mm,20mm"]  # 8 points, 4 of them invalid


@pytest.fixture(scope="module")
def base():
    return load_design(EXAMPLE).with_changes({"solver.samples_per_period": 16, "solver.rtol": 1e-6})


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def local(base):
    return S.sweep(base, vary=VARY, n_workers=1)


def _same(a: xr.Dataset, b: xr.Dataset):
    for k in SCALARS:
        np.testing.assert_array_equal(a[k].values, b[k].values, err_msg=k)
    assert a["status"].values.tolist() == b["status"].values.tolist()
    assert a["message"].values.tolist() == b["message"].values.tolist()
    xr.testing.assert_identical(a, b)


def test_client_equals_local_run(cluster, base, local, tmp_path):
    from distributed import Client

    with Client(cluster) as client:
        seen = []
        ds = S.sweep(base, vary=VARY, client=client, chunk_size=1, out=tmp_path / "d.nc",
                     progress=lambda d, t: seen.append(d))
        assert set(client.nthreads()) and len(client.nthreads()) == 2
    _same(ds, local)
    _same(xr.load_dataset(tmp_path / "d.nc"), local)
    assert seen[-1] == 8
    assert sorted(seen) == seen


def test_scheduler_address_from_the_cli(cluster, base, local, tmp_path):
    from typer.testing import CliRunner

    from magswim.cli import app

    design = tmp_path / "d.toml"
    save_design(base, design)
    out = tmp_path / "cli.nc"
    args = ["sweep", str(design), "--scheduler", cluster.scheduler_address, "--chunk-size", "3", "--out", str(out)]
    for v in VARY:
        args += ["--vary", v]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    _same(xr.load_dataset(out), local)


def test_unreachable_scheduler_is_a_clear_error(base):
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        with pytest.raises(SweepError, match="--scheduler"):
            S.sweep(base, vary=["drive.frequency=5Hz"], client="tcp://127.0.0.1:1")
