"""The tumbling target: its closed-form motion against Euler's equations (solve_ivp), its checks,
its config table, and (slow) plans that capture it clear of its boxes at every sample."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

import problems
from experiments.scenario_tables import from_table, target_from_table
from problems.catalog import GRASP_ROT, ROCKET_BODY, SPINNING
from problems.robots import load
from problems.target import Box, Target
from trajopt.pose import Pose

GRASPS = (Pose((-0.4, 0.3, 0.0), GRASP_ROT), Pose((-0.4, -0.3, 0.0), GRASP_ROT))
HORIZON = 120.0  # s, the capture's largest t_f
ROCKET_BODY_THETA0 = problems.get("dual_arm_capture_tumbling").scenario.theta0


def euler_reference(target: Target, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R(t) and c(t) of a torque-free, force-free body by solve_ivp of Euler's equations
    I ω̇ = −ω × Iω and Ṙ = R[ω]× (rtol 1e-12), independent of the closed form."""
    inertia = target._inertia

    def rates(_, y):
        rot, w = y[:9].reshape(3, 3), y[9:]
        skew = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        return np.concatenate([(rot @ skew).ravel(),
                               np.linalg.solve(inertia, -np.cross(w, inertia @ w))])

    y0 = np.concatenate([np.array(target.rotation).ravel(), target.rate])
    sol = solve_ivp(rates, (0.0, times[-1]), y0, method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=times)
    rots = []
    for y in sol.y.T:
        u, _, vt = np.linalg.svd(y[:9].reshape(3, 3))  # the nearest rotation
        rots.append(u @ vt)
    return np.array(rots), np.array(target.position) + np.outer(times, target.velocity)


TUMBLERS = {
    "rocket_body": ROCKET_BODY,
    # a symmetry axis off the target frame's axes, an initial attitude, a fast nutation
    "tilted": Target(position=(2.0, -1.0, 0.5), grasps=GRASPS[:1], velocity=(0.01, -0.02, 0.005),
                     rotation=Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix(),
                     inertia=(lambda u: u @ np.diag([8.0, 2.0, 8.0]) @ u.T)(
                         Rotation.from_euler("zyx", [15, 25, -40], degrees=True).as_matrix()),
                     rate=tuple(np.radians([2.0, -3.0, 4.0]))),
    "spinning_cube": SPINNING,
}


@pytest.mark.parametrize("name", list(TUMBLERS))
def test_motion_is_that_of_eulers_equations(name):
    target = TUMBLERS[name]
    times = np.linspace(0.0, HORIZON, 25)
    rots, positions = euler_reference(target, times)
    for t, rot, pos in zip(times, rots, positions, strict=True):
        mine, at = target.pose(t)
        assert Rotation.from_matrix(rot.T @ mine).magnitude() <= 1e-9
        assert np.abs(at - pos).max() <= 1e-9


def test_grasp_velocity_is_the_derivative_of_its_position():
    target = TUMBLERS["tilted"]
    h = 1e-4  # s: central differences, error ~h²·|a| ≈ 1e-13 m/s

    def frame(t):
        return target.frames_of(target.numbers(), 1, t)[0]

    for t in (0.0, 37.0, HORIZON):
        fd = (np.array(frame(t + h).pos) - np.array(frame(t - h).pos)).ravel() / (2 * h)
        assert np.abs(np.array(frame(t).vel).ravel() - fd).max() <= 1e-9


def test_the_spinning_cube_keeps_its_numbers():
    """dual_arm_capture (model §4): a rotation about x at 2°/s, grasps at (−0.3, ±0.3, 0)."""
    for t in (0.0, 20.0, 75.5, HORIZON):
        angle = math.radians(2.0) * t
        c, s = math.cos(angle), math.sin(angle)
        rot_x = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        rot, pos = SPINNING.pose(t)
        assert np.abs(rot - rot_x).max() <= 1e-15
        assert np.abs(pos - [3.3, 0.0, 0.0]).max() == 0.0
        frames = SPINNING.frames_of(SPINNING.numbers(), 2, t)
        for frame, y in zip(frames, (0.3, -0.3), strict=True):
            arm = rot_x @ [-0.3, y, 0.0]
            assert np.abs(np.array(frame.pos).ravel() - ([3.3, 0, 0] + arm)).max() <= 1e-15
            spin = np.cross([math.radians(2.0), 0, 0], arm)
            assert np.abs(np.array(frame.vel).ravel() - spin).max() <= 1e-17


