"""Results folders: checked before work, written whole, never mixed or replaced silently."""

from __future__ import annotations

import os

import pytest

from experiments.outdir import OutputError, check_output, staged_output


def test_a_file_in_the_way_fails(tmp_path) -> None:
    f = tmp_path / "results"
    f.write_text("not a folder")
    with pytest.raises(OutputError, match="a file is in the way"):
        check_output(f, force=True)


def test_an_unwritable_parent_fails(tmp_path, monkeypatch) -> None:
    """(Via os.access: as root a read-only mode would not bind.)"""
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(OutputError, match="cannot write"):
        check_output(tmp_path / "results", force=False)


def test_the_harness_refuses_a_bad_out_before_any_rollout(tmp_path, monkeypatch) -> None:
    from experiments import reproduce_paper

    def no_work(*args, **kwargs):
        raise AssertionError("rollouts started before the output folder was checked")

    monkeypatch.setattr(reproduce_paper, "compute", no_work)
    f = tmp_path / "results"
    f.write_text("x")
    with pytest.raises(SystemExit, match="a file is in the way"):
        reproduce_paper.main(["--quick", "--no-agent", "--no-figures", "--no-progress",
                              "--out", str(f)])


def test_a_previous_run_is_kept_unless_forced_and_then_replaced_whole(tmp_path) -> None:
    out = tmp_path / "results"
    with staged_output(out) as tmp:
        (tmp / "a.md").write_text("first run")
        (tmp / "only_in_first.csv").write_text("stale")
    with pytest.raises(OutputError, match="previous run"):
        check_output(out, force=False)
    with staged_output(out, force=True) as tmp:
        (tmp / "a.md").write_text("second run")
    assert (out / "a.md").read_text() == "second run"
    assert not (out / "only_in_first.csv").exists()  # nothing of the first run is left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_a_failure_while_writing_leaves_the_previous_run_intact(tmp_path) -> None:
    out = tmp_path / "results"
    with staged_output(out) as tmp:
        (tmp / "a.md").write_text("good run")
    with pytest.raises(RuntimeError), staged_output(out, force=True) as tmp:
        (tmp / "a.md").write_text("half")
        raise RuntimeError("disk full")
    assert (out / "a.md").read_text() == "good run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]  # no temporary left
