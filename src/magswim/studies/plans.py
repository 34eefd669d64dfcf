"""Sweep plans: which designs a study solves.

A plan is either a **grid** (the outer product of one or more :class:`Axis`, each a
list of values of one numeric design field) or a **sample** (``n`` points drawn in
the box spanned by :class:`Range` objects by a random, Latin-hypercube or Sobol
plan, via :mod:`scipy.stats.qmc`). Values are SI, exactly as the design stores them.

Text forms (the ``--vary``, ``--range`` and ``--sample`` options of ``magswim sweep``):

* ``path=start:stop:step``  a grid; units allowed on each number (``2Hz:9Hz:0.25Hz``);
  ``stop`` is included when it lands on the grid to within rounding;
* ``path=a,b,c``            a list (``flap.length=20mm,25mm``); one value is a list of one;
* ``--range path=lo:hi``    the bounds of a sampled field;
* ``--sample method:n``     ``random``, ``lhs`` or ``sobol`` with ``n`` points.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from ..design import Design, parse_field, spec_of
from ..errors import DesignError, MagswimError
from ..units import parse_quantity

#: sampling methods of a sample plan
METHODS = ("random", "lhs", "sobol")
#: a grid with more points than this is refused (a typo in a step, most likely)
MAX_POINTS = 50_000_000
NUMERIC_KINDS = ("quantity", "int", "quantity_or_auto")


class SweepError(MagswimError, ValueError):
    """A sweep is specified wrongly (bad ``--vary``, ``--range`` or ``--sample``), or its
    output cannot be written or resumed. The message names the option, the value received
    and what is allowed."""

    def __init__(self, option: str, value, allowed: str, hint: str = ""):
        self.option, self.value, self.allowed = option, value, allowed
        msg = f"{option}: must be {allowed}; instead received {value!r}"
        if hint:
            msg += f". {hint}"
        super().__init__(msg)


def numeric_spec(path: str, option: str = "--vary"):
    """The spec of a numeric design field; clear errors (did-you-mean) otherwise."""
    try:
        spec = spec_of(path)
    except DesignError as exc:
        raise SweepError(option, path, "a numeric design field such as 'drive.frequency' or 'flap.length'",
                         str(exc)) from None
    if spec.kind not in NUMERIC_KINDS:
        numeric = ", ".join(Design.numeric_fields())
        raise SweepError(option, path, "a numeric design field", f"{path} is {spec.allowed()}; numeric fields: {numeric}")
    return spec


def _is_int(spec) -> bool:
    return spec.kind == "int"


def _clean(v: float) -> float:
    """Round away last-digit noise (unit conversion, ``start + k * step``): 12 significant digits,
    so that ``26 mm`` is exactly 0.026 and ``ds.sel({"flap.length": 0.026})`` finds it."""
    return float(f"{v:.12g}")


def _number(path: str, spec, text: str, option: str) -> float:
    text = text.strip()
    if not text:
        raise SweepError(option, text, f"a number for {path}, in {spec.unit or 'SI'} or with units (e.g. '{_ex(spec)}')")
    try:
        try:
            raw: object = float(text)  # a bare number is SI
        except ValueError:
            raw = text
        return _clean(parse_quantity(raw, spec.unit, f"{option} {path}", example=_ex(spec)))
    except DesignError as exc:
        raise SweepError(option, text, exc.allowed, f"({path})") from None


def _ex(spec) -> str:
    unit = spec.display or spec.unit
    return f"2{unit}" if unit else "2"


def _checked(path: str, value, spec, option: str):
    """A value parsed and range-checked for its field (ints stay ints)."""
    if _is_int(spec):
        if abs(value - round(value)) > 1e-9:
            raise SweepError(option, value, f"an integer for {path} ({spec.allowed()})")
        value = int(round(value))
    try:
        return parse_field(path, value)
    except DesignError as exc:
        raise SweepError(option, value, f"{exc.allowed} for {path}", "change the range or step") from None


@dataclass(frozen=True)
class Axis:
    """One varied field of a grid: dotted ``path`` and its ``values`` (SI)."""

    path: str
    values: tuple

    def __post_init__(self):
        spec = numeric_spec(self.path)
        if len(self.values) == 0:
            raise SweepError("--vary", self.path, "at least one value")
        vals = tuple(_checked(self.path, v, spec, "--vary") for v in self.values)
        if len(set(vals)) != len(vals):
            raise SweepError("--vary", list(vals), f"distinct values for {self.path}")
        object.__setattr__(self, "values", vals)

    @property
    def spec(self):
        return spec_of(self.path)


@dataclass(frozen=True)
class Range:
    """Bounds ``lo < hi`` (SI) of a sampled field."""

    path: str
    lo: float
    hi: float

    def __post_init__(self):
        spec = numeric_spec(self.path, "--range")
        lo = _checked(self.path, self.lo, spec, "--range")
        hi = _checked(self.path, self.hi, spec, "--range")
        if not hi > lo:
            raise SweepError("--range", f"{self.path}={self.lo}:{self.hi}", "lo:hi with lo < hi")
        object.__setattr__(self, "lo", float(lo))
        object.__setattr__(self, "hi", float(hi))

    @property
    def spec(self):
        return spec_of(self.path)


def parse_vary(text: str) -> Axis:
    """``'path=start:stop:step'`` or ``'path=a,b,c'`` -> :class:`Axis` (SI values)."""
    if not isinstance(text, str) or "=" not in text:
        raise SweepError("--vary", text, "'path=start:stop:step' or 'path=a,b,c' (e.g. 'drive.frequency=2Hz:9Hz:0.25Hz')")
    path, _, rhs = text.partition("=")
    path = path.strip()
    spec = numeric_spec(path)
    rhs = rhs.strip()
    if ":" in rhs:
        parts = rhs.split(":")
        if len(parts) != 3:
            raise SweepError("--vary", text, f"start:stop:step, three numbers for {path} (e.g. 'drive.frequency=2Hz:9Hz:0.25Hz')")
        start, stop, step = (_number(path, spec, p, "--vary") for p in parts)
        return Axis(path, grid_values(path, start, stop, step))
    items = [s for s in rhs.split(",")]
    if not rhs or any(not s.strip() for s in items):
        raise SweepError("--vary", text, f"a comma-separated list of numbers for {path} (e.g. 'flap.length=20mm,25mm')")
    return Axis(path, tuple(_number(path, spec, s, "--vary") for s in items))


def grid_values(path: str, start: float, stop: float, step: float) -> tuple:
    """``start, start + step, ...`` up to ``stop`` (included when on the grid within 1e-9 step)."""
    if step == 0 or not math.isfinite(step):
        raise SweepError("--vary", f"{path}=...:{step}", "a non-zero step")
    if (stop - start) * step < 0:
        raise SweepError("--vary", f"{path}={start}:{stop}:{step}",
                         "a step whose sign goes from start towards stop", "swap start and stop or the sign of the step")
    span = (stop - start) / step
    n = int(math.floor(span + 1e-9))
    if n + 1 > MAX_POINTS:
        raise SweepError("--vary", f"{path}={start}:{stop}:{step}", f"at most {MAX_POINTS} values", "check the step")
    vals = [_clean(start + k * step) for k in range(n + 1)]
    if abs(span - n) <= 1e-9:
        vals[-1] = float(stop)
    return tuple(vals)


def parse_range(text: str) -> Range:
    """``'path=lo:hi'`` (units allowed) -> :class:`Range`."""
    if not isinstance(text, str) or "=" not in text or text.count(":") != 1:
        raise SweepError("--range", text, "'path=lo:hi' (e.g. 'drive.frequency=2Hz:9Hz')")
    path, _, rhs = text.partition("=")
    path = path.strip()
    spec = numeric_spec(path, "--range")
    lo, hi = (_number(path, spec, p, "--range") for p in rhs.split(":"))
    return Range(path, lo, hi)


def parse_sample(text: str) -> tuple[str, int]:
    """``'lhs:200'`` -> ``("lhs", 200)``."""
    method, _, n = (text or "").partition(":")
    method = method.strip().lower()
    if method not in METHODS or not n.strip().isdigit() or int(n) < 1:
        import difflib

        close = difflib.get_close_matches(method, METHODS, n=1)
        raise SweepError("--sample", text, "'method:n' with method one of " + ", ".join(METHODS) + " and n >= 1 (e.g. 'lhs:200')",
                         f"did you mean {close[0]!r}?" if close and method not in METHODS else "")
    return method, int(n)


def parse_set(text: str) -> tuple[str, object]:
    """``'path=value'`` for a fixed override of the base design; the value is parsed later."""
    if not isinstance(text, str) or "=" not in text:
        raise SweepError("--set", text, "'path=value' (e.g. 'solver.samples_per_period=64')")
    path, _, value = text.partition("=")
    path = path.strip()
    try:
        spec_of(path)
    except DesignError as exc:
        raise SweepError("--set", path, "a design field", str(exc)) from None
    value = value.strip()
    try:
        v: object = json.loads(value)
    except ValueError:
        v = value
    return path, v


@dataclass(frozen=True)
class Plan:
    """Which points a sweep solves.

    kind "grid": ``axes`` (outer product, C order: the last axis varies fastest);
    kind "sample": ``ranges``, ``method`` in :data:`METHODS`, ``n`` points, ``seed``.
    ``magnet_at_tip``: every point puts the flap magnet at the free end,
    ``flap.magnet_position = flap.length - magnets.length / 2`` (unless that field is varied).
    """

    kind: str
    axes: tuple[Axis, ...] = ()
    ranges: tuple[Range, ...] = ()
    method: str = ""
    n: int = 0
    seed: int | None = 0
    magnet_at_tip: bool = False

    def __post_init__(self):
        if self.kind == "grid":
            if not self.axes:
                raise SweepError("--vary", None, "at least one 'path=values' for a grid sweep")
            paths = [a.path for a in self.axes]
        elif self.kind == "sample":
            if self.method not in METHODS:
                raise SweepError("--sample", self.method, "one of " + ", ".join(METHODS))
            if not self.ranges:
                raise SweepError("--range", None, "at least one 'path=lo:hi' for a sampled sweep")
            if self.n < 1:
                raise SweepError("--sample", self.n, "at least one point")
            paths = [r.path for r in self.ranges]
        else:
            raise SweepError("plan kind", self.kind, "'grid' or 'sample'")
        dup = {p for p in paths if paths.count(p) > 1}
        if dup:
            raise SweepError("--vary/--range", sorted(dup), "each field varied once")
        if self.n_points > MAX_POINTS:
            raise SweepError("--vary", self.shape, f"a sweep of at most {MAX_POINTS} points")

    # ------------------------------------------------------------ constructors
    @classmethod
    def grid(cls, *axes: Axis | str, magnet_at_tip: bool = False, **lists) -> "Plan":
        """``Plan.grid("drive.frequency=2Hz:9Hz:1Hz", Axis("flap.length", (0.02, 0.025)))``;
        keyword form: ``Plan.grid(drive__frequency=[2, 3, 4])`` (SI values)."""
        ax = [parse_vary(a) if isinstance(a, str) else a for a in axes]
        ax += [Axis(k.replace("__", "."), tuple(v)) for k, v in lists.items()]
        return cls("grid", axes=tuple(ax), magnet_at_tip=magnet_at_tip)

    @classmethod
    def sample(cls, method: str, n: int, *ranges: Range | str, seed: int | None = 0,
               magnet_at_tip: bool = False) -> "Plan":
        """``Plan.sample("lhs", 200, "drive.frequency=2Hz:9Hz", "flap.length=18mm:26mm", seed=1)``."""
        rg = tuple(parse_range(r) if isinstance(r, str) else r for r in ranges)
        return cls("sample", ranges=rg, method=method, n=int(n), seed=seed, magnet_at_tip=magnet_at_tip)

    # ------------------------------------------------------------ geometry
    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(a.path for a in self.axes) if self.kind == "grid" else tuple(r.path for r in self.ranges)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes) if self.kind == "grid" else (self.n,)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    def unit_samples(self) -> np.ndarray:
        """(n, d) points in the unit cube (sample plans)."""
        from scipy.stats import qmc

        d = len(self.ranges)
        if self.method == "random":
            return np.random.default_rng(self.seed).random((self.n, d))
        if self.method == "lhs":
            return qmc.LatinHypercube(d=d, seed=self.seed).random(self.n)
        import warnings

        with warnings.catch_warnings():  # Sobol balance is best at powers of two; any n is valid
            warnings.simplefilter("ignore", UserWarning)
            return qmc.Sobol(d=d, scramble=True, seed=self.seed).random(self.n)

    def sample_values(self) -> dict[str, np.ndarray]:
        """Field values of every sample point (SI; int fields rounded), one array per path."""
        u = self.unit_samples()
        out = {}
        for j, r in enumerate(self.ranges):
            v = r.lo + u[:, j] * (r.hi - r.lo)
            if _is_int(r.spec):
                v = np.clip(np.floor(r.lo + u[:, j] * (r.hi - r.lo + 1)), r.lo, r.hi).astype(np.int64)
            out[r.path] = v
        return out

    def points(self, indices: Iterable[int], samples: dict[str, np.ndarray] | None = None) -> list[dict]:
        """The changes ``{path: value}`` of the points with these flat indices."""
        idx = np.asarray(list(indices), dtype=np.int64)
        out = []
        if self.kind == "grid":
            sub = np.unravel_index(idx, self.shape) if len(idx) else [np.array([], int)] * len(self.axes)
            for i in range(len(idx)):
                out.append({a.path: a.values[int(s[i])] for a, s in zip(self.axes, sub)})
        else:
            samples = samples if samples is not None else self.sample_values()
            for i in idx:
                out.append({p: _py(samples[p][i]) for p in self.paths})
        if self.magnet_at_tip and "flap.magnet_position" not in self.paths:
            for ch in out:
                ch["flap.magnet_position"] = None  # derived: flap.length - magnets.length / 2
        return out

    def to_dict(self) -> dict:
        """A JSON-able description (also what the resume hash is made of)."""
        d = {"kind": self.kind, "magnet_at_tip": self.magnet_at_tip}
        if self.kind == "grid":
            d["axes"] = [{"path": a.path, "values": [_py(v) for v in a.values]} for a in self.axes]
        else:
            d.update(method=self.method, n=self.n, seed=self.seed,
                     ranges=[{"path": r.path, "lo": r.lo, "hi": r.hi} for r in self.ranges])
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Plan":
        if d["kind"] == "grid":
            return cls("grid", axes=tuple(Axis(a["path"], tuple(a["values"])) for a in d["axes"]),
                       magnet_at_tip=d.get("magnet_at_tip", False))
        return cls("sample", ranges=tuple(Range(r["path"], r["lo"], r["hi"]) for r in d["ranges"]),
                   method=d["method"], n=d["n"], seed=d.get("seed"), magnet_at_tip=d.get("magnet_at_tip", False))


def plan_from_options(vary: Sequence[str] = (), sample: str | None = None, ranges: Sequence[str] = (),
                      seed: int | None = 0, magnet_at_tip: bool = False) -> Plan:
    """The plan of the CLI options ``--vary`` / ``--sample`` + ``--range``."""
    vary, ranges = list(vary or ()), list(ranges or ())
    if sample is None:
        if ranges:
            raise SweepError("--range", ranges[0], "used with --sample (e.g. --sample lhs:200)", "for a grid use --vary path=start:stop:step")
        if not vary:
            raise SweepError("--vary", None, "at least one 'path=values' (or --sample with --range)",
                             "e.g. --vary drive.frequency=2Hz:9Hz:0.25Hz")
        return Plan.grid(*vary, magnet_at_tip=magnet_at_tip)
    if vary:
        raise SweepError("--vary", vary[0], "not combined with --sample", "give sampled fields with --range path=lo:hi")
    method, n = parse_sample(sample)
    return Plan.sample(method, n, *ranges, seed=seed, magnet_at_tip=magnet_at_tip)


def _py(v):
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    return v


def spec_hash(base: Design, plan: Plan) -> str:
    """SHA-256 of the base design and the plan: a changed command never mixes results."""
    from ..design.io import design_to_toml

    blob = json.dumps({"design": design_to_toml(base), "plan": plan.to_dict()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


__all__ = ["Axis", "METHODS", "Plan", "Range", "SweepError", "grid_values", "parse_range", "parse_sample",
           "parse_set", "parse_vary", "plan_from_options", "spec_hash"]