@pytest.mark.parametrize(("fields", "message"), [
    ({"inertia": (1.0, 2.0, 3.0)}, "axisymmetric"),
    ({"inertia": (1.0, 1.0, -1.0)}, "positive definite"),
    ({"inertia": (1.0, 1.0, 3.0)}, "not a rigid body"),
    ({"inertia": [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}, "symmetric"),
    ({"rate": (1.0, 2.0)}, "target.rate"),
    ({"velocity": (0.0, float("nan"), 0.0)}, "target.velocity"),
    ({"rotation": np.diag([1.0, 1.0, -1.0])}, "target.rotation"),
    ({"corridor": 1.0}, "target.corridor"),
    ({"corridor_links": -1}, "target.corridor_links"),
    ({"grasps": (Pose((0.0, 0.0, 0.0), np.eye(3)),)}, "inside box 'body'"),
    ({"grasps": ()}, "target.grasps"),
])
def test_bad_target_fields_are_named(fields, message):
    base = {"position": (3.0, 0.0, 0.0), "grasps": GRASPS, "boxes": (Box((0.4, 0.4, 0.9)),)}
    with pytest.raises(ValueError, match=message):
        Target(**{**base, **fields})


def test_bad_box_fields_are_named():
    with pytest.raises(ValueError, match="box 'panel': half extents must be positive"):
        Box((0.1, 0.0, 0.2), name="panel")
    with pytest.raises(ValueError, match="box 'panel': rotation"):
        Box((0.1, 0.1, 0.2), rotation=np.ones((3, 3)), name="panel")


def test_a_target_needs_one_grasp_per_arm():
    with pytest.raises(ValueError, match="one Pose per arm"):
        problems.define(load("dasr7"), np.zeros(14), Target((3.0, 0, 0), GRASPS[:1]))


CONFIG_TARGET = {
    "position": [3.6, 0.0, 0.0], "velocity": [-0.002, 0.001, 0.0],
    "inertia": [161.7, 161.7, 53.3], "rate": list(np.radians([2.0, 0.0, 0.5])),
    "grasps": [{"position": [-0.4, 0.3, 0.0], "rotation": [list(r) for r in GRASP_ROT]},
               {"position": [-0.4, -0.3, 0.0], "rotation": [list(r) for r in GRASP_ROT]}],
    "boxes": [{"half": [0.4, 0.4, 0.9], "name": "body"},
              {"half": [0.02, 0.4, 0.4], "center": [0.0, 0.0, 1.3], "name": "panel"}],
    "corridor": 0.15, "corridor_links": 2,
}


def test_a_config_target_is_the_python_one():
    mine = target_from_table(CONFIG_TARGET)
    assert mine.boxes == ROCKET_BODY.boxes
    assert (mine.corridor, mine.corridor_links) == (ROCKET_BODY.corridor, 2)
    for key, value in ROCKET_BODY.numbers().items():
        assert np.array_equal(mine.numbers()[key], value), key
    bundled = problems.get("dual_arm_capture_tumbling")
    table = {"robot": "dasr7", "theta0": list(bundled.scenario.theta0), "target": CONFIG_TARGET,
             "base_box": [0.5, 0.5, 0.5], "tf_bounds": [20.0, 120.0]}
    mine = from_table("my_capture", table)
    from_python = problems.define(load("dasr7"), bundled.scenario.theta0, ROCKET_BODY,
                                  base_box=(0.5, 0.5, 0.5), tf_bounds=(20.0, 120.0))
    assert np.array_equal(from_python.transcription.parameters.values,
                          bundled.transcription.parameters.values)
    assert mine.scenario.end == "velocity" and mine.options.tf_mode == "variable"
    # the same numbers as inputs of the same code
    assert np.array_equal(mine.transcription.parameters.values,
                          bundled.transcription.parameters.values)
    assert mine.transcription.obstacles.names == bundled.transcription.obstacles.names


@pytest.mark.parametrize(("table", "message"), [
    ({"spin": 1.0}, r"target: unknown field\(s\) \['spin'\]"),
    ({"boxes": [{"size": [1, 1, 1]}]}, r"target.boxes\[0\]: needs half"),
    ({"position": None}, "target.position"),
])
def test_bad_config_target_fields_are_named(table, message):
    with pytest.raises(ValueError, match=message):
        target_from_table({**CONFIG_TARGET, **table})


def box_distance(p: np.ndarray, q: np.ndarray, half: np.ndarray) -> float:
    """Distance (m) of segment [p, q] from the box |x_i| ≤ half_i, by Brent's method on the
    convex distance along the segment: independent of the closed form in trajopt.distance."""
    from scipy.optimize import minimize_scalar

    def outside(s: float) -> float:
        return float(np.linalg.norm(np.maximum(np.abs(p + s * (q - p)) - half, 0.0)))

    best = minimize_scalar(outside, bounds=(0.0, 1.0), method="bounded",
                           options={"xatol": 1e-12})
    return min(best.fun, outside(0.0), outside(1.0))


def independent_target_clearances(problem, traj) -> tuple[np.ndarray, np.ndarray]:
    """Capsule–box clearances (m) at every rollout sample from Pinocchio's link points and the
    target's pose, (rows, K), and the mask of the rows the corridor frees."""
    from trajopt import pinocchio_reference as ref

    task, sc = problem.scenario.task, problem.scenario
    freed = sorted(sc.capsule_links)[-task.corridor_links:] if task.corridor_links else []
    rows, corridor = [], []
    for k, t in enumerate(traj.t):
        rot_t, pos_t = task.pose(t)
        points = ref.arm_points(problem.robot, traj.theta[k], traj.base_quat[k], traj.base_pos[k])
        column, free = [], []
        for arm in points:
            for link in sc.capsule_links:
                ends = [rot_t.T @ (arm[i] - pos_t) for i in (link - 1, link)]
                for box in task.obstacles:
                    axes = np.array(box.rotation)
                    local = [axes.T @ (e - np.array(box.center)) for e in ends]
                    column.append(box_distance(*local, np.array(box.half)) - sc.capsule_radius)
                    free.append(link in freed and t / traj.tf > 1 - task.corridor)
        rows.append(column)
        corridor.append(free)
    return np.array(rows).T, np.array(corridor).T


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["IPOPT", "Hybrid"])
def test_the_tumbling_capture_plans_clear_of_the_target(solver):
    from experiments.runs import replay
    from solvers import Hybrid, Ipopt

    p = problems.get("dual_arm_capture_tumbling")
    result = (Ipopt() if solver == "IPOPT" else Hybrid()).solve(p, seed=0)
    assert result.success, result.message
    m = p.metrics(result.x, torques=False)
    assert m["e_p"] <= 5e-3 and m["e_o"] <= math.radians(0.5) and m["e_v"] <= 1e-3
    traj = p.rollout(result.x)
    mine, freed = independent_target_clearances(p, traj)
    theirs = p.target_clearances(traj)
    assert np.abs(mine - theirs).max() <= 1e-6  # the compiled kernel, at every sample
    # every capsule d_safe away from the body and the panel, at all (s + 1)N + 1 samples, but in
    # the approach corridor
    assert mine[~freed].min() >= p.options.d_safe - 1e-6
    check = replay(p, traj)
    assert check["kinematic_ee_pos_m"] <= 1e-6 and check["kinematic_attitude_rad"] <= 1e-6


