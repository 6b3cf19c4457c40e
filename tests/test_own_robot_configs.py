"""Configs that define a robot and a task (model §10): checked before work, planned end to end."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments import config
from experiments.config import ConfigError
from problems.robots import HERE, example_robot_data

ROOT = Path(__file__).resolve().parent.parent

# planar2 as a user's own URDF next to the config: cheap kernels, a real definition path
OWN = """
name = "own"
seeds = 1

[scenarios.my_planar]
robot = {{ urdf = "robots/mine.urdf", ee_frames = ["a_ee"], acc_limit = 0.0175 }}
theta0 = [0.5235988, 1.0471976]
targets = {targets}
orientation = false
capsule_links = []
degree = 6

[solvers.PSO]
type = "ConstrainedPSO"
max_iterations = 10

[solvers.IPOPT]
type = "Ipopt"
compiled = false
max_iterations = 40
"""
THETA_STAR = "[1.7453293, -1.0471976]"  # (100°, −60°): planar_reach's target


def own_config(tmp_path: Path, text: str = OWN, targets: str = THETA_STAR) -> Path:
    (tmp_path / "robots").mkdir(exist_ok=True)
    shutil.copy(HERE / "planar2.urdf", tmp_path / "robots" / "mine.urdf")
    path = tmp_path / "own.toml"
    path.write_text(text.format(targets=targets))
    return path


def test_a_defined_scenario_runs_tabulates_and_draws(tmp_path):
    path = own_config(tmp_path)
    out = tmp_path / "out"
    for args in (["run", str(path), "--out", str(out), "--jobs", "1", "--quiet"],
                 ["figures", str(out / "own")]):
        done = subprocess.run([sys.executable, "-m", "experiments.cli", *args], cwd=tmp_path,
                              capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    summary = pd.read_csv(out / "own" / "tables" / "summary.csv")
    assert list(summary["scenario"].unique()) == ["my_planar"]
    record = json.loads((out / "own" / "runs" / "my_planar__IPOPT__seed0.json").read_text())
    assert record["metrics"]["success"] and record["geometry"]["base_half"] is None
    # the same problem as the bundled planar_reach, stated through the config
    assert record["metrics"]["phi_int"] == pytest.approx(0.0581812, rel=1e-5)
    assert any((out / "own" / "figures").glob("*/snapshots.png"))



@pytest.mark.parametrize(("change", "field"), [
    (('acc_limit = 0.0175 }', 'acc_limit = 0.0175, grip = 1 }'), r"unknown field\(s\) \['grip'\]"),
    (('ee_frames = ["a_ee"], ', ''), "ee_frames is required"),
    (('robots/mine.urdf', 'robots/none.urdf'), "none.urdf"),
    (('theta0 = [0.5235988, 1.0471976]', 'theta0 = [0.5, 9.0]'),
     r"theta0\[1\] = 9.0 rad is outside the limits .* joint 'a_joint2'"),
    (('theta0 = [0.5235988, 1.0471976]\n', ''), r"needs \['theta0'\]"),
    (('capsule_links = []', 'capsule_links = [7]'), "capsule_links must be distinct"),
    (('degree = 6', 'degree = 4'), r"option degree must be an integer in \[5, 30\]"),
])
def test_bad_definitions_name_the_file_and_field(tmp_path, change, field):
    text = OWN.replace(*change)
    assert text != OWN
    with pytest.raises(ConfigError, match=rf"own.toml: scenarios.my_planar: .*{field}"):
        config.load(own_config(tmp_path, text))


def test_bad_pose_targets_name_the_field(tmp_path):
    for targets, field in (('[{ position = [1.0, 2.0, 0.0] }]', "exactly position and rotation"),
                           ('[{ position = [1.0, 2.0, 0.0], rotation = [[1, 0, 0], [0, 1, 0], '
                            '[0, 0, 2]] }]', r"targets\[0\].rotation is not a rotation"),
                           ('[{ position = [1.0, 2.0], rotation = [[1, 0, 0], [0, 1, 0], '
                            '[0, 0, 1]] }]', r"targets\[0\].position")):
        with pytest.raises(ConfigError, match=field):
            config.load(own_config(tmp_path, targets=targets))


def test_a_mounted_robot_from_a_config(tmp_path):
    panda = example_robot_data("panda_description/urdf/panda.urdf")
    shutil.copy(panda, tmp_path / "panda.urdf")
    text = f"""
[scenarios.one_panda]
theta0 = [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
targets = [0.3, -0.3, 0.2, -2.0, 0.1, 1.8, 0.9]
base_box = [0.4, 0.4, 0.4]
[scenarios.one_panda.robot]
base = {{ mass = 150.0, inertia = [16.0, 16.0, 16.0] }}
ee_frames = ["a_panda_hand_tcp"]
arm_names = ["a"]
acc_limit = 0.0175
vel_limit = 0.105
locked_joints = ["a_panda_finger_joint1", "a_panda_finger_joint2"]
[[scenarios.one_panda.robot.mounts]]
urdf = "panda.urdf"
prefix = "a_"
xyz = [0.4, 0.0, 0.0]
rpy = [0.0, {np.pi / 2}, 0.0]
[solvers.PSO]
type = "ConstrainedPSO"
"""
    path = tmp_path / "mounted.toml"
    path.write_text(text)
    experiment = config.load(path)
    options = experiment.runs[0].scenario_options
    assert options["robot"]["mounts"][0]["urdf"] == str(tmp_path / "panda.urdf")
    from experiments.runs import problem_of

    p = problem_of("one_panda", {**options, "compiled": False})
    assert p.robot.n_joints == 7 and p.robot.total_mass == pytest.approx(167.451901)
    assert p.pair_names == ["a3-base", "a4-base", "a5-base", "a6-base", "a7-base"]
    path.write_text(text.replace('prefix = "a_"\n', ''))
    with pytest.raises(ConfigError, match=r"mounted.toml: scenarios.one_panda: robot.mounts"):
        config.load(path)
    joints = 'joints = [' + ", ".join(f'"a_panda_joint{i}"' for i in range(1, 8)) + "]\n"
    named = text.replace('locked_joints = ["a_panda_finger_joint1", "a_panda_finger_joint2"]\n',
                         joints)
    path.write_text(named)
    same = problem_of("one_panda", {**config.load(path).runs[0].scenario_options,
                                    "compiled": False})
    assert same.robot.joint_names == p.robot.joint_names  # the fingers locked by joints=
