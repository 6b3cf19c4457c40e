"""Rollout throughput: the batched compiled CasADi path against a Python loop over Pinocchio.

Both paths roll out the same random DASR-7 trajectories (degree 7, N steps: base quaternion,
base position and end-effector poses) in one process; their results are checked equal at the
step ends before anything is timed. The compiled path computes the (s + 1)N + 1 samples of a
:class:`~trajopt.trajectory.Trajectory` (ω_b and poses at each), the loop only the N+1 step ends.
Prints rollouts/s for each (the best of five windows, the paths taking turns) and ends with
``speedup: <n>x``.

    python -m experiments.bench_rollout [--batch 40] [--steps 8] [--seconds 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from problems.robots import load
from trajopt import pinocchio_reference as ref
from trajopt.bezier import BezierJoints
from trajopt.kinematics import FreeFloatingModel
from trajopt.rollout import NODES, Rollout

THETA0 = np.deg2rad([0.0, 45.0, 0.0, -90.0, 0.0, 45.0, 0.0] * 2)


def random_curves(bz: BezierJoints, count: int, seed: int) -> np.ndarray:
    """Control points (count, 14, 8) of random rest-to-rest curves inside the joint box."""
    rng = np.random.default_rng(seed)
    x = np.repeat(THETA0, bz.n_free) + np.deg2rad(rng.normal(0.0, 40.0, (count, bz.n_var)))
    return bz.control_points(np.clip(x, bz.lower_bounds, bz.upper_bounds))


def cpu_name() -> str:
    """The processor's model name (Linux), else what ``platform`` knows."""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


WINDOWS = 5
"""Measurement windows per path: each path's rate is its best window (as ``timeit`` advises:
slower windows are other processes' interference), and the paths take turns window by window,
so a change in the machine's load between paths does not enter their ratio."""


def rates(paths: dict[str, tuple], seconds: float, windows: int = WINDOWS) -> dict[str, float]:
    """Items per second of each path ``label: (fn, items per call)``: one warm-up call each,
    then ``windows`` rounds in which every path runs for ``seconds / windows``; the best round
    of each path."""
    for fn, _ in paths.values():
        fn()
    best = dict.fromkeys(paths, 0.0)
    for _ in range(windows):
        for label, (fn, per_call) in paths.items():
            calls, start = 0, time.perf_counter()
            while True:
                fn()
                calls += 1
                elapsed = time.perf_counter() - start
                if elapsed >= seconds / windows:
                    break
            best[label] = max(best[label], calls * per_call / elapsed)
    return best


def report(rates: dict[str, float], fast: str, baseline: str) -> float:
    """Print each path's rollouts/s, aligned, then ``speedup: <n>x`` of ``fast`` over
    ``baseline``; returns the speedup."""
    width = max(len(label) for label in rates) + 1
    for label, value in rates.items():
        print(f"{label + ':':<{width}} {value:10.1f} rollouts/s")
    speedup = rates[fast] / rates[baseline]
    print(f"speedup: {speedup:.0f}x")
    return speedup


def main(argv: list[str] | None = None) -> float:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=40, help="rollouts per batched call")
    parser.add_argument("--steps", type=int, default=Rollout.__init__.__defaults__[0],
                        help="integrator steps N")
    parser.add_argument("--seconds", type=float, default=3.0,
                        help="time per path, s (taken in turns)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.batch < 1 or args.steps < 1 or args.seconds <= 0:
        parser.error("--batch and --steps must be >= 1 and --seconds > 0")

    robot = load("dasr7")
    bz = BezierJoints(THETA0, robot.lower, robot.upper, robot.vel_limit, robot.acc_limit)
    rollout = Rollout(FreeFloatingModel(robot), bz.degree, args.steps)
    curves = random_curves(bz, args.batch, args.seed)
    print(f"machine: {cpu_name()}, {os.cpu_count()} CPUs, "
          f"{rollout.threads} threads; DASR-7, degree {bz.degree}, N = {args.steps}")

    batch = rollout.evaluate(curves)
    worst = 0.0
    for i in range(min(4, args.batch)):
        loop = ref.rollout_loop(robot, curves[i], args.steps)
        ends = slice(0, None, NODES + 1)  # the step ends among the samples
        worst = max(worst, np.abs(batch["quat"][i, ends] - loop["quat"]).max(),
                    np.abs(batch["ee_pos"][i, ends].reshape(loop["ee_pos"].shape)
                           - loop["ee_pos"]).max())
    print(f"max difference between the two paths: {worst:.1e}")
    if worst > 1e-10:
        raise SystemExit("the compiled rollout and the Pinocchio loop disagree")

    counter = iter(range(10**9))
    fast, baseline = (f"compiled CasADi, batched over {rollout.threads} threads",
                      "Python loop over Pinocchio")
    return report(rates({fast: (lambda: rollout.evaluate(curves), args.batch),
                         baseline: (lambda: ref.rollout_loop(
                             robot, curves[next(counter) % args.batch], args.steps), 1)},
                        args.seconds), fast, baseline)


if __name__ == "__main__":
    main()
