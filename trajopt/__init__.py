"""trajopt: coordinated trajectory planning for free-floating space robots by optimisation.

The public API in one namespace::

    import trajopt

    problem = trajopt.get("dual_arm_reach")
    result = trajopt.Hybrid().solve(problem, seed=0)

    robot = trajopt.load("dasr7")              # or trajopt.Robot(urdf, ee_frames, ...)
    task = trajopt.define(robot, theta0, [trajopt.Pose(position, rotation), ...])

The names resolve lazily to their homes in :mod:`problems`, :mod:`solvers`,
:mod:`problems.robots` and this package's modules, which stay importable on their own.

Importing it fixes the BLAS kernels and threads first (:mod:`trajopt.blas`), so that results are
the same bits on every x86-64 processor with AVX2.
"""

from __future__ import annotations

import importlib

from trajopt import blas as _blas

_blas.pin()

_HOMES = {
    # robots and their mounting
    "Robot": "trajopt.robot", "Arm": "trajopt.robot",
    "Base": "trajopt.mount", "Mount": "trajopt.mount", "mount_arms": "trajopt.mount",
    "load": "problems.robots", "robot_names": "problems.robots",
    # problems
    "get": "problems", "names": "problems", "define": "problems", "Pose": "problems",
    "from_functions": "problems", "Problem": "problems", "ScenarioProblem": "problems",
    "NLP": "problems", "Target": "problems", "Box": "problems",
    # solvers
    "ConstrainedPSO": "solvers", "Ipopt": "solvers", "Hybrid": "solvers", "Result": "solvers",
    "Solver": "solvers", "make_solver": "solvers",
}
_RENAMED = {"make_solver": "make", "robot_names": "names"}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    """The public name ``name`` from its home module (PEP 562: imported on first use, since
    :mod:`problems` and :mod:`solvers` import this package themselves)."""
    if name not in _HOMES:
        raise AttributeError(f"module 'trajopt' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOMES[name]), _RENAMED.get(name, name))
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
