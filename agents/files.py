"""Data files of the agents: npz and JSON, written atomically, read without pickle."""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


def jsonable(value: Any) -> Any:
    """``json.dumps`` default: numpy scalars and arrays as plain values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def write_atomic(path: str | Path, write: Any) -> None:
    """Write through a temporary file in the same folder, then rename: a reader sees the old
    file or the whole new one, never a truncated one. ``write(fh)`` gets a binary file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        # os.open with mode 0o666 honours the umask (mkstemp would make the file 0600)
        with os.fdopen(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), "wb") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_npz_atomic(path: str | Path, arrays: Mapping[str, np.ndarray]) -> None:
    write_atomic(path, lambda fh: np.savez(fh, **{k: np.asarray(v) for k, v in arrays.items()}))


def write_json_atomic(path: str | Path, data: Any) -> None:
    text = json.dumps(data, indent=2, default=jsonable) + "\n"
    write_atomic(path, lambda fh: fh.write(text.encode("utf-8")))


def read_npz(path: str | Path) -> dict[str, np.ndarray]:
    """All arrays of an npz file, without pickle (object arrays are refused)."""
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}
