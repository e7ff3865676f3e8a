"""Splice the harness's README-ready tables and one figure into README.md.

``python -m experiments.update_readme [--results DIR]`` after
``python -m experiments.reproduce_paper``: replaces everything between the markers
``<!-- results:start -->`` and ``<!-- results:end -->`` in README.md with
``DIR/README_tables.md`` and copies the Table 2 roll figure to ``docs/figures/``, so that the
README's numbers are always the harness's, never typed by hand.
"""

from __future__ import annotations

import argparse
import shutil
from collections.abc import Sequence
from pathlib import Path

START = "<!-- results:start -->"
END = "<!-- results:end -->"
FIGURE = "fig06b_random_roll.png"
"""The figure shown in the README: roll on the Table 2 random road, every controller."""


def splice(readme: str, tables_md: str) -> str:
    """Return ``readme`` with the text between the markers replaced by ``tables_md``."""
    head, sep, rest = readme.partition(START)
    if not sep:
        raise ValueError(f"README has no {START!r} marker")
    _, sep, tail = rest.partition(END)
    if not sep:
        raise ValueError(f"README has no {END!r} marker after {START!r}")
    return f"{head}{START}\n{tables_md.strip()}\n{END}{tail}"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="update_readme", description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=Path("results"))
    p.add_argument("--readme", type=Path, default=Path("README.md"))
    args = p.parse_args(argv)
    tables = (args.results / "README_tables.md").read_text()
    args.readme.write_text(splice(args.readme.read_text(), tables))
    figures = args.readme.parent / "docs" / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(args.results / FIGURE, figures / FIGURE)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
