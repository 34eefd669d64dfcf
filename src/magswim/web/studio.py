"""The design studio's work, free of HTTP: the form built from the design schema, a form's
values turned into a :class:`magswim.Design` with every error and warning beside its field, and
a result turned into what the browser draws (the output table, Figs. 6-8, the animation).

The form shows each value in its field's display unit; a number typed without a unit is in the
unit shown beside the field (the form's one departure from the CLI's rule that a plain number is
SI: there the unit is written on screen). Everything else is the core's: the values are parsed
by :func:`magswim.design.fields.parse_value` and the design built by
:meth:`magswim.Design.with_changes`, so the error beside a field is the CLI's message, word for
word, and a warning is the ``MagswimWarning`` the core raises.
"""

from __future__ import annotations

import collections
import functools
import math
import re
import threading
import time
import warnings
from typing import Any

import numpy as np

from ..design.fields import parse_value, plausibility_warning
from ..design.schema import SECTIONS, Design, field_rows
from ..errors import DesignError, MagswimError, MagswimNote, MagswimWarning
from ..units import Q_, format_quantity
from . import limits as L

#: every field of the form: dotted path -> Spec
SPECS = {f"{s}.{k}": spec for s, cls in SECTIONS.items() for k, spec in cls.specs().items()}
#: the field a design-level message is shown beside, when the message names none
FIELD_OF = {"stall": "drive.stall_torque", "penetration": "contact.damping", "speed": "drive.frequency"}

_INT = re.compile(r"[+-]?\d{1,19}")
_PLAIN = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d{1,3})?")
_solves = threading.BoundedSemaphore(L.MAX_CONCURRENT_SOLVES)


class FormError(MagswimError, ValueError):
    """A request the form cannot take (wrong shape, too many fields, a value too long)."""


# --------------------------------------------------------------------------- the form
@functools.lru_cache(maxsize=256)
def factor(unit: str, display: str) -> float:
    """What a value in ``unit`` is multiplied by to be in ``display`` (pint, once per pair)."""
    if not unit or not display or display == unit:
        return 1.0
    return float(Q_(1.0, unit).to(display).magnitude)


def _conv(spec) -> float:
    return factor(spec.unit, spec.display or spec.unit)


def pretty_unit(unit: str) -> str:
    """A unit as shown on screen: ``mN*m`` -> ``mN·m``, ``kg/m^3`` -> ``kg/m³``."""
    return (unit or "").replace("*", "·").replace("^2", "²").replace("^3", "³").replace("um", "µm") \
        if unit != "1/min" else "1/min"


def field_text(path: str, value) -> dict:
    """How a value is shown in the form: ``text`` (the number in the display unit, or the word),
    and ``exact``, what is sent back when the text was not edited (it loads back bit for bit)."""
    spec = SPECS[path]
    if value is None:
        return {"text": "", "exact": ""}
    if isinstance(value, tuple):
        t = ", ".join(str(v) for v in value)
        return {"text": t, "exact": t}
    if isinstance(value, str) or isinstance(value, bool):
        return {"text": str(value), "exact": str(value)}
    if isinstance(value, int) and spec.kind == "int":
        return {"text": str(value), "exact": str(value)}
    v = float(value)
    if not spec.unit:
        return {"text": f"{v:.10g}", "exact": repr(v)}
    return {"text": f"{v * _conv(spec):.10g}", "exact": format_quantity(v, spec.unit, spec.display)}


def form_values(design: Design) -> dict:
    """{path: {text, exact}} of every field of ``design``, and its name."""
    out = {path: field_text(path, v) for path, v, _spec, _default in field_rows(design)}
    return {"name": design.name, "values": out}


