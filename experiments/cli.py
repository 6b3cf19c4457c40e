"""The ``trajopt`` command line: list, run, table, figures, animate.

    trajopt list
    trajopt run paper-quick [--jobs 2] [--out runs] [--scheduler tcp://host:8786]
    trajopt table runs/paper-quick
    trajopt figures runs/paper-quick [--run ID]
    trajopt animate runs/paper-quick --run ID

Exit status: 0 when everything ran, 1 when some runs failed (they are recorded), 2 for bad
input or a run directory in use (nothing is started), 130 when interrupted by Ctrl-C and 143 by
SIGTERM (finished runs are kept; run again to resume).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED, EXIT_TERMINATED = 1, 2, 130, 143


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``trajopt`` console script; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    from experiments.config import ConfigError

    try:
        return args.handler(args)
    except (ConfigError, FileNotFoundError, ValueError, ImportError) as error:
        print(f"trajopt {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="trajopt", description="Trajectory planning for free-floating space robots: run "
        "experiments (scenarios × solvers × seeds) and build their tables and figures.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("list", help="list scenarios, solver types and bundled experiments",
                       description="List the scenarios, solver types and bundled experiments.")
    p.set_defaults(handler=_list)

    p = sub.add_parser("run", help="run an experiment, then build its tables and figures",
                       description="Run every unfinished run of an experiment (runs already "
                       "finished in the output directory are skipped, so an interrupted sweep "
                       "resumes), then write its tables and figures.")
    p.add_argument("experiment", help="a bundled experiment (see `trajopt list`) or a TOML file")
    p.add_argument("--jobs", type=_positive, default=None,
                   help="parallel worker processes (default: the number of CPUs)")
    p.add_argument("--out", type=Path, default=Path("runs"),
                   help="parent of the run directory OUT/<experiment> (default: runs)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster at this scheduler address (tcp://host:8786); "
                   "needs the extra [dask]")
    p.add_argument("--no-figures", action="store_true", help="write the tables only")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--solver", action="append", metavar="LABEL",
                   help="only the runs of this solver label (repeat for several); the other "
                   "runs' records are kept as they are and the tables use them all")
    p.set_defaults(handler=_run)

    p = sub.add_parser("table", help="write and print the tables of a run directory",
                       description="Write RUN_DIR/tables/ (runs.csv, summary.csv/.md/.tex) "
                       "from the run files and print the summary.")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--headline", action="store_true", help="print one compact table instead: "
                   "successes and the objective's median, a row per solver")
    p.set_defaults(handler=_table)

    p = sub.add_parser("figures", help="draw the figures of runs (PNG and PDF)",
                       description="Draw the full figure set of a run into "
                       "RUN_DIR/figures/<run>/ (default: the best run of every scenario).")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--run", dest="run_id", default=None, metavar="ID",
                       help="a run id (a file stem under RUN_DIR/runs)")
    group.add_argument("--solver", dest="solvers", action="append", default=None,
                       metavar="LABEL", help="the best run of every scenario among this "
                       "solver's runs (a label of the config; repeat for several)")
    p.add_argument("--format", dest="formats", choices=("png", "pdf"), action="append",
                   default=None, help="file format (repeat for several; default both)")
    p.set_defaults(handler=_figures)

    p = sub.add_parser("robot", help="list a URDF's joints, links and a lock list",
                       description="List a URDF's joints (type, limits, links), its links, the "
                       "candidate end-effector links and the joints to lock so that only the "
                       "chains to the given end effectors move.")
    p.add_argument("urdf", type=Path, metavar="URDF")
    p.add_argument("--ee", dest="ee_frames", action="append", default=[], metavar="LINK",
                   help="an end-effector link (repeat for each arm)")
    p.set_defaults(handler=_robot)

    p = sub.add_parser("preview", help="draw each task of a config at θ0 with its goals",
                       description="Draw the robot of each scenario of an experiment at θ0 "
                       "(base box, checked capsules) with its goals, before any solve, into "
                       "OUT/<scenario>.png.")
    p.add_argument("experiment", help="a bundled experiment or a TOML file")
    p.add_argument("--scenario", default=None, help="only this scenario of the config")
    p.add_argument("--out", type=Path, default=Path("preview"),
                   help="the directory of the pictures (default: preview)")
    p.set_defaults(handler=_preview)

    p = sub.add_parser("animate", help="write the motion of a run as a GIF",
                       description="Animate a run's motion (base box, arm capsules, targets) "
                       "into RUN_DIR/figures/<run>/motion.gif.")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--run", dest="run_id", required=True, metavar="ID", help="a run id")
    p.add_argument("--fps", type=_positive, default=10, help="frames per second (default 10)")
    p.add_argument("--out", type=Path, default=None, help="the GIF's path")
    p.set_defaults(handler=_animate)
    return parser


def _preview(args) -> int:
    from experiments.preview import preview_config

    for path in preview_config(args.experiment, args.out, args.scenario):
        print(path)
    return 0


def _robot(args) -> int:
    from trajopt.survey import survey

    print(survey(args.urdf, args.ee_frames))
    return 0


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def _list(args) -> int:
    import solvers
    from experiments import config
    from problems.catalog import SCENARIOS

    print("scenarios:")
    for name, scenario in SCENARIOS.items():
        print(f"  {name:24s} {scenario.description}")
    print("solver types (the `type` of a config's [solvers.<label>] table):")
    for name, cls in solvers.TYPES.items():
        print(f"  {name:24s} {(cls.__doc__ or '').strip().splitlines()[0]}")
    print("experiments (trajopt run NAME):")
    for name in config.bundled():
        try:
            experiment = config.load(name)
            print(f"  {name:24s} {len(experiment.runs):3d} runs  {experiment.description}")
        except (config.ConfigError, ImportError) as error:
            print(f"  {name:24s} (cannot run here: {error})")
    return 0


def _run(args) -> int:
    from experiments import config, sweep

    experiment = config.load(args.experiment)
    outcome = sweep.sweep(experiment, args.out, jobs=args.jobs, scheduler=args.scheduler,
                          progress=not args.quiet, solvers=args.solver)
    print(f"{outcome.run_dir}: {outcome.total} runs — {outcome.done} run now, "
          f"{outcome.skipped} finished before, {len(outcome.failed)} failed")
    if outcome.interrupted:
        print(f"interrupted ({outcome.signal}): the finished runs are kept; run the same "
              "command again to resume", file=sys.stderr)
        return EXIT_TERMINATED if outcome.signal == "SIGTERM" else EXIT_INTERRUPTED
    if outcome.done + outcome.skipped:
        _write_outputs(outcome.run_dir, figures=not args.no_figures)
    if outcome.failed:
        print(f"failed runs (errors in their files under {outcome.run_dir / 'runs'}): "
              f"{', '.join(outcome.failed)}", file=sys.stderr)
        return EXIT_FAILED
    return 0


def _write_outputs(run_dir: Path, figures: bool) -> None:
    from experiments import figures as fig
    from experiments.tables import write_tables

    summary = write_tables(run_dir)
    print((run_dir / "tables" / "summary.md").read_text())
    _say_flagged(summary)
    if not figures or summary.empty:
        return
    chosen = fig.choose_runs(run_dir)
    moving = (fig.two_armed(run_dir, chosen) or chosen)[0]
    # each figure set and the animation is a second or more of matplotlib: one process each,
    # on every CPU (matplotlib is not safe from threads)
    jobs = [(fig.figures, run_id) for run_id in chosen] + [(fig.animate, moving)]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(len(jobs), os.cpu_count() or 1),
                             mp_context=context) as pool:
        done = [pool.submit(draw, run_dir, run_id) for draw, run_id in jobs]
        path = [future.result() for future in done][-1]
    print(f"figures of {', '.join(chosen)} in {run_dir / 'figures'}; animation {path}")


def _table(args) -> int:
    from experiments.tables import headline, write_tables

    summary = write_tables(args.run_dir)
    print(headline(summary) if args.headline
          else (args.run_dir / "tables" / "summary.md").read_text())
    _say_flagged(summary)
    return 0


def _say_flagged(summary) -> None:
    """Name on stderr the run files a table left out."""
    for line in summary.attrs.get("flagged", []):
        print(f"left out of the table: {line}", file=sys.stderr)


def _figures(args) -> int:
    from experiments import figures as fig
    from experiments import runs

    if args.run_id:
        chosen = [args.run_id]
    elif args.solvers:
        labels = {r["solver"] for r in runs.finished(args.run_dir).values()}
        unknown = [s for s in args.solvers if s not in labels]
        if unknown:
            raise ValueError(f"--solver {unknown[0]!r}: no finished run of that solver in "
                             f"{args.run_dir}; solvers with runs: {sorted(labels)}")
        chosen = [i for s in args.solvers for i in fig.choose_runs(args.run_dir, solver=s)]
    else:
        chosen = fig.choose_runs(args.run_dir)
    if not chosen:
        raise FileNotFoundError(f"{args.run_dir}: no finished runs to draw")
    for run_id in chosen:
        paths = fig.figures(args.run_dir, run_id, formats=tuple(args.formats or ("png", "pdf")))
        print(f"{run_id}: {len(paths)} files in {paths[0].parent}")
    return 0


def _animate(args) -> int:
    from experiments import figures as fig

    print(fig.animate(args.run_dir, args.run_id, out=args.out, fps=args.fps))
    return 0


if __name__ == "__main__":
    sys.exit(main())
