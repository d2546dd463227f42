"""docs/PIPELINE.md carries the current generated tables (python docs/update_tables.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_pipeline_doc_tables_are_current():
    spec = importlib.util.spec_from_file_location("update_tables", ROOT / "docs" /
                                                  "update_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    text = (ROOT / "docs" / "PIPELINE.md").read_text(encoding="utf-8")
    assert module.render(text) == text, "run python docs/update_tables.py"
    for table in module.TABLES.values():
        assert table() in text
