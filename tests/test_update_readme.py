"""The README's results section is replaced between its markers, nothing else."""

import pytest

from experiments.update_readme import END, START, splice


def test_splice_replaces_only_between_markers():
    readme = f"intro\n{START}\nold table\n{END}\noutro\n"
    out = splice(readme, "| new |\n")
    assert out == f"intro\n{START}\n| new |\n{END}\noutro\n"


def test_splice_without_markers_raises():
    with pytest.raises(ValueError, match="marker"):
        splice("no markers here", "x")
    with pytest.raises(ValueError, match="marker"):
        splice(f"{START} but no end", "x")