@functools.lru_cache(maxsize=1)
def schema() -> dict:
    """The form: one entry per section and field, from ``SECTIONS`` and each section's ``specs()``
    (as ``magswim info --json`` serialises them), plus the output table's columns."""
    from ..analysis.outputs import OUTPUTS

    sections = []
    default = Design()
    for key, cls in SECTIONS.items():
        fields = []
        for name, spec in cls.specs().items():
            path = f"{key}.{name}"
            c = _conv(spec)
            disp = spec.display or spec.unit
            fields.append({
                "path": path, "kind": spec.kind, "unit": spec.unit, "display_unit": disp,
                "display_label": pretty_unit(disp), "limits": spec.allowed(), "doc": spec.doc, "source": spec.source,
                "optional": spec.optional, "choices": list(spec.choices),
                "plausible": [spec.plausible[0] * c, spec.plausible[1] * c] if spec.plausible else None,
                "default": field_text(path, default.get(path))["text"],
            })
        sections.append({"name": key, "doc": (cls.__doc__ or "").strip().splitlines()[0], "fields": fields})
    outputs = [{"name": o.name, "label": o.label, "unit": o.display or o.unit,
                "unit_label": pretty_unit(o.display or ("" if o.unit == "1" else o.unit)), "doc": o.description}
               for o in OUTPUTS if o.label]
    return {"sections": sections, "outputs": outputs, "limits": {
        "max_field_chars": L.MAX_FIELD_CHARS, "max_upload_bytes": L.MAX_UPLOAD_BYTES,
        "max_sweep_points": L.MAX_SWEEP_POINTS, "max_vary": L.MAX_VARY}}


# --------------------------------------------------------------------------- form -> design
def raw_value(path: str, text):
    """What the core is handed for the text typed into ``path``'s field: a number typed without
    a unit gets the field's display unit; an integer field's digits become an int; an
    orientation's signs a list; an empty optional field ``None`` (derived)."""
    spec = SPECS[path]
    if not isinstance(text, str):
        if isinstance(text, bool) or text is None:
            return text
        if isinstance(text, (int, float)):
            text = repr(text)
        else:
            raise FormError(f"{path}: must be text typed into the field; instead received a {type(text).__name__}")
    if len(text) > L.MAX_FIELD_CHARS:
        return text  # the core refuses it with its own message (a value is at most 100 characters)
    s = text.strip()
    if s == "" and spec.optional:
        return None
    if spec.kind == "int":
        if _INT.fullmatch(s):
            return int(s)
        if _PLAIN.fullmatch(s):
            return float(s)
        return s
    if spec.kind == "orientation":
        if s in ("repulsive", "attractive") or not s:
            return s
        parts = [p for p in re.split(r"[\s,]+", s.strip("[]() ")) if p]
        if parts and len(parts) <= 64 and all(_INT.fullmatch(p) for p in parts):
            return [int(p) for p in parts]
        return s
    if spec.kind in ("quantity", "quantity_or_auto") and _PLAIN.fullmatch(s):
        disp = spec.display or spec.unit
        return f"{s} {disp}" if disp else s
    return s


def _check_form(values) -> dict:
    if not isinstance(values, dict):
        raise FormError(f"values: must be an object of field paths to text; instead received a {type(values).__name__}")
    if len(values) > L.MAX_FIELDS:
        raise FormError(f"values: must hold at most {L.MAX_FIELDS} fields; instead received {len(values)}")
    unknown = [k for k in values if k not in SPECS]
    if unknown:
        import difflib

        k = str(unknown[0])[:80]
        close = difflib.get_close_matches(k, list(SPECS), n=1)
        raise FormError(f"{k}: not a field of the design" + (f"; did you mean {close[0]!r}?" if close else ""))
    return values


def _field_of(message: str) -> str | None:
    head = message.split(" ", 1)[0].rstrip(":")
    return head if head in SPECS else None


#: parsed field values, by (path, raw): a form is posted whole at every edit, and all but one
#: field are what they were (pint parses a unit in about 0.1 ms; 57 fields each time add up)
_PARSED: "collections.OrderedDict" = collections.OrderedDict()
_PARSED_SIZE = 20_000
_parsed_lock = threading.Lock()


