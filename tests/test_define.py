"""problems.define: a user's robot and task become a Problem like a bundled scenario (model §10)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import problems
from problems.robots import load
from trajopt.kinematics import FreeFloatingModel

READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])  # rad
STAR = np.array([0.3, -0.3, 0.2, -2.0, 0.1, 1.8, 0.9, -0.3, -0.3, -0.2, -2.0, -0.1, 1.8, 0.6])


@functools.cache
def pair():
    return load("panda_pair")


def poses(theta_star: np.ndarray) -> list[problems.Pose]:
    """The goal poses that fixed-base FK gives at θ*."""
    pos, rot = (np.array(a) for a in FreeFloatingModel(pair(), "fixed").ee_poses(theta_star))
    return [problems.Pose(pos[:, a], rot[:, 3 * a:3 * a + 3]) for a in range(2)]


def test_pose_targets_and_theta_star_state_the_same_problem(rng):
    start = np.concatenate([READY, READY])
    by_pose = problems.define(pair(), start, poses(STAR), capsule_radius=0.06,
                              base_box=(0.4, 0.4, 0.4), compiled=False)
    by_theta = problems.define(pair(), start, STAR, capsule_radius=0.06,
                               base_box=(0.4, 0.4, 0.4), compiled=False)
    assert by_pose.name == "panda_pair_phi_int" and by_pose.n_var == 42
    assert len(by_pose.pair_names) == 5 * 5 + 2 * 5  # links 3–7 of a × b, each × the base box
    X = np.clip(by_pose.default_guess() + 0.05 * rng.normal(size=(3, 42)), by_pose.lower,
                by_pose.upper)
    for a, b in zip(by_pose.evaluate(X), by_theta.evaluate(X), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    # the task is met exactly when the hands are at the poses: with the base fixed, θ* does it
    fixed = problems.define(pair(), start, poses(STAR), base="fixed", compiled=False)
    m = fixed.metrics(fixed.straight_guess(STAR), torques=False)
    assert m["e_p"] < 1e-12 and m["e_o"] < 1e-7 and m["success"]


def test_a_bundled_scenario_is_a_definition_too(rng):
    bundled = problems.get("dual_arm_reach", compiled=False)
    sc = bundled.scenario
    mine = problems.define(load("dasr7"), sc.theta0, sc.task.theta_star, capsule_radius=0.07,
                           capsule_links=(3, 4, 5, 6, 7), base_box=(0.5, 0.5, 0.5),
                           compiled=False)
    assert mine.pair_names == bundled.pair_names
    X = np.clip(bundled.default_guess() + 0.05 * rng.normal(size=(3, 42)), bundled.lower,
                bundled.upper)
    for a, b in zip(mine.evaluate(X), bundled.evaluate(X), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("change, message", [
    ({"theta0": np.concatenate([READY, READY[:-1], [9.0]])},
     r"theta0\[13\] = 9.0 rad is outside the limits .* of joint 'b_panda_joint7'"),
    ({"theta0": np.full(13, 0.1)}, r"theta0 must be 14 joint angles .*got shape \(13,\)"),
    ({"theta0": np.concatenate([READY, READY[:-1], [np.nan]])}, r"theta0\[13\].* finite"),
    ({"targets": "poses"}, r"targets must be 14 joint angles"),
    ({"targets": np.full(14, np.inf)}, r"targets\[0\].*must be finite"),
    ({"objective": "energy"}, r"objective must be one of \['phi_int', 'tf'\]"),
    ({"capsule_radius": -0.1}, r"capsule_radius must be a positive"),
    ({"capsule_links": (3, 9)}, r"capsule_links must be distinct link numbers in 1..7"),
    ({"base_box": (0.4, 0.4)}, r"base_box must be None or 3 positive half extents"),
    ({"robot": "panda_pair"}, r"robot must be a trajopt.robot.Robot"),
    ({"degree": 3}, r"option degree must be an integer in \[5, 30\]"),
])
def test_bad_definitions_name_the_field(change, message):
    args = {"robot": pair(), "theta0": np.concatenate([READY, READY]), "targets": STAR,
            "objective": "phi_int", **change}
    with pytest.raises(ValueError, match=message):
        problems.define(**args)


def test_bad_poses_name_the_field():
    good = poses(STAR)
    start = np.concatenate([READY, READY])
    skew = problems.Pose(good[1].position, good[1].rotation * np.array([1.0, 1.0, 1.01]))
    mirror = problems.Pose(good[1].position, -good[1].rotation)
    cases = (([good[0]], r"one Pose per arm \(2: \['a', 'b'\]\), got 1"),
             ([good[0], skew], r"targets\[1\].rotation is not a rotation"),
             ([good[0], mirror], r"targets\[1\].rotation is not a rotation"),
             ([good[0], problems.Pose([0.0, np.nan, 0.0], np.eye(3))],
              r"targets\[1\].position must be 3 finite numbers"),
             ([good[0], problems.Pose([0.0, 0.0], np.eye(3))], r"targets\[1\].position"),
             ([problems.Pose(good[0].position, np.eye(2)), good[1]],
              r"targets\[0\].rotation must be a finite 3x3 matrix"))
    for targets, message in cases:
        with pytest.raises(ValueError, match=message):
            problems.define(pair(), start, targets)
