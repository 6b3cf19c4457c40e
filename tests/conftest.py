"""Shared fixtures: robots, models and rollouts are built once per test session."""

from __future__ import annotations

import trajopt  # noqa: F401 (first: it fixes the BLAS kernels before numpy loads them)

# isort: split
import functools
import multiprocessing
from collections.abc import Callable

import numpy as np
import pytest

from problems.robots import load
from trajopt.bezier import BezierJoints
from trajopt.kinematics import FreeFloatingModel
from trajopt.robot import Robot
from trajopt.rollout import Rollout

THETA0_ARM = np.deg2rad([0.0, 45.0, 0.0, -90.0, 0.0, 45.0, 0.0])

try:  # numpy ≥ 2
    from numpy._core import _multiarray_umath as _umath
except ImportError:  # numpy 1.x
    from numpy.core import _multiarray_umath as _umath

NUMPY_VECTOR_CODE = [f for f in _umath.__cpu_dispatch__ if _umath.__cpu_features__.get(f)]
"""numpy's processor-specific code paths that this processor runs (X86_V3, X86_V4, ...)."""
NUMPY_AVX512 = [f for f in NUMPY_VECTOR_CODE if f.startswith(("X86_V4", "AVX512"))]
"""Those of them that need AVX-512: without them (``NPY_DISABLE_CPU_FEATURES``) numpy runs what
it runs on an AVX2 processor."""


@functools.cache
def robot(name: str) -> Robot:
    return load(name)


@functools.cache
def model(name: str, base: str = "floating") -> FreeFloatingModel:
    return FreeFloatingModel(robot(name), base)


@functools.cache
def rollout(name: str, base: str = "floating", degree: int = 7, steps: int = 8) -> Rollout:
    return Rollout(model(name, base), degree, steps)


def theta0(name: str) -> np.ndarray:
    """The model §4 initial configuration of a robot, rad."""
    return {"dasr7": np.concatenate([THETA0_ARM, THETA0_ARM]), "single_arm": THETA0_ARM,
            "planar2": np.deg2rad([30.0, 60.0])}[name]


def bezier(name: str, degree: int = 7, **options) -> BezierJoints:
    r = robot(name)
    return BezierJoints(theta0(name), r.lower, r.upper, r.vel_limit, r.acc_limit,
                        degree=degree, **options)


def large_motion(name: str, rng: np.random.Generator, degree: int = 7,
                 swing_deg: float = 70.0) -> np.ndarray:
    """Control points of a random rest-to-rest curve; each joint swings ½–1 × ``swing_deg``."""
    r, bz = robot(name), bezier(name, degree)
    th0 = theta0(name)
    swing = rng.choice([-1.0, 1.0], r.n_joints) * rng.uniform(0.5, 1.0, r.n_joints) * swing_deg
    thf = np.clip(th0 + np.deg2rad(swing), r.lower + 0.05, r.upper - 0.05)
    x = bz.straight_line(thf) + np.deg2rad(rng.normal(0.0, 10.0, bz.n_var))
    return bz.control_points(np.clip(x, bz.lower_bounds, bz.upper_bounds))


def _put(queue, call: Callable[[], object]) -> None:
    queue.put(call())


def in_forked_child(call: Callable[[], object], timeout: float = 120.0) -> object:
    """``call()``'s value, computed in a child forked now (which inherits ``call`` unpickled),
    failing if the child does not answer within ``timeout`` s or ends with an error."""
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_put, args=(queue, call), daemon=True)
    child.start()
    try:
        got = queue.get(timeout=timeout)
        child.join(timeout=60)
    finally:
        child.kill()
    assert child.exitcode == 0
    return got


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20181)