def parse_field(path: str, raw):
    """:func:`magswim.design.fields.parse_value` of ``raw`` for ``path`` (SI), remembered."""
    try:
        key = (path, type(raw).__name__, tuple(raw) if isinstance(raw, list) else raw)
        hash(key)
    except TypeError:
        key = None
    if key is not None and (not isinstance(raw, str) or len(raw) <= L.MAX_FIELD_CHARS):
        with _parsed_lock:
            hit = _PARSED.get(key)
        if hit is not None:
            if isinstance(hit, DesignError):  # a new exception each time (a raised one keeps its frames)
                raise DesignError(hit.field, hit.value, hit.allowed, hit.hint)
            return hit[0]
    else:
        key = None
    try:
        value = parse_value(path, raw, SPECS[path])
    except DesignError as exc:
        if key is not None:
            with _parsed_lock:
                _PARSED[key] = DesignError(exc.field, exc.value, exc.allowed, exc.hint)
        raise
    if key is not None:
        with _parsed_lock:
            _PARSED[key] = (value,)
            while len(_PARSED) > _PARSED_SIZE:
                _PARSED.popitem(last=False)
    return value


def build(values: dict, name: str = "design") -> tuple[Design | None, dict, dict, list]:
    """A design from the form's ``values`` ({path: text}; missing fields keep the default).

    Returns (design or None, errors {path: message}, warnings {path: [message]}, general
    [message]). Each field is parsed alone first (:func:`parse_field`), so that every invalid
    field gets its message; then the design is built from the parsed values with
    :meth:`magswim.Design.with_changes`, which adds the checks across fields. The plausibility
    warnings are the core's (:func:`magswim.design.fields.plausibility_warning`), made from the
    text as typed."""
    values = _check_form(values)
    if not isinstance(name, str):
        raise FormError(f"name: must be text; instead received a {type(name).__name__}")
    raws = {p: raw_value(p, t) for p, t in values.items()}
    errors: dict[str, str] = {}
    parsed: dict[str, Any] = {}
    for path, raw in raws.items():
        try:
            parsed[path] = parse_field(path, raw)
        except DesignError as exc:
            errors[path] = str(exc)
        else:
            bound = L.SOLVER_BOUNDS.get(path)
            if bound is not None and isinstance(parsed[path], (int, float)) and parsed[path] > bound:
                got = f"{parsed[path]:,}" if isinstance(parsed[path], int) else repr(raw)  # an integer field: as one
                errors[path] = (f"{path}: the web app solves with at most {bound:,} (a solve here must stay short); "
                                f"instead received {got}. Use 'magswim simulate' for more")
    warns: dict[str, list[str]] = {}
    general: list[str] = []
    design = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            base = Design(name=name)
        except DesignError as exc:
            errors["name"] = str(exc)
            base = Design()
        if not errors:
            try:
                design = base.with_changes(parsed)
            except DesignError as exc:
                errors[exc.field if exc.field in SPECS else "name" if exc.field == "name" else "_"] = str(exc)
            except MagswimError as exc:
                errors["_"] = str(exc)
    for path, raw in raws.items():
        if path in parsed:
            msg = plausibility_warning(path, parsed[path], raw, SPECS[path])
            if msg:
                warns.setdefault(path, []).append(msg)
    for w in caught:  # anything else the core warned about while building
        if not issubclass(w.category, MagswimWarning) or issubclass(w.category, MagswimNote):
            continue
        msg = str(w.message)
        where = _field_of(msg)
        if where in parsed and msg == plausibility_warning(where, parsed[where], parsed[where], SPECS[where]):
            continue  # said above, in the words of the text as typed
        if where:
            if msg not in warns.setdefault(where, []):
                warns[where].append(msg)
        elif msg not in general:
            general.append(msg)
    if "_" in errors:
        general.insert(0, errors.pop("_"))
        design = None
    return design, errors, warns, general


