"""A look at a task before any solve: the robot at θ₀ with its base box and capsules, and the
goals (position and axes). ``trajopt preview CONFIG`` draws every scenario of a config;
:func:`preview` draws one problem."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from experiments import config, figures, runs  # noqa: E402
from problems.scenario import ScenarioProblem  # noqa: E402
from problems.target import Target  # noqa: E402
from trajopt import pinocchio_reference as ref  # noqa: E402

AXIS = 0.15  # m, length of a goal frame's drawn axes


def preview(problem: ScenarioProblem, path: str | Path) -> Path:
    """Draw ``problem``'s robot at θ₀ (base at the origin of Σ_I), its base box and checked
    capsules, a target's boxes, and each arm's goal at t_f of the default guess (a star and
    its x, y, z axes in red, green, blue) into ``path`` (PNG or PDF); returns the path."""
    path = Path(path)
    sc, robot = problem.scenario, problem.robot
    tf = problem.guess_time()
    goals = problem.goal_frames(tf)
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    data = {"t": np.array([tf]), "base_pos": np.zeros((1, 3)), "base_quat": identity[None],
            "arm_points": ref.arm_points(robot, sc.theta0, identity, np.zeros(3))[None],
            "goal_pos": np.array([[g[0] for g in goals]])}
    if isinstance(sc.task, Target):  # drawn where it is at that t_f
        rot, pos = sc.task.pose(tf)
        data["target_rot"], data["target_pos"] = rot[None], pos[None]
    record = {"geometry": runs.geometry(problem)}
    limits = figures.scene_limits(record, data)
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    figures.draw_robot(ax, record, data, 0, limits)
    for position, rotation, _ in goals:
        for axis, colour in zip(rotation.T, ("r", "g", "b"), strict=True):
            ax.plot(*np.stack([position, position + AXIS * axis]).T, color=colour, lw=1.5)
    ax.set_title(f"{problem.name}: θ₀ and the goals (★)", fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def preview_config(experiment: str | Path, out: Path, scenario: str | None = None) -> list[Path]:
    """:func:`preview` of every scenario of a config (or of the one named ``scenario``) into
    ``out/<scenario>.png``; nothing is compiled or solved."""
    exp = config.load(experiment)
    tasks = {spec.scenario: spec.scenario_options for spec in exp.runs}
    if scenario is not None and scenario not in tasks:
        raise ValueError(f"{exp.path}: no scenario {scenario!r}; its scenarios: {list(tasks)}")
    names = [scenario] if scenario is not None else list(tasks)
    return [preview(runs.problem_of(name, json.loads(json.dumps(tasks[name]))),
                    out / f"{name}.png") for name in names]
