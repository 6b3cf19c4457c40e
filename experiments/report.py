"""Writing result tables: one home for the file formats."""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path

import pandas as pd


def write_table(table: pd.DataFrame, directory: Path, stem: str, caption: str,
                floatfmt: str = ".6g", headers: dict[str, str] | None = None,
                latex: bool = False, shown: pd.DataFrame | None = None) -> None:
    """``table`` as ``<stem>.csv`` (column names as they are) and ``<stem>.md`` (the caption,
    then a Markdown table with ``headers`` renaming the columns); with ``latex`` also
    ``<stem>.tex`` (a LaTeX table with the caption). ``shown`` (default ``table``) is what the
    Markdown and LaTeX tables show."""
    directory.mkdir(parents=True, exist_ok=True)
    table.to_csv(directory / f"{stem}.csv", index=False)
    shown = (table if shown is None else shown).rename(columns=headers or {})
    (directory / f"{stem}.md").write_text(
        caption + "\n\n" + shown.to_markdown(index=False, floatfmt=floatfmt) + "\n")
    if latex:
        (directory / f"{stem}.tex").write_text(shown.to_latex(
            index=False, float_format=f"%{floatfmt}", caption=caption, na_rep="--",
            label=f"tab:{stem}"))


def gather_rows(rows: Iterable[dict], path: Path, show: bool = True) -> pd.DataFrame:
    """The dicts of ``rows`` as they come, each appended to the CSV file ``path`` at once (a
    benchmark cut short keeps every finished row) and, with ``show``, printed; then all of them
    as one table."""
    path.parent.mkdir(parents=True, exist_ok=True)
    done: list[dict] = []
    with open(path, "w", newline="") as f:
        writer = None
        for row in rows:
            if writer is None:
                writer = csv.DictWriter(f, fieldnames=list(row))
                writer.writeheader()
            writer.writerow(row)
            f.flush()
            done.append(row)
            if show:
                print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                for k, v in row.items()), flush=True)
    return pd.DataFrame(done)