# --------------------------------------------------------------------------- result -> browser
def _thin(n: int) -> np.ndarray:
    if n <= L.MAX_PLOT_POINTS:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, L.MAX_PLOT_POINTS).round().astype(int))


def _list(a, scale: float = 1.0, idx=None) -> list:
    """Values for a plot: scaled, rounded to 6 significant digits, NaN and infinities as None."""
    a = np.asarray(a, float) * scale
    if idx is not None:
        a = a[idx]
    with np.errstate(all="ignore"):
        mag = np.where(np.isfinite(a) & (a != 0), np.floor(np.log10(np.abs(a))), 0.0)
        factor = 10.0 ** (5 - mag)
        r = np.round(a * factor) / factor
    ok = np.isfinite(r)
    out = r.tolist()
    if not ok.all():
        out = [v if good else None for v, good in zip(out, ok.tolist())]
    return out


def bulk_range(series: list[np.ndarray], ratio: float = 1.6):
    """The y range of a plot by the bulk of its curves, not a narrow spike (the rule of
    :func:`magswim.viz.style.clip_spikes`: 2nd-98th percentiles, a quarter span either side);
    None when nothing needs clipping."""
    vals = [np.asarray(v, float) for v in series]
    allv = np.concatenate([v[np.isfinite(v)] for v in vals])
    if allv.size == 0:
        return None
    lo = min(np.nanpercentile(v, 2) for v in vals)
    hi = max(np.nanpercentile(v, 98) for v in vals)
    span = hi - lo
    if not span > 0 or allv.max() - allv.min() <= ratio * span:
        return None
    near = allv[(allv >= lo - 0.25 * span) & (allv <= hi + 0.25 * span)]
    a, b = float(near.min()), float(near.max())
    m = 0.06 * (b - a)
    return [a - m, b + m]


def robot_torques(result) -> tuple[float, float]:
    """Peak resisting torque [N m] of all the flaps together, (flaps frozen at rest, flaps moving):
    the pipeline's ``peak_torque_frozen_robot_Nm`` and ``peak_torque_robot_Nm`` (eq. 10 summed over
    the flaps with their phase offsets)."""
    sc = result.scalars
    return max(0.0, float(sc["peak_torque_frozen_robot_Nm"])), max(0.0, float(sc["peak_torque_robot_Nm"]))


def pretty(value: float, unit: str, display: str) -> str:
    """:func:`magswim.units.pretty` with the unit as shown on screen (mN·m, µm)."""
    if not unit:
        return f"{value:.4g}"
    shown = display or unit
    return f"{value * factor(unit, shown):.4g} {pretty_unit(shown)}"


def design_warnings(result) -> dict[str, list[str]]:
    """Warnings the result gives about the design, by field: the motor stalls, the flap goes
    through the wall, the spindle runs faster than the motor can."""

    out: dict[str, list[str]] = {}
    d = result.design
    if "time" in result.timeseries.dims:
        frozen, moving = robot_torques(result)
        stall = d.drive.stall_torque
        if max(frozen, moving) > stall:
            which = " and ".join(w for w, v in (("frozen at rest (start-up)", frozen), ("moving", moving)) if v > stall)
            out.setdefault(FIELD_OF["stall"], []).append(
                f"motor stall: the peak torque of all {d.body.n_flaps} flaps, {pretty(frozen, 'N*m', 'mN*m')} with "
                f"the flaps frozen and {pretty(moving, 'N*m', 'mN*m')} moving, exceeds drive.stall_torque = "
                f"{pretty(stall, 'N*m', 'mN*m')} ({which})")
    pen = result.scalars.get("max_penetration_m")
    tol = d.derived.penetration_tolerance
    if pen is None and result.status in ("penetrated", "stopped"):
        out.setdefault(FIELD_OF["penetration"], []).append(f"penetration: {result.message or result.status}")
    elif pen is not None and pen > tol * (1 + 1e-9):
        out.setdefault(FIELD_OF["penetration"], []).append(
            f"penetration: the flap magnet goes {pretty(pen, 'm', 'um')} below the wall, beyond the "
            f"tolerance {pretty(tol, 'm', 'um')}" + (f" ({result.message})" if not result.ok else ""))
    if d.drive.frequency > d.drive.max_frequency:
        out.setdefault(FIELD_OF["speed"], []).append(
            f"drive.frequency = {d.drive.frequency:g} Hz is above the motor's maximum drive.max_frequency = "
            f"{d.drive.max_frequency:g} Hz")
    return out


