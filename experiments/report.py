"""Tables as data, rendered as terminal text, Markdown and CSV, and the JSON writer.

A :class:`Table` holds its cells already in display units (mm, deg, kN, kW, %), with the unit
in each column name; ``None`` is an empty cell. Rendering never changes a number's value, only
its formatting (``digits`` significant decimals), so the CSV carries full precision.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

Cell = float | int | str | None


@dataclass(frozen=True)
class Table:
    """A titled table: ``columns`` names, ``rows`` of cells, free-text ``notes``."""

    key: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    digits: int = 3

    def __post_init__(self) -> None:
        for i, r in enumerate(self.rows):
            if len(r) != len(self.columns):
                raise ValueError(f"Table {self.key!r}: row {i} has {len(r)} cells; "
                                 f"{len(self.columns)} columns")

    def column(self, name: str) -> list[Cell]:
        """All cells of column ``name``."""
        j = self.columns.index(name)
        return [r[j] for r in self.rows]

    def cell(self, column: str, **match: Cell) -> Cell:
        """The one cell of ``column`` in the row whose cells equal ``match`` (by column name)."""
        idx = {c: self.columns.index(c) for c in match}
        hits = [r for r in self.rows if all(r[idx[c]] == v for c, v in match.items())]
        if len(hits) != 1:
            raise KeyError(f"Table {self.key!r}: {len(hits)} rows match {match}")
        return hits[0][self.columns.index(column)]


def fmt(value: Cell, digits: int = 3) -> str:
    """A cell as text: floats with ``digits`` decimals (below 0.1 in magnitude with ``digits``
    significant digits instead, so that 0.00042 does not print as 0.000), None/NaN empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float | np.floating):
        if not math.isfinite(value):
            return "" if math.isnan(value) else str(value)
        if value != 0.0 and abs(value) < 0.1:
            return f"{value:.{digits}g}"
        return f"{value:.{digits}f}"
    return str(value)


def to_text(table: Table) -> str:
    """Fixed-width terminal rendering with title and notes."""
    cells = [[fmt(c, table.digits) for c in r] for r in table.rows]
    widths = [max(len(h), *(len(r[j]) for r in cells)) if cells else len(h)
              for j, h in enumerate(table.columns)]
    line = "  ".join("-" * w for w in widths)
    out = [table.title, line, "  ".join(h.rjust(w) for h, w in zip(table.columns, widths,
                                                                    strict=True)), line]
    out += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    out.append(line)
    out += [f"  {n}" for n in table.notes]
    return "\n".join(out)


def to_markdown(table: Table, heading: str = "###") -> str:
    """GitHub Markdown: heading, pipe table, notes as a bullet list."""
    def esc(s: str) -> str:
        return s.replace("|", "\\|")

    out = [f"{heading} {table.title}", "",
           "| " + " | ".join(esc(c) for c in table.columns) + " |",
           "|" + "|".join("---" if i < 1 else "---:" for i in range(len(table.columns))) + "|"]
    out += ["| " + " | ".join(esc(fmt(c, table.digits)) for c in r) + " |" for r in table.rows]
    if table.notes:
        out += ["", *(f"- {n}" for n in table.notes)]
    return "\n".join(out) + "\n"


def to_csv(table: Table) -> str:
    """CSV with full float precision (repr), empty cells for None."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(table.columns)
    for r in table.rows:
        w.writerow(["" if c is None else repr(float(c)) if isinstance(c, float | np.floating)
                    else c for c in r])
    return buf.getvalue()


def write_table(table: Table, out_dir: Path) -> list[Path]:
    """Write ``<key>.md`` and ``<key>.csv`` into ``out_dir``; return the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    md, cs = out_dir / f"{table.key}.md", out_dir / f"{table.key}.csv"
    md.write_text(to_markdown(table))
    cs.write_text(to_csv(table))
    return [md, cs]


def jsonable(obj: Any) -> Any:
    """Recursively convert numpy scalars/arrays, tuples and dataclass-like objects for JSON.

    Non-finite floats become None (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


def write_json(data: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(jsonable(data), indent=1, sort_keys=False) + "\n")
    return path


def table_as_records(table: Table) -> list[dict[str, Cell]]:
    """Rows as dicts keyed by column name (for the JSON output)."""
    return [dict(zip(table.columns, r, strict=True)) for r in table.rows]


def join_markdown(tables: Sequence[Table], preamble: str = "", heading: str = "###") -> str:
    """Several tables in one Markdown document (the README snippet)."""
    parts = [preamble.rstrip() + "\n"] if preamble else []
    parts += [to_markdown(t, heading) for t in tables]
    return "\n".join(parts)
