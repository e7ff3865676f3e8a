"""The README's results section is replaced between its markers, nothing else."""

import pytest

from experiments.update_readme import END, START, relink_figures, splice


def test_splice_replaces_only_between_markers():
    readme = f"intro\n{START}\nold table\n{END}\noutro\n"
    out = splice(readme, "| new |\n")
    assert out == f"intro\n{START}\n| new |\n{END}\noutro\n"


def test_splice_without_markers_raises():
    with pytest.raises(ValueError, match="marker"):
        splice("no markers here", "x")
    with pytest.raises(ValueError, match="marker"):
        splice(f"{START} but no end", "x")


def test_linked_figures_are_copied_and_relinked(tmp_path):
    results, figures = tmp_path / "results", tmp_path / "figs"
    results.mkdir()
    figures.mkdir()
    (results / "fig.png").write_bytes(b"png")
    out = relink_figures("see ![x](results/fig.png) here", results, figures)
    assert out == f"see ![x]({figures.as_posix()}/fig.png) here"
    assert (figures / "fig.png").read_bytes() == b"png"
