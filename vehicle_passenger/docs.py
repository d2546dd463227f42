"""The README's generated sections: parameter and topic tables come from their single sources.

``python -m vehicle_passenger.docs`` rewrites the marked sections of README.md in place;
``test/test_readme.py`` fails when README.md and the sources disagree.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from vehicle_passenger.interfaces import topic_table_markdown
from vehicle_passenger.model.parameters import parameter_table_markdown

SECTIONS = {
    "parameters": parameter_table_markdown,
    "topics": topic_table_markdown,
}


def _extra_sections() -> dict:
    """Tables owned by optional layers (e.g. node parameters), if they exist."""
    extra = {}
    try:
        from vehicle_passenger.nodes.parameters import node_parameter_table_markdown
    except ImportError:
        return extra
    extra["node-parameters"] = node_parameter_table_markdown
    return extra


def render(text: str) -> str:
    """``text`` with every ``<!-- BEGIN name -->...<!-- END name -->`` section regenerated."""
    sections = {**SECTIONS, **_extra_sections()}
    for name, make in sections.items():
        pattern = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", re.S)
        text = pattern.sub(lambda m: m.group(1) + make() + "\n" + m.group(2), text)
    return text


def main() -> int:
    readme = Path(__file__).resolve().parents[1] / "README.md"
    text = readme.read_text(encoding="utf-8")
    new = render(text)
    if new != text:
        readme.write_text(new, encoding="utf-8")
        print(f"updated {readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
