"""Design files: TOML, one table per section, values with units as strings.

``load_design`` parses with the standard library (``tomllib``); ``save_design``
writes every field (derived-by-default fields are omitted, so they stay derived)
in its display unit whenever that round-trips exactly, otherwise in SI.
``update_design_file`` changes fields in place and keeps the file's comments.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import tomllib
import warnings
from pathlib import Path
from typing import Any

import tomlkit

from ..errors import DesignError, DesignFileError, MagswimNote
from ..units import format_quantity
from .fields import _caller_level, unknown_key_error
from .schema import SECTIONS, Design, spec_of

TOP_LEVEL = ("name", *SECTIONS)

#: the largest design file read (a design is a few kB; anything this large is not one)
MAX_FILE_BYTES = 1_000_000


def design_from_mapping(data: dict[str, Any], name: str | None = None) -> Design:
    """Build a :class:`Design` from a nested mapping (as read from TOML)."""
    sections = {}
    for key, value in data.items():
        if key == "name":
            continue
        if key not in SECTIONS:
            raise unknown_key_error("", key, list(TOP_LEVEL), value)
        if not isinstance(value, dict):
            raise DesignError(key, value, f"a table [{key}] of fields")
        sections[key] = SECTIONS[key].from_mapping(value)
    nm = data.get("name", name or "design")
    if not isinstance(nm, str):
        raise DesignError("name", nm, "a string")
    return Design(name=nm, **sections)


def load_design(path: str | Path) -> Design:
    """Read a design file. Errors name the file, the field and what is allowed."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise DesignFileError(f"{path}: {size:,} bytes; a design file is at most {MAX_FILE_BYTES:,} bytes")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DesignFileError(f"{path}: no such design file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DesignFileError(f"{path}: cannot be read ({exc})") from None
    return loads_design(text, name=path.stem, where=str(path))


def loads_design(text: str, name: str = "design", where: str = "<text>") -> Design:
    """Build a design from TOML text (a file's contents, a web form's upload)."""
    if len(text) > MAX_FILE_BYTES:
        raise DesignFileError(f"{where}: {len(text):,} characters; a design file is at most {MAX_FILE_BYTES:,}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignFileError(f"{where}: not valid TOML: {exc}") from None
    except RecursionError:
        raise DesignFileError(f"{where}: not a design file: arrays or tables nested too deep") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise DesignFileError(f"{where}: a value cannot be read ({str(exc)[:120]})") from None
    try:
        design = design_from_mapping(data, name=name)
    except DesignError as exc:
        raise DesignError(exc.field, exc.value, exc.allowed, (exc.hint + " " if exc.hint else "") + f"(in {where})") from None
    missing = [key for key in SECTIONS if key not in data]
    if missing:
        tables = ", ".join(f"[{k}]" for k in missing)
        warnings.warn(MagswimNote(
            f"{where} has no {tables} table{'s' if len(missing) > 1 else ''}: "
            f"{'their' if len(missing) > 1 else 'its'} fields take the defaults, the paper prototype's values "
            "(magswim info shows every value)"), stacklevel=_caller_level())
    return design


def _toml_value(path: str, value):
    spec = spec_of(path)
    if spec.kind in ("quantity", "quantity_or_auto") and isinstance(value, float):
        if not spec.unit:
            return value
        return format_quantity(value, spec.unit, spec.display)
    if isinstance(value, tuple):
        return list(value)
    return value


def design_to_toml(design: Design, header: str | None = None) -> str:
    doc = tomlkit.document()
    doc.add(tomlkit.comment(header or "magswim design file. Values: numbers in SI, or strings with units."))
    doc.add("name", design.name)
    for key in SECTIONS:
        table = tomlkit.table()
        sec = getattr(design, key)
        for f in dataclasses.fields(sec):
            value = getattr(sec, f.name)
            if value is None:
                continue
            table.add(f.name, _toml_value(f"{key}.{f.name}", value))
        doc.add(key, table)
    return tomlkit.dumps(doc)


def save_design(design: Design, path: str | Path) -> Path:
    """Write ``design`` to ``path`` (TOML). ``load_design(path) == design``."""
    path = Path(path)
    path.write_text(design_to_toml(design), encoding="utf-8")
    return path


def update_design_file(path: str | Path, changes: dict[str, Any], note: str | None = None) -> Design:
    """Change fields of a design file in place, keeping its comments and layout.

    ``changes`` maps dotted paths to values (SI floats or strings with units).
    The new design is validated before anything is written; on any error the file
    is left untouched. ``note`` is added as a comment beside each changed value
    (e.g. the calibration's source and date).
    """
    path = Path(path)
    original = path.read_text(encoding="utf-8")
    design = load_design(path)
    new_design = design.with_changes(changes)  # validates; raises before writing
    doc = tomlkit.parse(original)
    for dotted in changes:
        section, _, key = dotted.partition(".")
        value = _toml_value(dotted, new_design.get(dotted))
        if section not in doc:
            doc.add(section, tomlkit.table())
        item = tomlkit.item(value)
        stamp = note or f"updated by magswim on {_dt.date.today().isoformat()}"
        item.comment(stamp)
        doc[section][key] = item
    text = tomlkit.dumps(doc)
    check = design_from_mapping(tomllib.loads(text), name=design.name)
    if check != new_design:  # never write a file that does not load back as intended
        raise DesignFileError(f"{path}: internal error, the updated file would not load back identically")
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)  # atomic: the file is the old one or the new one, never half of either
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise DesignFileError(f"{path}: could not be updated ({exc.strerror or exc}); the file is unchanged") from None
    return new_design
