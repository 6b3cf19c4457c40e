"""Demo: one coordinated dual-arm motion of DASR-7 and the base attitude it disturbs.

Both arms move rest to rest from θ₀ to the SPEC §4 target configurations θ*ᵃ, θ*ᵇ along
straight-line Bézier curves (degree 7), executed in the shortest time the velocity and
acceleration limits allow. The motion is rolled out by the compiled CasADi model, checked against
Pinocchio's forward dynamics driven by the inverse-dynamics torques, and plotted.

    python -m experiments.demo [--out results]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from problems.robots import load
from trajopt import pinocchio_reference as ref
from trajopt.bezier import BezierJoints
from trajopt.kinematics import FreeFloatingModel
from trajopt.rollout import Rollout

THETA0 = np.deg2rad([0, 45, 0, -90, 0, 45, 0] * 2)
THETA_STAR = np.deg2rad([20, 60, -30, -100, 15, 40, 10, -35, 50, 20, -80, -10, 30, 0])


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"), help="output directory")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    robot = load("dasr7")
    bz = BezierJoints(THETA0, robot.lower, robot.upper, robot.vel_limit, robot.acc_limit)
    p = bz.control_points(bz.straight_line(THETA_STAR))
    tf = float(bz.tf_rule(p))
    traj = Rollout(FreeFloatingModel(robot), bz.degree, steps=100).trajectory(p, tf)
    fixed = Rollout(FreeFloatingModel(robot, "fixed"), bz.degree).trajectory(p, tf)

    def motion(t: float):
        return tuple(a[0] for a in bz.sample(p, tf, np.array([t / tf])))

    replay = ref.replay_dynamics(robot, motion, tf, THETA0)
    delta = np.rad2deg(traj.attitude_angle())
    miss = np.linalg.norm(traj.ee_pos[-1] - fixed.ee_pos[-1], axis=1) * 1e3
    report = {
        "tf_s": tf,
        "attitude_final_deg": float(delta[-1]),
        "attitude_max_deg": float(delta.max()),
        "ee_miss_a_mm": float(miss[0]),
        "ee_miss_b_mm": float(miss[1]),
        "replay_ee_diff_m": float(np.abs(replay["ee_pos"] - traj.ee_pos[-1]).max()),
    }
    print(f"execution time t_f = {tf:.1f} s (shortest within 6 deg/s and 1 deg/s^2)")
    print(f"base attitude disturbance: final {delta[-1]:.3f} deg, max {delta.max():.3f} deg")
    print(f"end effectors miss the fixed-base targets by {miss[0]:.1f} mm (a) and "
          f"{miss[1]:.1f} mm (b): the floating base moved")
    print(f"Pinocchio forward-dynamics replay agrees to {report['replay_ee_diff_m']:.1e} m")

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for j, ax in enumerate(axes[:2]):
        ax.plot(traj.t, np.rad2deg(traj.theta[:, 7 * j:7 * j + 7]))
        ax.set_ylabel(f"arm {'ab'[j]} joints (deg)")
        ax.legend([f"θ{i}" for i in range(1, 8)], fontsize=8, loc="upper left",
                  bbox_to_anchor=(1.01, 1.0))
    axes[2].plot(traj.t, np.rad2deg(traj.attitude_rpy()))
    axes[2].set_ylabel("base attitude (deg)")
    axes[2].legend(["roll", "pitch", "yaw"], fontsize=8, loc="upper left",
                   bbox_to_anchor=(1.01, 1.0))
    axes[2].set_xlabel("time (s)")
    fig.suptitle("DASR-7: straight-line dual-arm motion, free-floating base")
    fig.tight_layout()
    path = args.out / "demo_motion.png"
    fig.savefig(path, dpi=110)
    print(f"saved {path}")
    return report


if __name__ == "__main__":
    main()
