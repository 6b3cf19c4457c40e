"""Benchmark rows are kept as they come."""

import pandas as pd
import pytest

from experiments.report import gather_rows


def test_rows_are_on_disk_before_the_benchmark_ends(tmp_path):
    def rows():
        yield {"problem": "g01", "gap": 1e-5}
        yield {"problem": "g02", "gap": 0.25}
        raise KeyboardInterrupt

    path = tmp_path / "x_runs.csv"
    with pytest.raises(KeyboardInterrupt):
        gather_rows(rows(), path, show=False)
    kept = pd.read_csv(path)
    assert kept["problem"].tolist() == ["g01", "g02"] and kept["gap"].tolist() == [1e-5, 0.25]
    table = gather_rows(iter([{"a": 1}, {"a": 2}]), path, show=False)
    assert table["a"].tolist() == [1, 2] and pd.read_csv(path)["a"].tolist() == [1, 2]
