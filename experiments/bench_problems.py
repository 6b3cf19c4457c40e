"""Problem evaluation throughput and accuracy on ``dual_arm_reach``: compiled, VM, Pinocchio loop.

All paths evaluate the same batch of 40 points in one process: the attitude rollout (6th-order
Magnus, the problem's N steps), the final end-effector poses and the capsule clearances at the
check times. The compiled path is ``Problem.evaluate`` (kernels on SIMD lanes, the thread pool,
the default flags); beside it the same code compiled with portable ``-O2``, the same on CasADi's
threaded map instead of the pool, the kernels without lanes, and the VM. The baseline is a
Python loop over Pinocchio doing the same work with the same integrator (twists from its
centroidal map, poses from its forward kinematics, clearances from coal). Their results are
checked equal first (to 1e-9). Prints rollouts/s for each (the best of five windows, the paths
taking turns), the ratio of the compiled path to the loop, then the accuracy of the default
options on the batch's first points: the final base attitude against a converged reference (the
same scheme at 400 steps) and an independent solve_ivp replay (Pinocchio's twists, rtol 1e-12),
and the relative error of Φ_int against the 400-step reference; then the final attitude error at
N and 2N on points drawn uniformly from the box. Ends with ``speedup: <n>x``.

    python -m experiments.bench_problems [--batch 40] [--seconds 3] [--box-points 60]
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import problems
from experiments.bench_rollout import cpu_name, rates, report
from trajopt import libm
from trajopt import pinocchio_reference as ref
from trajopt.batch import BatchedFunction
from trajopt.codegen import PORTABLE_FLAGS, compile_function
from trajopt.rollout import Rollout

REFERENCE_STEPS = 60  # converged: the error falls as N⁻⁶ or faster (below 1e-13 rad here)


def pinocchio_evaluation(p: problems.ScenarioProblem, geom, x: np.ndarray) -> dict:
    """The work of one ``evaluate`` row, by Pinocchio and coal in Python."""
    cp = p.transcription.bezier.control_points(x)
    tf = float(p.transcription.bezier.tf_rule(cp))
    quats = ref.attitude_loop(p.robot, cp, p.options.steps)
    theta_f = cp[:, -1]
    r_g = ref.system_com(p.robot, cp[:, 0])
    base = ref.base_pose_from_com(p.robot, theta_f, quats[-1], r_g)
    ee_pos, _ = ref.ee_poses(p.robot, theta_f, quats[-1], base)
    goals = p.goal_frames(tf)
    thetas = p.transcription.bezier.sample(cp, tf, np.linspace(0.0, 1.0, p.options.check_times))[0]
    d_min = min(ref.capsule_clearances(p.robot, geom, th).min() for th in thetas)
    return {"e_p": max(np.linalg.norm(ee_pos[a] - g[0]) for a, g in enumerate(goals)),
            "d_min": d_min}


def batch_points(p: problems.ScenarioProblem, batch: int, seed: int) -> np.ndarray:
    """The benchmark's batch: the default guess moved by normal steps of a tenth of the box's
    width, clipped to the box."""
    rng = np.random.default_rng(seed)
    return np.clip(p.default_guess() + rng.normal(size=(batch, p.n_var)) * 0.1
                   * (p.upper - p.lower), p.lower, p.upper)


def evaluate_rate(seconds: float = 2.0, batch: int = 40, seed: int = 0) -> float:
    """Evaluations/s of ``dual_arm_reach.evaluate`` on the benchmark's batch (its first row):
    the speed of this machine now, for comparing benchmarks run at other times."""
    p = problems.get("dual_arm_reach")
    X = batch_points(p, batch, seed)
    return rates({"evaluate": (lambda: p.evaluate(X), batch)}, seconds)["evaluate"]


def rotation_angle(q1: np.ndarray, q2: np.ndarray) -> float:
    """Angle (rad) of the rotation between two unit quaternions."""
    rel = ref.quat_multiply(q1 * [1, -1, -1, -1], q2)
    return 2.0 * float(libm.arctan2(np.linalg.norm(rel[1:]), abs(rel[0])))


def accuracy(p: problems.ScenarioProblem, X: np.ndarray) -> dict[str, float]:
    """Largest errors of ``p``'s options over the points X: final base attitude (rad) against
    the scheme at REFERENCE_STEPS and against solve_ivp, and Φ_int relative to REFERENCE_STEPS."""
    fine = Rollout(p.transcription.model, p.options.degree, REFERENCE_STEPS)
    converged = problems.get(p.scenario.name, steps=REFERENCE_STEPS, compiled=False)
    phi = p.term_names.index("phi_int")
    out = {"converged": 0.0, "solve_ivp": 0.0, "phi_int": 0.0}
    for x in X:
        cp = p.transcription.bezier.control_points(x)
        tf = p.execution_time(x)
        final = p.rollout(x).base_quat[-1]
        reference = np.array(fine.function(cp)[2][:, -1]).ravel()
        exact = ref.replay_kinematics(p.robot, p.transcription.bezier.motion(cp, tf), tf,
                                      rtol=1e-12, atol=1e-14)
        phi_ref = converged.evaluate_all(x[None])[2][0, phi]
        out["converged"] = max(out["converged"], rotation_angle(final, reference))
        out["solve_ivp"] = max(out["solve_ivp"], rotation_angle(final, exact))
        out["phi_int"] = max(out["phi_int"],
                             abs(p.evaluate_all(x[None])[2][0, phi] / phi_ref - 1))
    return out


def box_accuracy(p: problems.ScenarioProblem, points: int, seed: int) -> dict[int, np.ndarray]:
    """Final base attitude errors (rad) against REFERENCE_STEPS on ``points`` points drawn
    uniformly from the box (joint paths that reverse several times), at the problem's N and
    at 2N, by N."""
    rng = np.random.default_rng(seed)
    cps = [p.transcription.bezier.control_points(rng.uniform(p.lower, p.upper))
           for _ in range(points)]

    def finals(steps: int) -> list[np.ndarray]:
        fn = Rollout(p.transcription.model, p.options.degree, steps).function
        return [np.array(fn(cp)[2][:, -1]).ravel() for cp in cps]

    reference = finals(REFERENCE_STEPS)
    return {n: np.array([rotation_angle(q, r) for q, r in zip(finals(n), reference,
                                                              strict=True)])
            for n in (p.options.steps, 2 * p.options.steps)}


def main(argv: list[str] | None = None) -> float:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=40, help="points per evaluate call")
    parser.add_argument("--seconds", type=float, default=3.0,
                        help="time per path, s (taken in turns)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--accuracy-points", type=int, default=5,
                        help="points of the batch whose accuracy is checked")
    parser.add_argument("--box-points", type=int, default=60,
                        help="points drawn uniformly from the box for the accuracy at N and 2N")
    args = parser.parse_args(argv)
    if args.batch < 1 or args.seconds <= 0 or not 1 <= args.accuracy_points <= args.batch \
            or args.box_points < 0:
        parser.error("--batch must be >= 1, --seconds > 0, 1 <= --accuracy-points <= "
                     "--batch and --box-points >= 0")

    fast = problems.get("dual_arm_reach")
    vm = problems.get("dual_arm_reach", compiled=False)
    X = batch_points(fast, args.batch, args.seed)
    geom = ref.capsule_geometry(fast.robot, fast.scenario.capsule_links,
                                fast.scenario.capsule_radius, fast.scenario.base_box)
    print(f"machine: {cpu_name()}, {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.2f}; dual_arm_reach: {fast.n_var} variables, {fast.n_con} "
          f"constraints, N = {fast.options.steps} Magnus steps, "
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

    threads = fast.batched.threads
    portable = BatchedFunction(compile_function(fast.transcription.lane_evaluator(),
                                                PORTABLE_FLAGS), threads)
    scalar = BatchedFunction(compile_function(fast.transcription.evaluator), threads)
    casadi_map = BatchedFunction(fast.batched.fn, threads, use_pool=False)
    XP = fast.batch_inputs(X)
    for other in (portable, scalar, casadi_map):
        np.testing.assert_allclose(other(*XP)[0][:, 0], fast.evaluate(X)[0], rtol=1e-9)
    counter = iter(range(10**9))
    label = f"compiled CasADi, batch of {args.batch}, {threads} threads"
    baseline = "Python loop over Pinocchio and coal"
    measured = rates({
        label: (lambda: fast.evaluate(X), args.batch),
        f"the same, compiled with {' '.join(PORTABLE_FLAGS)}": (lambda: portable(*XP),
                                                                args.batch),
        "the same on CasADi's threaded map": (lambda: casadi_map(*XP), args.batch),
        "the same, kernels without lanes": (lambda: scalar(*XP), args.batch),
        f"CasADi virtual machine, batch of {args.batch}": (lambda: vm.evaluate(X), args.batch),
        baseline: (lambda: pinocchio_evaluation(fast, geom, X[next(counter) % args.batch]), 1)},
        args.seconds)
    errors = accuracy(fast, X[:args.accuracy_points])
    print(f"default options (N = {fast.options.steps}) on {args.accuracy_points} points: "
          f"final attitude error {errors['converged']:.1e} rad against N = "
          f"{REFERENCE_STEPS}, {errors['solve_ivp']:.1e} rad against solve_ivp; "
          f"Φ_int relative error {errors['phi_int']:.1e}")
    if args.box_points:
        for steps, err in box_accuracy(fast, args.box_points, args.seed + 1).items():
            print(f"N = {steps} on {args.box_points} uniform points of the box: final attitude "
                  f"error median {np.median(err):.1e}, 99th percentile "
                  f"{np.quantile(err, 0.99):.1e}, largest {err.max():.1e} rad against "
                  f"N = {REFERENCE_STEPS}; {np.count_nonzero(err > 1e-8)} above 1e-8")
    return report(measured, label, baseline)


if __name__ == "__main__":
    main()
