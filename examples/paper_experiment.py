"""The paper's experiment from Python: what ``trajopt run paper-quick`` does, step by step.

    python examples/paper_experiment.py [EXPERIMENT] [OUT]

EXPERIMENT is a bundled experiment (``paper-quick``, ``paper``, ...) or a TOML file; OUT the
parent of the run directory (default ``runs``). Finished runs are kept: run it again to resume.
"""

import sys
from pathlib import Path

from experiments import config, sweep
from experiments.tables import write_tables


def main() -> None:
    """Run (or resume) the experiment, then write and print its tables."""
    experiment = config.load(sys.argv[1] if len(sys.argv) > 1 else "paper-quick")
    outcome = sweep.sweep(experiment, Path(sys.argv[2] if len(sys.argv) > 2 else "runs"), jobs=2)
    print(f"{outcome.total} runs: {outcome.done} now, {outcome.skipped} before, "
          f"{len(outcome.failed)} failed")
    summary = write_tables(outcome.run_dir)      # tables/runs.csv, tables/summary.{csv,md,tex}
    print(summary.to_string(index=False))


if __name__ == "__main__":  # the runner's worker processes import this file again
    main()