def penetration_status(result) -> str:
    pen = result.scalars.get("max_penetration_m")
    if pen is None:
        return (f"the flap went through the wall: {result.message}" if result.status in ("penetrated", "stopped")
                else "penetration: not computed")
    tol = result.design.derived.penetration_tolerance
    word = "within" if pen <= tol * (1 + 1e-9) else "BEYOND"
    return f"max penetration {pretty(pen, 'm', 'um')}, {word} the tolerance {pretty(tol, 'm', 'um')}"


def outputs_table(result) -> list[dict]:
    from ..analysis.outputs import OUTPUTS

    rows = []
    for o in OUTPUTS:
        if o.label is None:
            continue
        v = result.scalars.get(o.name)
        if v is not None and o.display and o.display != o.unit:
            v = float(v) * factor(o.unit, o.display)
        rows.append({"name": o.name, "label": o.label, "unit": pretty_unit(o.display or ("" if o.unit == "1" else o.unit)),
                     "value": None if v is None or not math.isfinite(float(v)) else float(v)})
    return rows


def series(result) -> dict:
    """Figs. 6-8 of the steady window, in display units: time [ms], z - z0 [mm], forces [mN],
    torques [mN m], absorbed power [mW], and the frozen-flap torque over a revolution [deg]."""
    ts = result.timeseries
    t = ts["time"].values
    idx = _thin(len(t))
    out = {"t_ms": _list(t - t[0], 1e3, idx), "deflection_mm": _list(ts["deflection"].values, 1e3, idx)}
    for k in ("F_m", "F_e", "F_f", "F_c"):
        out[k] = _list(ts[k].values, 1e3, idx)
    for k in ("T_paper", "T_complete", "T_frozen"):
        out[k] = _list(ts[k].values, 1e3, idx)
    out["P_abs"] = _list(ts["P_abs"].values, 1e3, idx)
    out["force_range"] = bulk_range([ts[k].values * 1e3 for k in ("F_m", "F_e", "F_f", "F_c")])
    phi = ts["angle"].values
    ia = _thin(len(phi))
    out["angle_deg"] = _list(phi, 180 / math.pi, ia)
    out["T_frozen_revolution"] = _list(ts["T_frozen_revolution"].values, 1e3, ia)
    out["T_frozen_complete_revolution"] = _list(ts["T_frozen_complete_revolution"].values, 1e3, ia)
    return out


