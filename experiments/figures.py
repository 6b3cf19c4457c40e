"""Figures of a run (model §7), from the run files alone: PNG and PDF, degrees and seconds.

For a chosen run: convergence (the best cost per PSO iteration over the scenario's seeds, median
and interquartile band, with IPOPT's per-iteration trace beside it), joint angles per arm, joint
velocities and accelerations with their limits, base attitude (roll, pitch, yaw and δφ),
end-effector paths in 3D with the targets, robot snapshots (base box, arm capsules), the minimum
arm–arm and arm–base distances with d_safe, and the joint torques. :func:`animate` writes the
motion as a GIF.
"""

from __future__ import annotations

import tomllib
import warnings
from dataclasses import fields
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from experiments import runs  # noqa: E402
from problems.options import DEG  # noqa: E402
from trajopt.trajectory import Trajectory  # noqa: E402

FRAMES = 41  # animation frames, evenly spaced in time
ARM_COLOURS = ("tab:blue", "tab:orange")
TARGET_COLOUR = "tab:purple"  # the target's checked boxes and clearances
NAMES = ("convergence", "joint_angles", "joint_rates", "base_attitude", "ee_paths", "snapshots",
         "distances", "torques")


def choose_runs(run_dir: Path, solver: str | None = None) -> list[str]:
    """Per scenario (in the config's order), the run to draw: the successful run with the
    lowest objective, else the finished run with the smallest violation; with ``solver`` (a
    config label), among that solver's runs only."""
    run_dir = Path(run_dir)
    best: dict[str, tuple] = {}
    for record in runs.finished(run_dir).values():
        if solver is not None and record["solver"] != solver:
            continue
        m = record["metrics"]
        key = (not m["success"], m["violation"] if not m["success"] else 0.0, m["objective"])
        if record["scenario"] not in best or key < best[record["scenario"]][0]:
            best[record["scenario"]] = (key, record["id"])
    order = list(tomllib.loads((run_dir / "config.toml").read_text()).get("scenarios", {}))
    return [best[s][1] for s in sorted(best, key=lambda s: order.index(s) if s in order else 0)]


def two_armed(run_dir: Path, run_ids: list[str]) -> list[str]:
    """Those of ``run_ids`` whose robot has two arms or more."""
    done = runs.finished(Path(run_dir))
    return [i for i in run_ids if len(done[i]["geometry"]["arms"]) >= 2]


def figures(run_dir: Path, run_id: str, out: Path | None = None,
            formats: tuple[str, ...] = ("png", "pdf")) -> list[Path]:
    """Every figure of run ``run_id``, in each of ``formats`` (file suffixes matplotlib writes),
    in ``out`` (default ``<run_dir>/figures/<run_id>``); returns the paths written."""
    run_dir = Path(run_dir)
    done = runs.finished(run_dir)
    record, data = _load(run_dir, run_id, done)
    out = Path(out) if out else run_dir / "figures" / run_id
    out.mkdir(parents=True, exist_ok=True)
    draw = {"convergence": lambda: _convergence(run_dir, record, done),
            "joint_angles": lambda: _joint_angles(record, data),
            "joint_rates": lambda: _joint_rates(record, data),
            "base_attitude": lambda: _base_attitude(record, data),
            "ee_paths": lambda: _ee_paths(record, data),
            "snapshots": lambda: _snapshots(record, data),
            "distances": lambda: _distances(record, data),
            "torques": lambda: _torques(record, data)}
    written = []
    for name in NAMES:
        fig = draw[name]()
        if fig is None:  # nothing to draw (e.g. no collision checks)
            continue
        fig.suptitle(f"{record['scenario']} · {record['solver']} · seed {record['seed']}: "
                     f"{name.replace('_', ' ')}", fontsize=10)
        fig.tight_layout()
        for suffix in formats:
            path = out / f"{name}.{suffix}"
            fig.savefig(path, dpi=110)
            written.append(path)
        plt.close(fig)
    return written


