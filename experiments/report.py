"""Writing result tables: one home for the file formats."""

from __future__ import annotations

from pathlib import Path

import pandas as pd


def write_table(table: pd.DataFrame, directory: Path, stem: str, caption: str,
                floatfmt: str = ".6g") -> None:
    """``table`` as ``<stem>.csv`` and ``<stem>.md`` (the caption, then a Markdown table)."""
    directory.mkdir(parents=True, exist_ok=True)
    table.to_csv(directory / f"{stem}.csv", index=False)
    (directory / f"{stem}.md").write_text(
        caption + "\n\n" + table.to_markdown(index=False, floatfmt=floatfmt) + "\n")
