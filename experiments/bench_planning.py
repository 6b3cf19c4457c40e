"""Planning times, task by task: a new task on a built robot, IPOPT and the Hybrid to
success (model §4), and the cold first plan of a new robot.

Per task (the DASR-7 and single-arm scenarios, and ``panda_pair``: the reach of
``experiments/configs/panda-pair.toml``):

* **new task**: seconds from stating a task with goals (and θ₀) never used before to its first
  ``evaluate`` (of the box's centre; a solve's default guess, a fixed-base IK, comes on top), in
  a process where the task's robot is built; then to its plan by a new :class:`Ipopt` object
  from the default guess (the NLP solver of the built task's structure is shared, so nothing is
  generated: the turn of a user's loop of moving a goal and planning again); medians over
  :data:`NEW_TASKS` new tasks (IPOPT's iterations vary with the goal more than its time per
  iteration); and how many libraries they built (the task's numbers are inputs of the
  compiled code, so none);
* **IPOPT** from the default guess and the default **Hybrid** (seeds 0, 1, ...): model §4
  successes and the median wall time of ``repeats`` solves, each solver's NLP built before the
  timed solves (the one-off cost of the first solve of a structure, which the cold first plan
  includes); IPOPT's iterations, time per
  iteration and the share of its time spent in the derivatives (gradient, constraint Jacobian,
  Lagrangian Hessian); IPOPT, the Hybrid's too, with the ``--hessian`` given (default: each
  one's own: IPOPT's is ``"modified"``, the Hybrid's stage ``"exact"``) and the
  ``--linear-solver`` (default: :mod:`trajopt.schur`);
* **cold first plan** (``panda_pair`` unless ``--cold`` names others): a fresh process with an
  empty kernel cache, from loading the robot to IPOPT's first successful plan, every compile
  included.

    python -m experiments.bench_planning [--repeats 3] [--task NAME ...] [--cold NAME ...]
                                         [--hessian exact|modified]
                                         [--linear-solver schur|mumps] [--out DIR]

Prints a Markdown table, and the machine's speed before and after (``bench_problems``' first row:
the same code runs up to a third slower on some days, which this tells apart from a change);
with ``--out`` writes them and ``planning.csv`` there.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

import problems
from experiments.bench_problems import evaluate_rate
from experiments.bench_rollout import cpu_name
from experiments.scenario_tables import from_table
from problems.scenario import ScenarioProblem
from problems.statement import Scenario
from problems.target import Target
from problems.tasks import StaticTargets
from solvers import Hybrid, Ipopt
from solvers.ipopt import LINEAR_SOLVERS
from trajopt import codegen

TASKS = ("dual_arm_reach", "dual_arm_reactionless", "dual_arm_capture", "single_arm_reach",
         "panda_pair")
PANDA_CONFIG = Path(__file__).parent / "configs" / "panda-pair.toml"
MOVE = np.radians([3.0, -2.0, 4.0, -3.0, 2.0, -4.0, 3.0])  # rad, per arm: a new goal
NEW_TASKS = 3  # new tasks per task (new_task's variants), their median timed


def problem(task: str) -> ScenarioProblem:
    """The task's problem: a bundled scenario, or ``panda_pair`` from its config."""
    if task == "panda_pair":
        config = tomllib.loads(PANDA_CONFIG.read_text())
        return from_table("panda_pair_reach", config["scenarios"]["panda_pair_reach"])
    return problems.get(task)


def new_task(p: ScenarioProblem, variant: int = 0) -> Scenario:
    """``p``'s statement with goals never used before: θ* moved by a few degrees per joint, or
    a target spinning faster; θ₀ moved too (within the limits). ``variant`` k moves them
    otherwise (the moves shifted by k joints, their sign flipped with k odd; the spin
    1.25 + 0.1 k times as fast)."""
    sc, robot = p.scenario, p.robot
    move = np.roll(np.resize(MOVE, robot.n_joints), variant) * (-1) ** variant
    task = sc.task
    if isinstance(task, StaticTargets):
        task = StaticTargets(np.clip(task.theta_star + move, robot.lower, robot.upper))
    elif isinstance(task, Target):
        task = dataclasses.replace(task, rate=tuple((1.25 + 0.1 * variant) * np.array(task.rate)))
    theta0 = np.clip(sc.theta0 - move / 2, robot.lower, robot.upper)
    return dataclasses.replace(sc, name=f"{sc.name}_new{variant}", theta0=theta0, task=task)


