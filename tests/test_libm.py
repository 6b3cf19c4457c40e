"""trajopt.libm: the C library's functions element-wise, and numbers that do not depend on which
vector code numpy picks for the processor."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import NUMPY_AVX512 as AVX512
from conftest import NUMPY_VECTOR_CODE as VECTOR_CODE

from trajopt import libm

RNG = np.random.default_rng(7)
X = RNG.uniform(-4.0, 4.0, 2000)
POSITIVE = RNG.uniform(1e-3, 5.0, 2000)


@pytest.mark.parametrize(("ours", "reference", "args"), [
    (libm.sin, math.sin, (X,)), (libm.cos, math.cos, (X,)), (libm.exp, math.exp, (X,)),
    (libm.log, math.log, (POSITIVE,)), (libm.power, math.pow, (POSITIVE, X)),
    (libm.arctan2, math.atan2, (X, POSITIVE - 2.0))])
def test_each_function_is_the_c_librarys_bit_for_bit(ours, reference, args):
    expected = np.array([reference(*a) for a in zip(*args, strict=True)])
    assert np.array_equal(ours(*args), expected)


def test_functions_broadcast_and_keep_the_c_librarys_special_values():
    tau, k = np.linspace(0.0, 1.0, 5), np.arange(3)[:, None]
    assert libm.power(tau, k).shape == (3, 5)
    assert np.array_equal(libm.power(tau, k), [[1.0] * 5, tau, tau * tau])
    with np.errstate(all="ignore"):
        assert libm.log(0.0) == -np.inf and np.isnan(libm.log(-1.0))
        assert libm.exp(1000.0) == np.inf and libm.exp(-1000.0) == 0.0
        assert np.isnan(libm.power(-8.0, 1 / 3)) and libm.power(0.0, -1.0) == np.inf
    assert libm.arctan2(0.0, -1.0) == math.pi
    assert np.array_equal(libm.sinc(np.array([0.0, 0.5, 1.0])),
                          [1.0, math.sin(math.pi / 2) / (math.pi / 2), np.sinc(1.0)])


DIGEST = """
import hashlib, numpy as np, problems
from problems.benchmarks import BENCHMARKS
from solvers.evaluation import Evaluations
from solvers.local import polish
from trajopt import codegen, pinocchio_reference as ref
from trajopt.bezier import bernstein, derivative_basis
from trajopt.trajectory import Trajectory
h, rng = hashlib.sha256(), np.random.default_rng(0)
for name, b in sorted(BENCHMARKS.items()):
    lo, hi = np.array(b.lower), np.array(b.upper)
    X = lo + (hi - lo) * rng.uniform(0.0, 1.0, (32, lo.size))
    with np.errstate(all="ignore"):
        h.update(np.ascontiguousarray(b.objective(X), dtype=float).tobytes())
        h.update(b.constraints(X).tobytes())
for degree in (5, 9):
    h.update(bernstein(degree, rng.uniform(0.0, 1.0, 50)).tobytes())
    h.update(derivative_basis(degree, rng.uniform(0.0, 1.0, 50), 2).tobytes())
q = rng.normal(size=(40, 4))
q /= np.linalg.norm(q, axis=1, keepdims=True)
traj = Trajectory(**{f: None for f in Trajectory.__dataclass_fields__} | {"base_quat": q})
h.update(traj.attitude_angle().tobytes())
p = problems.get("single_arm_reach", compiled=False)
cp = rng.uniform(-1.0, 1.0, (p.robot.n_joints, p.options.degree + 1))
h.update(ref.attitude_loop(p.robot, cp, 10).tobytes())
h.update(codegen._source([p.transcription.evaluator], ())[2].encode())
normals = rng.normal(size=(150, 6))
offsets = rng.uniform(1.0, 30.0, 150)  # most rows far from active: the local search aggregates
box = problems.from_functions(
    lambda X: ((X - 3.0) ** 2).sum(axis=1),
    lambda X: X @ normals.T + 0.1 * (X * X).sum(axis=1)[:, None] - offsets,
    [-5.0] * 6, [5.0] * 6,
    jacobian=lambda X: (2 * (X - 3.0), normals[None] + 0.2 * X[:, None, :]))
h.update(polish(Evaluations(box, None, None, None, 0.0), np.zeros(6), box.lower, box.upper,
                100).x.tobytes())
print(h.hexdigest())
"""


def digest(disabled: list[str]) -> str:
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    if disabled:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(disabled)
    done = subprocess.run([sys.executable, "-c", DIGEST], capture_output=True, text=True,
                          env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.strip()


@pytest.mark.skipif(not VECTOR_CODE, reason="numpy runs no processor-specific code here")
def test_numbers_are_those_of_numpy_without_its_vector_code():
    """Benchmarks, Bézier bases, the attitude angle, the reference's Magnus steps, the C
    generated for a scenario and the swarm's local search with far rows aggregated: the same
    bits with all of numpy's processor-specific code, with that of AVX-512 switched off (as on
    an AVX2 processor) and with its baseline code only (with its AVX-512 code, ``tau ** k`` put
    other constants into the generated C, and an aggregate by ``exp`` moved the search)."""
    native = digest([])
    assert digest(AVX512) == native
    assert digest(VECTOR_CODE) == native
