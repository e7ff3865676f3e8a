"""A results folder always holds exactly one complete run (issue 13.6).

:func:`staged_output` checks the output location *before* any work (not a file, its parent
writable, and not a previous run unless ``force``), hands out a fresh temporary folder beside
it to write into, and only when the block finishes without an error puts it in place: the old
folder (with ``force``) is moved aside, the new one renamed onto the name, the old one deleted.
A failure leaves the previous run untouched and no half-written folder behind.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


class OutputError(ValueError):
    """The output location cannot take a run (a file, not writable, or a previous run)."""


def check_output(out: Path, force: bool) -> None:
    """Raise :class:`OutputError` if ``out`` cannot receive a new run."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: a file is in the way (a results folder is needed)")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise OutputError(f"--out {out}: holds a previous run; --force replaces it (or choose "
                          "another --out)")
    parent = out.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: cannot write in {parent}")


@contextmanager
def staged_output(out: Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder to write a run into; rename it onto ``out`` at the end."""
    out = Path(out)
    check_output(out, force)
    out.resolve().parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.resolve().parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.resolve().parent))
        os.replace(out, old / out.name)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