def animate(run_dir: Path, run_id: str, out: Path | None = None, fps: int = 10) -> Path:
    """The motion of run ``run_id`` as a GIF (base box, arm capsules, targets), one frame per
    rollout node; written to ``out`` (default ``<run_dir>/figures/<run_id>/motion.gif``)."""
    if not isinstance(fps, int) or isinstance(fps, bool) or fps < 1:
        raise ValueError(f"fps must be an integer >= 1, got {fps!r}")
    run_dir = Path(run_dir)
    record, data = _load(run_dir, run_id, runs.finished(run_dir))
    out = Path(out) if out else run_dir / "figures" / run_id / "motion.gif"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(5.5, 5))
    ax = fig.add_subplot(projection="3d")
    limits = scene_limits(record, data)
    angle = _trajectory(data).attitude_angle() / DEG

    def frame(k: int):
        ax.clear()
        draw_robot(ax, record, data, k, limits)
        ax.set_title(f"{record['scenario']} · {record['solver']}\n"
                     f"t = {data['t'][k]:.1f} s, δφ = {angle[k]:.3f}°", fontsize=9)

    movie = animation.FuncAnimation(fig, frame, frames=even_frames(data["t"], FRAMES))
    movie.save(out, writer=animation.PillowWriter(fps=fps), dpi=80)
    plt.close(fig)
    return out


def even_frames(t: np.ndarray, count: int) -> list[int]:
    """Indices of the samples t (s, increasing) nearest to ``count`` evenly spaced instants
    over [t₀, t_end]: the rollout's samples are not evenly spaced in time."""
    even = np.linspace(t[0], t[-1], count)
    return [int(k) for k in np.unique(np.abs(t[None, :] - even[:, None]).argmin(axis=1))]


# -- loading --------------------------------------------------------------------------------


def _load(run_dir: Path, run_id: str, done: dict[str, dict]) -> tuple[dict, dict]:
    """The record and arrays of ``run_id`` among the finished runs ``done``."""
    if run_id not in done:
        reason = runs.damage(run_dir, run_id)
        raise ValueError(f"run {run_id!r} is not a finished run in {run_dir}"
                         + (f" ({reason})" if reason else "") + "; finished runs: "
                         f"{sorted(done)[:20]}{' …' if len(done) > 20 else ''}")
    return done[run_id], runs.arrays_of(run_dir, run_id)


def _arm_slices(record: dict, data: dict) -> list[tuple[str, slice]]:
    arms = record["geometry"]["arms"]
    n = data["theta"].shape[1] // len(arms)
    return [(name, slice(i * n, (i + 1) * n)) for i, name in enumerate(arms)]


def _trajectory(data: dict) -> Trajectory:
    """The run's :class:`Trajectory` from its arrays."""
    return Trajectory(**{f.name: data[f.name] for f in fields(Trajectory) if f.name in data})


# -- the figures ------------------------------------------------------------------------------


