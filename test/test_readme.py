"""README.md's tables are generated from the single sources (parameters, topics)."""

from pathlib import Path

from vehicle_passenger.docs import render

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_tables_match_their_sources():
    text = README.read_text(encoding="utf-8")
    assert "<!-- BEGIN parameters -->" in text and "<!-- BEGIN topics -->" in text
    assert render(text) == text, "run `python -m vehicle_passenger.docs` to regenerate"


def test_readme_names_the_two_commands():
    text = README.read_text(encoding="utf-8")
    assert "make demo" in text and "make test" in text
