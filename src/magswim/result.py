"""The result of one simulation: design, time series, scalar outputs, solver record.

Scalars are named with their SI unit (``thrust_per_flap_N``); they are the keys of
``result.scalars``, attributes of the result (``result.thrust_per_flap_N``), the
keys of ``magswim simulate --json``, and attributes of the saved netCDF file.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .design import Design
from .design.io import design_to_toml
from .errors import MagswimError


class SimulationResult:
    """Design, scalar outputs (SI, named with their unit), status and message, solver record,
    and the window's time series (``timeseries``, an xarray.Dataset built when first used).

    ``timeseries`` may be given as a Dataset or as a function that returns one."""

    def __init__(self, design: Design, scalars: dict[str, float], timeseries: Any, status: str, message: str,
                 steady_state_reached: bool, solver: dict[str, Any] | None = None):
        self.design = design
        self.scalars = scalars
        self._timeseries = timeseries
        self.status = status  # "ok", "not_periodic", "penetrated", "stopped", "failed", "budget"
        self.message = message
        self.steady_state_reached = steady_state_reached
        self.solver = solver if solver is not None else {}

    @property
    def timeseries(self) -> xr.Dataset:
        if callable(self._timeseries) and not isinstance(self._timeseries, xr.Dataset):
            self._timeseries = self._timeseries()
        return self._timeseries

    def __getattr__(self, name):
        scalars = self.__dict__.get("scalars", {})
        if name in scalars:
            return scalars[name]
        raise AttributeError(name)

    def __repr__(self) -> str:
        return f"SimulationResult({self.design.name!r}, status={self.status!r}, {len(self.scalars)} scalars)"

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    # ------------------------------------------------------------ export
    def to_dict(self) -> dict[str, Any]:
        """One flat JSON-able object: scalars, status and solver statistics."""
        out: dict[str, Any] = {"design_name": self.design.name, "status": self.status, "message": self.message,
                               "steady_state_reached": self.steady_state_reached}
        out.update({k: _num(v) for k, v in self.scalars.items()})
        out.update({f"solver_{k}": _num(v) for k, v in self.solver.items()})
        return out

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    def to_dataset(self) -> xr.Dataset:
        ds = self.timeseries.copy()
        ds.attrs = {
            "title": f"magswim simulation of {self.design.name}",
            "status": self.status,
            "message": self.message,
            "steady_state_reached": int(self.steady_state_reached),
            "design_toml": design_to_toml(self.design),
            "Conventions": "CF-1.8",
        }
        for k, v in self.scalars.items():
            ds.attrs[k] = _num(v)
        for k, v in self.solver.items():
            ds.attrs[f"solver_{k}"] = v if isinstance(v, str) else _num(v)
        return ds

    def to_netcdf(self, path: str | Path) -> Path:
        path = Path(path)
        self.to_dataset().to_netcdf(path)
        return path

    def to_csv(self, path: str | Path) -> Path:
        """Time series as CSV (column headers carry units); scalars, status and the design as '#' lines."""
        path = Path(path)
        ds = self.timeseries
        names = [k for k in ds.data_vars if ds[k].dims == ("time",)] if "time" in ds.dims else []
        buf = io.StringIO()
        buf.write(f"# magswim result: {self.design.name}\n")
        buf.write(f"# status = {self.status}\n# message = {self.message}\n")
        buf.write(f"# steady_state_reached = {int(self.steady_state_reached)}\n")
        for k, v in self.scalars.items():
            buf.write(f"# {k} = {_num(v)!r}\n")
        for k, v in self.solver.items():
            buf.write(f"# solver_{k} = {v!r}\n")
        for line in design_to_toml(self.design).splitlines():
            buf.write(f"#design| {line}\n")
        header = ["time [s]"] + [f"{k} [{ds[k].attrs.get('units', '')}]" for k in names]
        buf.write(",".join(header) + "\n")
        if "time" in ds.dims:  # a failed run has no time series: the header lines only
            arr = np.column_stack([ds["time"].values] + [ds[k].values for k in names])
            np.savetxt(buf, arr, delimiter=",", fmt="%.17g")
        path.write_text(buf.getvalue(), encoding="utf-8")
        return path


def _num(v):
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    return v


def load_result(path: str | Path) -> SimulationResult:
    """Load a result saved with ``to_netcdf`` (``.nc``) or ``to_csv`` (``.csv``)."""
    import ast
    import tomllib

    from .analysis.outputs import SCALARS
    from .design.io import design_from_mapping

    path = Path(path)
    if not path.exists():
        raise MagswimError(f"{path}: no such result file")
    if path.suffix == ".csv":
        meta: dict[str, Any] = {}
        design_lines = []
        rows = []
        header = None
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.startswith("#design| "):
                design_lines.append(line[len("#design| "):])
            elif line.startswith("# ") and " = " in line:
                k, _, v = line[2:].partition(" = ")
                meta[k] = v
            elif line.startswith("#"):
                continue
            elif header is None:
                header = line.split(",")
            else:
                rows.append([float(x) for x in line.split(",")])
        arr = np.array(rows, dtype=float).reshape(-1, len(header))
        names = [h.split(" [")[0] for h in header]
        units = [h.split(" [")[1].rstrip("]") if " [" in h else "" for h in header]
        ds = xr.Dataset({n: ("time", arr[:, i + 1], {"units": u}) for i, (n, u) in enumerate(zip(names[1:], units[1:]))},
                        coords={"time": ("time", arr[:, 0], {"units": "s"})})
        design = design_from_mapping(tomllib.loads("\n".join(design_lines)))
        scalars = {k: ast.literal_eval(meta[k]) for k in SCALARS if k in meta}
        solver = {k[len("solver_"):]: ast.literal_eval(v) for k, v in meta.items() if k.startswith("solver_")}
        return SimulationResult(design, scalars, ds, meta.get("status", ""), meta.get("message", ""),
                                bool(int(meta.get("steady_state_reached", "0"))), solver)
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    attrs = dict(ds.attrs)
    design = design_from_mapping(tomllib.loads(attrs.pop("design_toml")))
    scalars = {k: _num(attrs[k]) for k in SCALARS if k in attrs}
    solver = {k[len("solver_"):]: _num(v) for k, v in attrs.items() if k.startswith("solver_")}
    ts = ds.copy()
    ts.attrs = {}
    return SimulationResult(design, scalars, ts, str(attrs.get("status", "")), str(attrs.get("message", "")),
                            bool(int(attrs.get("steady_state_reached", 0))), solver)
