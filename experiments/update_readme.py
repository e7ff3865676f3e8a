"""Splice the harness's README-ready tables and one figure into README.md.

``python -m experiments.update_readme [--results DIR]`` after
``python -m experiments.reproduce_paper``: replaces everything between the markers
``<!-- results:start -->`` and ``<!-- results:end -->`` in README.md with
``DIR/README_tables.md`` and copies the figures it links, and the Table 2 roll figure, to
``docs/figures/`` (``results/`` is not versioned), so that the README's numbers are always the
harness's, never typed by hand; and regenerates the table of the env's make keywords between
``<!-- kwargs:start -->`` and ``<!-- kwargs:end -->`` (:mod:`truck_env.kwargs_doc`).
"""

from __future__ import annotations

import argparse
import re
import shutil
from collections.abc import Sequence
from pathlib import Path

START = "<!-- results:start -->"
END = "<!-- results:end -->"
KWARGS_START = "<!-- kwargs:start -->"
KWARGS_END = "<!-- kwargs:end -->"
FIGURE = "fig06b_random_roll.png"
"""The figure shown in the README: roll on the Table 2 random road, every controller."""


def splice(readme: str, tables_md: str, start: str = START, end: str = END) -> str:
    """Return ``readme`` with the text between the markers replaced by ``tables_md``."""
    head, sep, rest = readme.partition(start)
    if not sep:
        raise ValueError(f"README has no {start!r} marker")
    _, sep, tail = rest.partition(end)
    if not sep:
        raise ValueError(f"README has no {end!r} marker after {start!r}")
    return f"{head}{start}\n{tables_md.strip()}\n{end}{tail}"


def with_kwargs_table(readme: str) -> str:
    """``readme`` with the make-keyword table regenerated (truck_env.kwargs_doc)."""
    from truck_env.kwargs_doc import markdown_table

    return splice(readme, markdown_table(), KWARGS_START, KWARGS_END)


PNG_LINK = re.compile(r"\]\(([^)\s]+\.png)\)")


def relink_figures(tables_md: str, results: Path, figures: Path) -> str:
    """Copy every PNG the snippet links from ``results`` to ``figures`` and relink it there."""
    def copy(match: re.Match[str]) -> str:
        name = Path(match.group(1)).name
        shutil.copyfile(results / name, figures / name)
        return f"]({figures.as_posix()}/{name})"

    return PNG_LINK.sub(copy, tables_md)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="update_readme", description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=Path("results"),
                   help="folder of a reproduce_paper run (default results/)")
    p.add_argument("--readme", type=Path, default=Path("README.md"),
                   help="the README to update in place (default README.md)")
    args = p.parse_args(argv)
    figures = Path("docs") / "figures"
    (args.readme.parent / figures).mkdir(parents=True, exist_ok=True)
    tables = (args.results / "README_tables.md").read_text()
    tables = relink_figures(tables, args.results, args.readme.parent / figures)
    tables = tables.replace(f"]({(args.readme.parent / figures).as_posix()}/",
                            f"]({figures.as_posix()}/")
    readme = with_kwargs_table(splice(args.readme.read_text(), tables))
    args.readme.write_text(readme)
    shutil.copyfile(args.results / FIGURE, args.readme.parent / figures / FIGURE)
    # the README's own prose links harness figures too (paper_vs_ours, robustness): refresh
    # every linked one that this run made, so that no figure is older than the tables
    for link in PNG_LINK.findall(readme):
        name = Path(link).name
        if Path(link).parent == figures and (args.results / name).is_file():
            shutil.copyfile(args.results / name, args.readme.parent / figures / name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
