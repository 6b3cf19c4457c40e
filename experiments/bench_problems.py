"""Problem evaluation throughput on ``dual_arm_reach``: compiled + threads, VM, Pinocchio loop.

All three evaluate the same batch of 40 points in one process: the attitude rollout (RK4, the
problem's N), the final end-effector poses and the capsule clearances at the check times. The
compiled and VM paths are ``Problem.evaluate``; the baseline is a Python loop over Pinocchio (twists
from its centroidal map, poses from its forward kinematics, clearances from coal). Their results
are checked equal first. Prints rollouts/s for each and ends with ``speedup: <n>x`` (compiled
against the Pinocchio loop).

    python -m experiments.bench_problems [--batch 40] [--seconds 3]
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import problems
from experiments.bench_rollout import cpu_name, rate, report
from trajopt import pinocchio_reference as ref


def pinocchio_evaluation(p: problems.ScenarioProblem, geom, x: np.ndarray) -> dict:
    """The work of one ``evaluate`` row, by Pinocchio and coal in Python."""
    cp = p.bezier.control_points(x)
    tf = float(p.bezier.tf_rule(cp))
    quats = ref.attitude_loop(p.robot, cp, p.options.steps)
    theta_f = cp[:, -1]
    r_g = ref.system_com(p.robot, cp[:, 0])
    base = ref.base_pose_from_com(p.robot, theta_f, quats[-1], r_g)
    ee_pos, _ = ref.ee_poses(p.robot, theta_f, quats[-1], base)
    goals = p.goal_frames(tf)
    thetas = p.bezier.sample(cp, tf, np.linspace(0.0, 1.0, p.options.check_times))[0]
    d_min = min(ref.capsule_clearances(p.robot, geom, th).min() for th in thetas)
    return {"e_p": max(np.linalg.norm(ee_pos[a] - g[0]) for a, g in enumerate(goals)),
            "d_min": d_min}


def main(argv: list[str] | None = None) -> float:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=40, help="points per evaluate call")
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement, s")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.batch < 1 or args.seconds <= 0:
        parser.error("--batch must be >= 1 and --seconds > 0")

    fast = problems.get("dual_arm_reach")
    vm = problems.get("dual_arm_reach", compiled=False)
    rng = np.random.default_rng(args.seed)
    guess = fast.default_guess()
    X = np.clip(guess + rng.normal(size=(args.batch, fast.n_var)) * 0.1 * (fast.upper
                                                                         - fast.lower),
                fast.lower, fast.upper)
    geom = ref.capsule_geometry(fast.robot, fast.scenario.capsule_links,
                                fast.scenario.capsule_radius, fast.scenario.base_box)
    print(f"machine: {cpu_name()}, {os.cpu_count()} CPUs; dual_arm_reach: {fast.n_var} "
          f"variables, {fast.n_con} constraints, N = {fast.options.steps}, "
          f"{fast.options.check_times} check times")

    fast.evaluate(X)
    worst = 0.0
    for x in X[:3]:
        m = fast.metrics(x, torques=False)
        loop = pinocchio_evaluation(fast, geom, x)
        worst = max(worst, abs(m["e_p"] - loop["e_p"]), abs(m["d_min"] - loop["d_min"]))
    print(f"max difference between the compiled path and the Pinocchio loop: {worst:.1e}")
    if worst > 1e-9:
        raise SystemExit("the compiled evaluation and the Pinocchio loop disagree")

    compiled = rate(lambda: fast.evaluate(X), args.seconds, args.batch)
    machine = rate(lambda: vm.evaluate(X), args.seconds, args.batch)
    counter = iter(range(10**9))
    loop = rate(lambda: pinocchio_evaluation(fast, geom, X[next(counter) % args.batch]),
                args.seconds, 1)
    label = f"compiled CasADi, batch of {args.batch}, {fast.batched.threads} threads"
    baseline = "Python loop over Pinocchio and coal"
    return report({label: compiled, f"CasADi virtual machine, batch of {args.batch}": machine,
                   baseline: loop}, label, baseline)


if __name__ == "__main__":
    main()
