"""Writing result tables: one home for the file formats."""

from __future__ import annotations

from pathlib import Path

import pandas as pd


def write_table(table: pd.DataFrame, directory: Path, stem: str, caption: str,
                floatfmt: str = ".6g", headers: dict[str, str] | None = None,
                latex: bool = False) -> None:
    """``table`` as ``<stem>.csv`` (column names as they are) and ``<stem>.md`` (the caption,
    then a Markdown table with ``headers`` renaming the columns); with ``latex`` also
    ``<stem>.tex`` (a LaTeX table with the caption)."""
    directory.mkdir(parents=True, exist_ok=True)
    table.to_csv(directory / f"{stem}.csv", index=False)
    shown = table.rename(columns=headers or {})
    (directory / f"{stem}.md").write_text(
        caption + "\n\n" + shown.to_markdown(index=False, floatfmt=floatfmt) + "\n")
    if latex:
        (directory / f"{stem}.tex").write_text(shown.to_latex(
            index=False, float_format=f"%{floatfmt}", caption=caption, na_rep="--",
            label=f"tab:{stem}"))
