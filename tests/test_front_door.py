"""``import trajopt`` is enough: every public name resolves to the object of its home module."""

from __future__ import annotations

import subprocess
import sys

import pytest

import trajopt


def test_every_public_name_is_the_object_of_its_home():
    import problems
    import problems.robots
    import solvers
    from trajopt import mount, robot

    expected = {
        robot: ["Robot", "Arm"], mount: ["Base", "Mount", "mount_arms"],
        problems.robots: ["load", ("robot_names", "names")],
        problems: ["get", "names", "define", "Pose", "from_functions", "Problem",
                   "ScenarioProblem", "NLP", "Target", "Box"],
        solvers: ["ConstrainedPSO", "Ipopt", "Hybrid", "Result", "Solver",
                  ("make_solver", "make")]}
    listed = []
    for home, names in expected.items():
        for name in names:
            public, own = name if isinstance(name, tuple) else (name, name)
            assert getattr(trajopt, public) is getattr(home, own), public
            listed.append(public)
    assert sorted(listed) == trajopt.__all__
    assert set(trajopt.__all__) <= set(dir(trajopt))
    with pytest.raises(AttributeError, match="no attribute 'Planner'"):
        trajopt.Planner  # noqa: B018


def test_import_trajopt_alone_plans():
    """In a fresh interpreter, the front door alone states and solves a problem."""
    code = ("import numpy as np, trajopt\n"
            "p = trajopt.get('planar_reach')\n"
            "r = trajopt.ConstrainedPSO(max_iterations=20).solve(p, seed=0)\n"
            "assert isinstance(trajopt.Ipopt(), trajopt.Solver) and r.nfev > 0\n"
            "print(type(trajopt.load('planar2')).__name__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "Robot"