def libraries() -> set[str]:
    """The compiled libraries in the kernel cache."""
    return {path.name for path in codegen.cache_dir().glob("*.so")}


def measure(task: str, repeats: int, given: dict | None = None) -> dict:
    """The warm measurements of one task (see the module docstring), IPOPT (the Hybrid's too)
    with the options ``given`` (``hessian``, ``linear_solver``; absent: each one's default)."""
    p = problem(task)
    x0 = p.default_guess()
    p.evaluate(x0)
    given = given or {}
    ipopt = Ipopt(**given)
    ipopt.prepare(p)  # built, or loaded from the cache: the robot is built from here on
    before = libraries()
    evaluated, planned, succeeded = [], [], 0
    for variant in range(NEW_TASKS):
        start = time.perf_counter()
        q = ScenarioProblem(new_task(p, variant))  # the scenario's option defaults, as p's
        q.evaluate((q.lower + q.upper) / 2)
        evaluated.append(time.perf_counter() - start)
        plan = Ipopt(**given).solve(q)  # a new object: the NLP solver is p's (shared)
        planned.append(time.perf_counter() - start)
        succeeded += bool(plan.success)
    row = {"task": task, "hessian": ipopt.options.hessian,
           "linear_solver": ipopt.options.linear_solver,
           "new_task_s": float(np.median(evaluated)),
           "new_task_plan_s": float(np.median(planned)), "new_task_plan_success": succeeded,
           "new_task_builds": len(libraries() - before)}
    runs = [ipopt.solve(p) for _ in range(repeats)]
    best = [r.info["starts"][r.info["best_start"]] for r in runs]
    row.update({
        "ipopt_success": sum(r.success for r in runs), "runs": repeats,
        "ipopt_s": float(np.median([r.wall_time for r in runs])),
        "ipopt_iterations": int(np.median([r.nit for r in runs])),
        "ipopt_ms_per_iteration": float(np.median([1e3 * b["time"] / max(b["iterations"], 1)
                                                   for b in best])),
        "ipopt_derivative_share": float(np.median([b["derivative_time"] / b["time"]
                                                   for b in best]))})
    hybrid = Hybrid(ipopt=given or None)
    hybrid.ipopt.prepare(p)  # built before the timed solves, as IPOPT's above
    runs = [hybrid.solve(p, seed=seed) for seed in range(repeats)]
    row.update({"hybrid_hessian": hybrid.ipopt.options.hessian,
                "hybrid_success": sum(r.success for r in runs),
                "hybrid_s": float(np.median([r.wall_time for r in runs])),
                "hybrid_pso_s": float(np.median([r.info["pso"].wall_time for r in runs]))})
    return row


