"""Writing result tables: one home for the file formats."""

from __future__ import annotations

import argparse
import csv
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd


def counts(successes: Iterable[int], runs: Iterable[int]) -> list[str]:
    """Successes as counts of the runs ("9/10"): a share alone hides how few runs it is of."""
    return [f"{int(k)}/{int(n)}" for k, n in zip(successes, runs, strict=True)]


SPREAD = "median [25 %, 75 %]"  # what a column of :func:`spreads` holds, for its header


def spreads(medians: Iterable[float], q25: Iterable[float], q75: Iterable[float],
            fmt: str = ".4g") -> list[str]:
    """Medians with their interquartile range ("0.2 [0.1, 0.4]": the 25 % and 75 % quantiles);
    empty where there is no value (no run to take it over)."""
    return ["" if np.isnan(m) else f"{m:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]"
            for m, lo, hi in zip(medians, q25, q75, strict=True)]


def quartiles(values: pd.Series) -> tuple[float, float, float]:
    """Median, 25 % and 75 % quantiles of ``values`` (NaN for none)."""
    values = values.astype(float)
    return values.median(), values.quantile(0.25), values.quantile(0.75)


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


def read_runs(path: Path, parser: argparse.ArgumentParser) -> pd.DataFrame:
    """The rows a benchmark wrote to ``path`` (:func:`gather_rows`), for writing its tables
    again; a usage error through ``parser`` when there is no such file."""
    if not path.is_file():
        parser.error(f"no runs file {path}; run the benchmark first (without --summarise)")
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        parser.error(f"the runs file {path} has no runs")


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
