"""The URDF robots of model §2: up to date with their generator, and the numbers they carry."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import robot

from problems.robots import HERE, load, names
from problems.robots.build import documents
from trajopt.robot import Robot


def test_committed_urdfs_match_the_generator():
    for stem, text in documents().items():
        assert (HERE / f"{stem}.urdf").read_text() == text, "run python -m problems.robots.build"


def test_dasr7_numbers():
    r = robot("dasr7")
    assert r.n_joints == 14 and [a.name for a in r.arms] == ["a", "b"]
    assert r.arms[0].joints == tuple(range(7)) and r.arms[1].joints == tuple(range(7, 14))
    assert r.total_mass == pytest.approx(500.0 + 2 * (8 + 8 + 15 + 12 + 5 + 4 + 3))
    limits = np.deg2rad([170, 120, 170, 150, 170, 120, 170] * 2)
    np.testing.assert_allclose(r.upper, limits)
    np.testing.assert_allclose(r.lower, -limits)
    np.testing.assert_allclose(r.vel_limit, np.deg2rad(6.0))
    np.testing.assert_allclose(r.acc_limit, np.deg2rad(1.0))
    link3 = r.model.inertias[4]  # joint index 4 = arm a joint 3
    assert link3.mass == 15.0
    np.testing.assert_allclose(link3.lever, [0, 0, 0.5])
    np.testing.assert_allclose(np.diag(link3.inertia),
                               [15 * (3 * 0.06**2 + 1.0) / 12] * 2 + [15 * 0.06**2 / 2])


def test_arm_points_along_base_x_at_zero():
    import pinocchio as pin

    r = robot("dasr7")
    data = r.model.createData()
    pin.framesForwardKinematics(r.model, data, r.configuration(np.zeros(14)))
    reach = 0.25 + 0.25 + 1.0 + 1.0 + 0.2 + 0.2 + 0.2
    np.testing.assert_allclose(data.oMf[r.arms[0].ee_frame].translation,
                               [0.5 + reach, 0.35, 0.0], atol=1e-12)
    np.testing.assert_allclose(data.oMf[r.arms[1].ee_frame].translation,
                               [0.5 + reach, -0.35, 0.0], atol=1e-12)


def test_variants():
    assert robot("single_arm").n_joints == 7
    planar = robot("planar2")
    assert planar.n_joints == 2 and planar.total_mass == pytest.approx(120.0)
    assert set(names()) == {"dasr7", "single_arm", "planar2", "panda_pair", "kinova"}


def test_bad_robot_inputs(tmp_path):
    with pytest.raises(ValueError, match="valid robots"):
        load("dasr9")
    with pytest.raises(FileNotFoundError, match="missing.urdf"):
        Robot(tmp_path / "missing.urdf", ["a_ee"], 0.1)
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='base'></robot")
    with pytest.raises(ValueError, match="broken.urdf"):
        Robot(broken, ["a_ee"], 0.1)
    with pytest.raises(ValueError, match="no end-effector frame 'hand'"):
        Robot(HERE / "dasr7.urdf", ["hand"], 0.1)
    with pytest.raises(ValueError, match="acceleration limit"):
        Robot(HERE / "dasr7.urdf", ["a_ee"], -1.0)