def _convergence(run_dir: Path, record: dict, done: dict[str, dict]):
    """Left: the swarm's best feasible cost and best violation per iteration (median and IQR
    over the scenario's seeds, per solver); right: IPOPT's cost and primal infeasibility."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex="col")
    swarm: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    polish: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for r in done.values():
        if r["scenario"] != record["scenario"]:
            continue
        a = runs.arrays_of(run_dir, r["id"])
        if "history_violation" in a:
            f = np.where(a["history_violation"] > 0, np.nan, a["history_f"])
            swarm.setdefault(r["solver"], []).append((f, a["history_violation"]))
        key = "history" if r["solver_type"] == "Ipopt" else "ipopt_history"
        if f"{key}_f" in a:
            polish.setdefault(r["solver"], []).append((a[f"{key}_f"], a[f"{key}_inf_pr"]))
    g = record["geometry"]
    cost = "penalty cost Γ" if g.get("formulation") == "penalty" else \
        {"phi_int": "Φ_int (rad²)", "tf": "t_f (s)"}.get(g["objective"], "cost F")
    for i, (label, curves) in enumerate(swarm.items()):
        for row, values in enumerate(zip(*curves, strict=True)):
            _median_band(axes[row, 0], values, f"C{i}", f"{label} ({len(curves)} seeds)")
    axes[0, 0].set_ylabel(f"best feasible {cost}")
    axes[1, 0].set_ylabel("best violation V")
    axes[1, 0].set_xlabel("PSO iteration")
    axes[0, 0].set_title("swarm: median and IQR over seeds", fontsize=9)
    for i, (label, traces) in enumerate(polish.items()):
        for j, trace in enumerate(traces):
            for row, values in enumerate(trace):
                axes[row, 1].plot(np.arange(len(values)), values, color=f"C{i + len(swarm)}",
                                  alpha=0.8, label=label if j == 0 else None)
    axes[0, 1].set_ylabel(f"IPOPT objective {cost}")
    axes[1, 1].set_ylabel("IPOPT primal infeasibility")
    axes[1, 1].set_xlabel("IPOPT iteration")
    axes[0, 1].set_title("IPOPT: per-iteration trace, each run", fontsize=9)
    for ax in axes.ravel():
        _log_if_positive(ax)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "nothing to show", ha="center", transform=ax.transAxes)
    return fig


def _median_band(ax, curves, colour: str, label: str) -> None:
    """Median line and interquartile band of curves of different lengths (NaN-padded)."""
    stack = np.full((len(curves), max(len(c) for c in curves)), np.nan)
    for row, c in zip(stack, curves, strict=True):
        row[: len(c)] = c
    with warnings.catch_warnings():  # all-NaN columns: iterations with no feasible gbest
        warnings.simplefilter("ignore", RuntimeWarning)
        q25, q50, q75 = np.nanpercentile(stack, [25, 50, 75], axis=0)
    it = np.arange(1, stack.shape[1] + 1)
    if np.isfinite(q50).any():
        ax.plot(it, q50, color=colour, label=f"{label}: median")
        ax.fill_between(it, q25, q75, color=colour, alpha=0.25, label=f"{label}: IQR")


def _per_arm(record: dict, data: dict, values: np.ndarray, ylabel: str, legend: str,
             limits: tuple[np.ndarray, np.ndarray] | None = None):
    """One panel per arm of ``values`` (K, n_joints) against time; ``legend`` names joint i by
    ``legend.format(i)``; ``limits`` (lower, upper per joint) are drawn dashed."""
    arms = _arm_slices(record, data)
    fig, axes = plt.subplots(len(arms), 1, figsize=(8, 3.2 * len(arms)), sharex=True,
                             squeeze=False)
    for ax, (name, s) in zip(axes[:, 0], arms, strict=True):
        lines = ax.plot(data["t"], values[:, s])
        labels = [legend.format(i + 1) for i in range(len(lines))]
        if limits is not None:
            lo, hi = limits[0][s].min(), limits[1][s].max()
            ax.axhline(lo, color="k", ls="--", lw=0.8)
            ax.axhline(hi, color="k", ls="--", lw=0.8)
            lines.append(ax.lines[-1])
            labels.append(f"limits ({lo:.0f}°, {hi:.0f}°)")
        ax.set_ylabel(f"arm {name}: {ylabel}")
        ax.legend(lines, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[-1, 0].set_xlabel("time (s)")
    return fig


def _joint_angles(record: dict, data: dict):
    return _per_arm(record, data, data["theta"] / DEG, "θ (deg)", "θ{}",
                    (data["joint_lower"] / DEG, data["joint_upper"] / DEG))


def _joint_rates(record: dict, data: dict):
    arms = _arm_slices(record, data)
    fig, axes = plt.subplots(2, len(arms), figsize=(5.5 * len(arms), 6.5), sharex=True,
                             squeeze=False)
    for col, (name, s) in enumerate(arms):
        for row, (key, limit, label) in enumerate((
                ("theta_dot", "vel_limit", "θ̇ (deg/s)"),
                ("theta_ddot", "acc_limit", "θ̈ (deg/s²)"))):
            ax = axes[row, col]
            lines = ax.plot(data["t"], data[key][:, s] / DEG, lw=1)
            bound = data[limit][s].min() / DEG
            ax.axhline(bound, color="r", ls="--", lw=0.9)
            ax.axhline(-bound, color="r", ls="--", lw=0.9)
            ax.set_ylabel(f"arm {name}: {label}")
            if col == len(arms) - 1:
                ax.legend(lines + [ax.lines[-1]], [f"joint {i + 1}" for i in range(len(lines))]
                          + [f"limit ±{bound:.3g}"], fontsize=7, loc="upper left",
                          bbox_to_anchor=(1.01, 1.0))
        axes[-1, col].set_xlabel("time (s)")
    return fig


def _base_attitude(record: dict, data: dict):
    fig, ax = plt.subplots(figsize=(8, 4))
    traj = _trajectory(data)
    rpy = traj.attitude_rpy() / DEG
    for i, name in enumerate(("roll", "pitch", "yaw")):
        ax.plot(data["t"], rpy[:, i], label=name)
    ax.plot(data["t"], traj.attitude_angle() / DEG, "k--", lw=1, label="δφ (rotation angle)")
    geometry = record["geometry"]
    if geometry.get("reactionless"):
        limit = geometry["phi_f_max"] / DEG
        ax.plot([data["t"][-1]], [limit], "rv", label=f"Φ_f limit {limit:.2g}° at t_f")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("base attitude relative to t = 0 (deg)")
    ax.legend(fontsize=8)
    return fig


def _ee_paths(record: dict, data: dict):
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for a, name in enumerate(record["geometry"]["arms"]):
        path, goal = data["ee_pos"][:, a], data["goal_pos"][:, a]
        c = ARM_COLOURS[a % 2]
        ax.plot(*path.T, color=c, label=f"arm {name}: end-effector path")
        ax.scatter(*path[0], color=c, marker="o", s=25, label=f"arm {name}: start")
        ax.scatter(*goal[-1], color=c, marker="*", s=120, edgecolor="k",
                   label=f"arm {name}: target at t_f")
        if np.ptp(goal, axis=0).max() > 1e-9:
            ax.plot(*goal.T, color=c, ls=":", label=f"arm {name}: moving target")
    _label_3d(ax)
    _equal_3d(ax, np.concatenate([data["ee_pos"].reshape(-1, 3),
                                  data["goal_pos"].reshape(-1, 3)]))
    ax.legend(fontsize=7, loc="upper left")
    return fig


def _snapshots(record: dict, data: dict):
    K = len(data["t"])
    picks = sorted({round(i * (K - 1) / 3) for i in range(4)})
    fig = plt.figure(figsize=(4 * len(picks), 4.4))
    limits = scene_limits(record, data)
    for i, k in enumerate(picks):
        ax = fig.add_subplot(1, len(picks), i + 1, projection="3d")
        draw_robot(ax, record, data, k, limits)
        ax.set_title(f"t = {data['t'][k]:.1f} s", fontsize=9)
    return fig


def _distances(record: dict, data: dict):
    if "clearances" not in data and "target_clearances" not in data:
        return None
    names = record["geometry"]["pair_names"]
    clear = data.get("clearances", np.zeros((0, len(data["t"]))))
    base = np.array([n.endswith("-base") for n in names], dtype=bool)
    fig, ax = plt.subplots(figsize=(8, 4))
    checks = np.linspace(0.0, data["t"][-1], record["geometry"]["check_times"])
    lowest = [clear.min()] if clear.size else []
    if "target_clearances" in data:
        target = record["geometry"]["target"]
        near = data["target_clearances"]
        lowest.append(near.min())
        ax.plot(data["t"], near.min(axis=0), color=TARGET_COLOUR,
                label="min arm–target distance (every sample)")
        start = (1 - target["corridor"]) * data["t"][-1]
        ax.axvspan(start, data["t"][-1], color=TARGET_COLOUR, alpha=0.12,
                   label=f"approach corridor (last {target['corridor_links']} link(s) free)")
    for rows, label in ((~base, "arm–arm"), (base, "arm–base")):
        if rows.any():
            nearest = clear[rows].min(axis=0)
            line, = ax.plot(data["t"], nearest, label=f"min {label} distance")
            ax.plot(checks, np.interp(checks, data["t"], nearest), ".", color=line.get_color(),
                    label=f"{label} at the collision-check times")
    d_safe = record["geometry"]["d_safe"]
    ax.axhline(d_safe, color="r", ls="--", label=f"d_safe = {d_safe:g} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("capsule surface distance (m)")
    ax.set_ylim(bottom=min(0.0, *lowest))
    ax.legend(fontsize=8)
    return fig


def _torques(record: dict, data: dict):
    return _per_arm(record, data, data["torques"], "τ (N·m)", "joint {}")


# -- 3D drawing -------------------------------------------------------------------------------


def _box_faces(center: np.ndarray, rot: np.ndarray, half: np.ndarray) -> list[np.ndarray]:
    """The six faces (4 corners each, Σ_I) of a box with centre ``center``, axes ``rot`` (box →
    Σ_I) and half extents ``half``."""
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    world = center + (corners * half) @ np.asarray(rot).T
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [world[list(f)] for f in faces]


def _target_boxes(record: dict, data: dict, k: int) -> list[tuple[dict, list[np.ndarray]]]:
    """Each box of the run's target (if any) with its faces at sample ``k``, Σ_I."""
    target = record["geometry"].get("target")
    if not target or "target_pos" not in data:
        return []
    rot, pos = data["target_rot"][k], data["target_pos"][k]
    return [(b, _box_faces(pos + rot @ np.array(b["center"]), rot @ np.array(b["rotation"]),
                           np.array(b["half"]))) for b in target["boxes"]]