def cold(task: str, given: dict | None = None) -> dict:
    """The cold first plan of ``task`` in a fresh process with an empty kernel cache, IPOPT
    with the options ``given``."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "TRAJOPT_CACHE": cache}
        start = time.perf_counter()
        flags = [a for k, v in (given or {}).items() for a in (f"--{k.replace('_', '-')}", v)]
        done = subprocess.run([sys.executable, "-m", "experiments.bench_planning",
                               "--cold-child", task, *flags], env=env,
                              capture_output=True, text=True, check=True)
        total = time.perf_counter() - start
    out = json.loads(done.stdout.strip().splitlines()[-1])
    return {**out, "cold_process_s": total}


def cold_child(task: str, given: dict) -> None:
    """In the fresh process: from loading the robot to IPOPT's first plan (IPOPT with the
    options ``given``), as a user would (IPOPT's derivatives and ``evaluate`` build side by
    side); prints JSON."""
    start = time.perf_counter()
    p = problem(task)
    stated = time.perf_counter()
    r = Ipopt(**given).solve(p)
    end = time.perf_counter()
    print(json.dumps({"cold_success": bool(r.success), "cold_plan_s": end - start,
                      "cold_state_s": stated - start, "cold_solve_s": r.wall_time}))


COLUMNS = {
    "task": "task", "hessian": "IPOPT's Hessian", "new_task_s": "new task → evaluate (s)",
    "new_task_plan_s": "new task → IPOPT's plan (s)", "new_task_builds": "builds",
    "ipopt_success": "IPOPT k/n", "ipopt_s": "IPOPT (s)", "ipopt_iterations": "iterations",
    "ipopt_ms_per_iteration": "ms/iteration", "ipopt_derivative_share": "in derivatives",
    "hybrid_hessian": "Hybrid's Hessian", "hybrid_success": "Hybrid k/n",
    "hybrid_s": "Hybrid (s)", "hybrid_pso_s": "its swarm (s)",
    "cold_plan_s": "cold first plan (s)"}


def table(rows: list[dict]) -> str:
    """The rows as a Markdown table (medians; k/n successes)."""
    def cell(row: dict, key: str) -> str:
        value = row.get(key)
        if value is None:
            return "–"
        if key in ("ipopt_success", "hybrid_success"):
            return f"{value}/{row['runs']}"
        if key == "ipopt_derivative_share":
            return f"{100 * value:.0f} %"
        if key == "new_task_plan_s" and row["new_task_plan_success"] < NEW_TASKS:
            return f"{value:.2f} ({row['new_task_plan_success']}/{NEW_TASKS} planned)"
        if isinstance(value, float):
            return f"{value:.2f}" if value < 10 else f"{value:.1f}"
        return str(value)

    lines = ["| " + " | ".join(COLUMNS.values()) + " |",
             "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(cell(r, k) for k in COLUMNS) + " |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="solves per solver and task")
    parser.add_argument("--task", action="append", choices=TASKS, help="default: all")
    parser.add_argument("--cold", action="append", choices=TASKS,
                        help="tasks whose cold first plan is measured (default: panda_pair)")
    parser.add_argument("--hessian", choices=("exact", "modified"),
                        help="IPOPT's Hessian, the Hybrid's too (default: each one's own)")
    parser.add_argument("--linear-solver", choices=LINEAR_SOLVERS,
                        help="IPOPT's KKT solver, the Hybrid's too (default: schur)")
    parser.add_argument("--out", type=Path, help="directory for planning.md and planning.csv")
    parser.add_argument("--cold-child", choices=TASKS, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    given = {k: v for k, v in (("hessian", args.hessian),
                               ("linear_solver", args.linear_solver)) if v is not None}
    if args.cold_child:
        cold_child(args.cold_child, given)
        return []
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    print(f"machine: {cpu_name()}, {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.2f}; IPOPT's Hessian: {args.hessian or 'default'}, its KKT "
          f"solver: {args.linear_solver or 'default'}", flush=True)
    before = evaluate_rate(1.0)
    rows = []
    for task in args.task or TASKS:
        row = measure(task, args.repeats, given)
        if task in (args.cold or ["panda_pair"]):
            row.update(cold(task, given))
        rows.append(row)
        print(f"{task}: " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                                      for k, v in row.items() if k != "task"), flush=True)
    text = table(rows) + (
        f"\n\nThe machine's speed: `dual_arm_reach.evaluate` (bench_problems' batch of 40) "
        f"{before:,.0f}/s before the measurements, {evaluate_rate(1.0):,.0f}/s after.")
    print(text)
    if args.out:
        import pandas as pd

        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "planning.md").write_text(text + "\n")
        pd.DataFrame(rows).to_csv(args.out / "planning.csv", index=False)
    return rows


if __name__ == "__main__":
    main()
