"""Property-based tests: random shapes, dtypes, NaN/inf and out-of-box values never crash, hang
or give non-finite numbers; every call returns its documented shapes or raises ValueError."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import problems
import solvers
from trajopt.rollout import NODES

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
SPECIAL = (np.nan, np.inf, -np.inf)


@functools.cache
def planar() -> problems.Problem:
    return problems.get("planar_reach", steps=8)


@functools.cache
def functions() -> problems.Problem:
    """A smooth from_functions problem: a shifted sphere under one disc constraint."""
    return problems.from_functions(lambda X: ((X - 0.3) ** 2).sum(axis=1),
                                   lambda X: (X[:, :2] ** 2).sum(axis=1, keepdims=True) - 1.0,
                                   [-2.0, -2.0, -2.0], [2.0, 2.0, 2.0], name="sphere")


PROBLEMS = {"planar_reach": planar, "from_functions": functions}


@st.composite
def arrays(draw, problem: problems.Problem, max_rows: int = 3):
    """Arrays of any small shape and dtype, most of them of one or a few points, whose values
    lie up to 3 box widths outside the box, or are NaN or ±inf."""
    n = problem.n_var
    shape = draw(st.one_of(
        st.tuples(st.integers(0, max_rows), st.just(n)),
        st.tuples(st.just(n)),
        hnp.array_shapes(min_dims=0, max_dims=3, max_side=n + 1)))
    width = problem.upper - problem.lower
    unit = draw(hnp.arrays(np.float64, shape, elements=st.floats(-3.0, 4.0)))
    values = problem.lower + unit * width[: shape[-1]] if shape and shape[-1] == n \
        else unit * 10.0
    if draw(st.booleans()) and values.size:  # a special value somewhere
        flat = values.reshape(-1)
        flat[draw(st.integers(0, flat.size - 1))] = draw(st.sampled_from(SPECIAL))
    dtype = draw(st.sampled_from([np.float64, np.float32, np.int64, object, "text"]))
    if dtype == "text":
        return values.astype(str)
    with np.errstate(invalid="ignore", over="ignore"):
        return values.astype(dtype) if np.isfinite(values).all() or dtype != np.int64 \
            else values


def _finite(*arrays) -> None:
    for a in arrays:
        assert np.all(np.isfinite(np.asarray(a, dtype=float))), a


@pytest.mark.parametrize("name", PROBLEMS)
@SETTINGS
@given(data=st.data())
def test_evaluate_returns_finite_batches_or_raises_value_error(name, data):
    problem = PROBLEMS[name]()
    X = data.draw(arrays(problem))
    try:
        F, G = problem.evaluate(X)
    except ValueError:
        event("ValueError")
        return
    event("evaluated")
    m = 1 if np.ndim(X) == 1 else np.shape(X)[0]
    assert F.shape == (m,) and G.shape == (m, problem.n_con)
    _finite(F, G)


@SETTINGS
@given(data=st.data())
def test_rollout_and_metrics_return_finite_values_or_raise_value_error(data):
    problem = planar()
    x = data.draw(arrays(problem, max_rows=2))
    try:
        traj = problem.rollout(x)
    except ValueError:
        traj = None
    if traj is not None:
        k, n = len(traj.t), problem.robot.n_joints
        samples = (NODES + 1) * problem.options.steps + 1
        assert k == len(problem.transcription.rollout_model.tau) == samples
        assert traj.theta.shape == traj.theta_dot.shape == traj.theta_ddot.shape == (k, n)
        assert traj.base_quat.shape == (k, 4) and traj.ee_pos.shape == (k, 1, 3)
        _finite(traj.t, traj.theta, traj.theta_dot, traj.theta_ddot, traj.base_quat,
                traj.base_pos, traj.base_omega, traj.ee_pos, traj.ee_rot, traj.tf)
    try:
        m = problem.metrics(x)
    except ValueError:
        assert traj is None  # metrics takes what rollout takes
        event("ValueError")
        return
    event("measured")
    assert traj is not None and isinstance(m["success"], bool)
    _finite(*(v for key, v in m.items() if key not in ("success", "feasible", "d_min")))
    assert m["tf"] == pytest.approx(traj.tf)


def _seeds():
    return st.one_of(st.none(), st.integers(-3, 2**40), st.floats(allow_nan=True),
                     st.text(max_size=3), st.booleans())


@pytest.mark.parametrize("name", PROBLEMS)
@pytest.mark.parametrize("solver", ["ConstrainedPSO", "Ipopt", "Hybrid"])
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_solvers_return_finite_results_or_raise_value_error(name, solver, data):
    problem = PROBLEMS[name]()
    pso = {"swarm_size": 4, "max_iterations": 3}
    ipopt = {"compiled": False, "max_iterations": 3}
    seed = data.draw(_seeds())
    start = data.draw(st.one_of(st.none(), arrays(problem, max_rows=5)))
    try:
        made = {"ConstrainedPSO": lambda: solvers.ConstrainedPSO(**pso),
                "Ipopt": lambda: solvers.Ipopt(**ipopt),
                "Hybrid": lambda: solvers.Hybrid(pso=pso, ipopt=ipopt)}[solver]()
        result = made.solve(problem, x0=start, seed=seed)
    except ValueError:
        event("ValueError")
        return
    event("solved")
    assert result.x.shape == (problem.n_var,)
    assert np.all(result.x >= problem.lower) and np.all(result.x <= problem.upper)
    _finite(result.x, result.f, result.violation)
    assert isinstance(result.success, bool) and result.nfev >= 1
    if hasattr(problem, "metrics"):
        assert result.success == problem.metrics(result.x, torques=False)["success"]