def draw_robot(ax, record: dict, data: dict, k: int, limits: np.ndarray) -> None:
    """The base box, the arms' links (checked capsules thick), the goals and the target's boxes
    (checked ones purple) at sample ``k`` of a run's arrays ``data``, with the run record's
    ``geometry``, on the 3D axes ``ax``."""
    g = record["geometry"]
    if g["base_half"] is not None:
        rot = Rotation.from_quat(data["base_quat"][k], scalar_first=True).as_matrix()
        box = Poly3DCollection(_box_faces(data["base_pos"][k], rot, np.array(g["base_half"])),
                               facecolor="lightgrey", edgecolor="k", alpha=0.35, lw=0.6)
        ax.add_collection3d(box)
    checked = set(g["capsule_links"])
    for a, points in enumerate(data["arm_points"][k]):
        c = ARM_COLOURS[a % 2]
        for link in range(1, len(points)):
            width = 7 if link in checked else 3  # capsules of the checked links drawn thick
            ax.plot(*points[link - 1:link + 1].T, color=c, lw=width, alpha=0.8,
                    solid_capstyle="round")
        ax.scatter(*points[:-1].T, color="k", s=6)
        ax.scatter(*data["goal_pos"][k, a], color=c, marker="*", s=90, edgecolor="k")
    for box, faces in _target_boxes(record, data, k):  # checked boxes coloured, others grey
        ax.add_collection3d(Poly3DCollection(
            faces, facecolor=TARGET_COLOUR if box["checked"] else "silver", edgecolor="k",
            alpha=0.3, lw=0.5))
    ax.set_xlim(limits[0])
    ax.set_ylim(limits[1])
    ax.set_zlim(limits[2])
    ax.set_box_aspect(np.ptp(limits, axis=1))
    _label_3d(ax)


def scene_limits(record: dict, data: dict) -> np.ndarray:
    """Axis limits (3, 2) that hold the base, the arms, the goals and the target at every
    sample, m."""
    half = np.array(record["geometry"]["base_half"] or (0.0, 0.0, 0.0))
    boxes = [np.concatenate(faces) for k in range(len(data["t"]))
             for _, faces in _target_boxes(record, data, k)]
    points = np.concatenate([data["arm_points"].reshape(-1, 3), data["goal_pos"].reshape(-1, 3),
                             data["base_pos"] + half, data["base_pos"] - half, *boxes])
    lo, hi = points.min(axis=0) - 0.2, points.max(axis=0) + 0.2
    return np.stack([lo, hi], axis=1)


def _equal_3d(ax, points: np.ndarray) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, radius = (lo + hi) / 2, max((hi - lo).max() / 2, 0.05) * 1.1
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - radius, c + radius)
    ax.set_box_aspect((1, 1, 1))


def _log_if_positive(ax) -> None:
    """Log scale for costs and infeasibilities, when the axis has positive data to show."""
    values = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    if any((v[np.isfinite(v)] > 0).any() for v in values):
        ax.set_yscale("log")


def _label_3d(ax) -> None:
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.tick_params(labelsize=7)

