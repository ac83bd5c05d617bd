"""The rows of a sweep in DIR/rows.csv, appended as points finish; a re-run reads them back
to skip the finished points."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

ROWS = "rows.csv"


class RowStore:
    """DIR/rows.csv with a fixed header: axes, the fixed columns, the checks' columns."""

    def __init__(self, out: Path, columns: list[str]) -> None:
        self.path = out / ROWS
        self.columns = columns
        out.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size > 0:
            with self.path.open(newline="", encoding="utf-8") as fh:
                header = next(csv.reader(fh), [])
            if header != columns:
                raise ValueError(f"{self.path} has other columns than this sweep (another "
                                 "sweep file, or an edited one): use another --out DIR")
        else:
            with self.path.open("w", newline="", encoding="utf-8") as fh:
                csv.writer(fh).writerow(columns)

    def append(self, row: dict[str, Any]) -> None:
        """Write one row and flush it (a killed sweep keeps every finished point)."""
        with self.path.open("a", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerow([_cell(row.get(c)) for c in self.columns])

    def rows(self) -> list[dict[str, Any]]:
        """The newest row of every point so far (a re-run appends a point that had an error
        row again), values parsed back (numbers, booleans, empty = None)."""
        with self.path.open(newline="", encoding="utf-8") as fh:
            newest = {str(r["id"]): {k: _parse(v) for k, v in r.items()}
                      for r in csv.DictReader(fh)}
        return list(newest.values())

    def finished_ids(self) -> set[str]:
        """Ids of the points whose newest row is ok: a re-run skips them, and runs the error
        rows again."""
        return {str(r["id"]) for r in self.rows() if r.get("status") == "ok"}


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(round(v, 6))
    if isinstance(v, (list, dict, tuple)):
        return json.dumps(v)
    return str(v)


def _parse(s: str) -> Any:
    if s == "":
        return None
    if s in ("true", "false"):
        return s == "true"
    for conv in (int, float):
        try:
            return conv(s)
        except ValueError:
            pass
    return s
