"""Regenerate the tables of docs/PIPELINE.md from the single sources (interfaces.TOPICS,
PARAMETER_SPECS, NODE_PARAMETER_SPECS):  python docs/update_tables.py"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vehicle_passenger.interfaces import topic_table_markdown  # noqa: E402
from vehicle_passenger.model.parameters import parameter_table_markdown  # noqa: E402
from vehicle_passenger.nodes.parameters import node_parameter_table_markdown  # noqa: E402

TABLES = {"topics": topic_table_markdown, "model-parameters": parameter_table_markdown,
          "node-parameters": node_parameter_table_markdown}
DOC = ROOT / "docs" / "PIPELINE.md"


def render(text: str) -> str:
    for name, table in TABLES.items():
        pattern = re.compile(rf"(<!-- BEGIN {name} -->\n)(?:.*?\n)?(<!-- END {name} -->)", re.S)
        text = pattern.sub(lambda m: m.group(1) + table() + "\n" + m.group(2), text)
    return text


if __name__ == "__main__":
    DOC.write_text(render(DOC.read_text(encoding="utf-8")), encoding="utf-8")
