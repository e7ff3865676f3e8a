"""The README's table of make keywords is generated from the config and stays in sync."""

from __future__ import annotations

import inspect
from pathlib import Path

from experiments.update_readme import KWARGS_END, KWARGS_START, with_kwargs_table
from truck_env.config import build_config
from truck_env.kwargs_doc import KWARGS, defaults, markdown_table

README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_make_keyword_is_documented_once() -> None:
    assert list(KWARGS) == list(inspect.signature(build_config).parameters)
    assert defaults()["force_limit_n"] == 25_000.0


def test_readme_table_is_the_generated_one() -> None:
    """Fails when a keyword, default or description changes without
    ``python -m experiments.update_readme`` (or a hand edit of the table)."""
    text = README.read_text(encoding="utf-8")
    assert KWARGS_START in text and KWARGS_END in text
    assert with_kwargs_table(text) == text
    assert markdown_table().count("\n") == len(KWARGS) + 2