def toml_value(value) -> str:
    """A TOML value of numbers, strings, lists and tables."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(float(value)) if not isinstance(value, int) else str(value)


@pytest.mark.slow
def test_a_target_of_ones_own_plans_from_a_config_end_to_end(tmp_path):
    """``trajopt run`` on a config whose target table is a user's: a slower spin, a new drift
    (numbers only: the compiled code is the bundled scenario's)."""
    import csv
    import subprocess
    import sys

    target = {**CONFIG_TARGET, "rate": list(np.radians([1.5, 0.0, 0.3])),
              "velocity": [-0.001, -0.001, 0.0]}
    lines = ['name = "own_capture"', "seeds = 1", "[scenarios.own_capture]", 'robot = "dasr7"',
             f"theta0 = {toml_value(list(ROCKET_BODY_THETA0))}", "base_box = [0.5, 0.5, 0.5]",
             "tf_bounds = [20.0, 120.0]", "[scenarios.own_capture.target]",
             *[f"{k} = {toml_value(v)}" for k, v in target.items()],
             "[solvers.IPOPT]", 'type = "Ipopt"', "seeds = [0]", "max_iterations = 1000"]
    path = tmp_path / "own_capture.toml"
    path.write_text("\n".join(lines) + "\n")
    done = subprocess.run([sys.executable, "-m", "experiments.cli", "run", str(path), "--out",
                           str(tmp_path / "out"), "--quiet", "--jobs", "1"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    run_dir = tmp_path / "out" / "own_capture"
    with open(run_dir / "tables" / "summary.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert (row["successes"], row["runs"]) == ("1", "1"), row
    assert (run_dir / "figures" / "own_capture__IPOPT__seed0" / "motion.gif").stat().st_size > 0