def animation(result, frames: int = L.ANIMATION_FRAMES) -> dict:
    """The flap beating, from :func:`magswim.viz.animation.animation_frames` (mm, rad): per frame
    the flap midline of eq. (1), the magnet height and the rotor angle, and the still geometry."""
    from ..physics.beam import deflection_at
    from ..viz.animation import animation_frames

    d = result.design
    der = d.derived
    st = animation_frames(result, frames=frames, periods=2)
    lam, length, z0 = der.magnet_position, d.flap.length, der.rest_position
    xs = np.linspace(0.0, length, 25)
    shape = np.array([deflection_at(float(x), 1.0, lam) for x in xs])  # eq. (1) is linear in the deflection
    mid = [_list(z0 + (z - z0) * shape, 1e3) for z in st["z"]]
    return {
        "t_ms": _list(st["t"], 1e3), "z_mm": _list(st["z"], 1e3), "phase": _list(st["phase"]), "midline_z_mm": mid,
        "x_mm": _list(xs, 1e3), "lambda_mm": lam * 1e3, "length_mm": length * 1e3, "z0_mm": z0 * 1e3,
        "magnet": {"length_mm": d.magnets.length * 1e3, "width_mm": d.magnets.width * 1e3,
                   "thickness_mm": d.magnets.thickness * 1e3},
        "rotor": {"radius_mm": d.rotor.diameter / 2 * 1e3, "thickness_mm": d.rotor.thickness * 1e3,
                  "magnet_radius_mm": der.magnet_radius * 1e3, "n_magnets": d.rotor.n_magnets,
                  "signs": list(der.rotor_signs)},
        "flap": {"width_mm": d.flap.width * 1e3, "thickness_mm": d.flap.thickness * 1e3},
        "frequency_Hz": d.drive.frequency, "tau_m_ms": der.tau_m * 1e3,
    }


def solve(design: Design):
    """``magswim.simulate(design)``, at most :data:`~magswim.web.limits.MAX_CONCURRENT_SOLVES` at
    once."""
    import magswim

    with _solves:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MagswimWarning)
            return magswim.simulate(design)


def result_payload(result, with_animation: bool = True) -> dict:
    has_series = "time" in result.timeseries.dims
    out: dict[str, Any] = {
        "status": result.status, "ok": result.ok, "message": result.message, "outputs": outputs_table(result),
        "penetration": penetration_status(result), "solve_ms": round(result.solver.get("wall_time_s", 0) * 1e3, 2),
        "engine": result.solver.get("engine"), "regime": result.solver.get("regime"),
        "stall_torque_mNm": result.design.drive.stall_torque * 1e3, "n_flaps": result.design.body.n_flaps,
    }
    if has_series:
        out["series"] = series(result)
        frozen, moving = robot_torques(result)
        out["robot_torque"] = {"frozen_mNm": frozen * 1e3, "moving_mNm": moving * 1e3,
                               "text": f"all flaps: {pretty(frozen, 'N*m', 'mN*m')} frozen, {pretty(moving, 'N*m', 'mN*m')} moving"}
        if with_animation:
            out["animation"] = animation(result)
    return out


def evaluate(values: dict, name: str = "design", with_animation: bool = True) -> dict:
    """The studio's answer to one edit: errors and warnings by field, and the result when the
    design is valid (what ``POST /api/design/evaluate`` returns)."""
    t0 = time.perf_counter()
    design, errors, warns, general = build(values, name)
    out: dict[str, Any] = {"valid": design is not None, "errors": errors, "warnings": warns, "general": general}
    if design is not None:
        out["derived"] = {p: _derived_text(design, p) for p in SPECS if SPECS[p].optional and design.get(p) is None}
        try:
            result = solve(design)
        except MagswimError as exc:
            out["general"].append(str(exc))
            out["result"] = None
        else:
            out["result"] = result_payload(result, with_animation)
            for path, msgs in design_warnings(result).items():
                warns.setdefault(path, []).extend(msgs)
    out["elapsed_ms"] = round((time.perf_counter() - t0) * 1e3, 2)
    return out


def _derived_text(design: Design, path: str) -> str:
    """The value a derived-by-default field takes (shown greyed in its empty field)."""
    key = path.split(".", 1)[1]
    v = getattr(design.derived, key, None)
    if v is None and path == "contact.band":
        v = design.derived.contact_band
    if v is None:
        return ""
    spec = SPECS[path]
    return f"{float(v) * _conv(spec):.10g}" if spec.unit else f"{float(v):.10g}"


def result_of(values: dict, name: str):
    """The design of a form and its result; a DesignError when the form is invalid."""
    design, errors, _w, general = build(values, name)
    if design is None:
        first = next(iter(errors.values()), None) or (general[0] if general else "the design is invalid")
        raise FormError(first)
    return design, solve(design)
