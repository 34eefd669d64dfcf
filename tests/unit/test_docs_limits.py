"""docs/inputs.md carries the admission table generated from the field specifications."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_inputs_doc_has_the_current_limits_table():
    spec = importlib.util.spec_from_file_location("field_limits", ROOT / "scripts" / "field_limits.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.table() in (ROOT / "docs" / "inputs.md").read_text()
