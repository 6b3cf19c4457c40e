"""Bézier joint curves (model §3): derivatives, end conditions, convex-hull limits, t_f rule."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import bezier, large_motion, robot, theta0

from trajopt.bezier import BezierJoints, CurveNumbers, bernstein, derivative_basis


def test_decision_vector_sizes():
    assert bezier("dasr7").n_var == 42
    assert bezier("planar2", degree=6).n_var == 4
    assert bezier("dasr7", degree=5).n_var == 14
    assert bezier("dasr7", end="velocity").n_var == 56
    assert bezier("dasr7", end="free").n_var == 70
    assert bezier("dasr7", tf_mode="variable").n_var == 43


def test_bernstein_partition_of_unity():
    tau = np.linspace(0, 1, 33)
    for n in range(5, 10):
        np.testing.assert_allclose(bernstein(n, tau).sum(axis=0), 1.0, atol=1e-14)


@pytest.mark.parametrize("degree", [5, 7, 9])
def test_derivatives_match_finite_differences(degree, rng):
    bz = bezier("dasr7", degree)
    p = bz.control_points(rng.uniform(bz.lower_bounds, bz.upper_bounds))
    tf, h = 37.0, 1e-4
    tau = np.linspace(0.05, 0.95, 19)
    theta, vel, acc = bz.sample(p, tf, tau)
    plus, minus = (bz.sample(p, tf, tau + s * h / tf) for s in (1, -1))
    np.testing.assert_allclose(vel, (plus[0] - minus[0]) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(acc, (plus[1] - minus[1]) / (2 * h), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("end", ["rest", "velocity", "free"])
def test_boundary_conditions_are_exact(end, rng):
    bz = bezier("dasr7", end=end)
    x = rng.uniform(bz.lower_bounds, bz.upper_bounds)
    p = bz.control_points(x)
    tf = 20.0
    theta, vel, acc = bz.sample(p, tf, np.array([0.0, 1.0]))
    n = bz.degree
    for k in range(3):  # the structure is exact; the sampled values carry only round-off
        np.testing.assert_array_equal(p[:, k], theta0("dasr7"))
    np.testing.assert_allclose(theta[0], theta0("dasr7"), atol=1e-15)
    assert np.abs(vel[0]).max() < 1e-15 and np.abs(acc[0]).max() < 1e-15
    np.testing.assert_allclose(theta[1], x.reshape(14, -1)[:, -1], atol=1e-15)
    if end == "rest":
        np.testing.assert_array_equal(p[:, n - 2], p[:, n])
        np.testing.assert_array_equal(p[:, n - 1], p[:, n])
        assert np.abs(vel[1]).max() < 1e-15 and np.abs(acc[1]).max() < 1e-15
    else:
        np.testing.assert_allclose(vel[1], n * (p[:, n] - p[:, n - 1]) / tf, atol=1e-14)
        assert np.abs(vel[1]).max() > 1e-3
    if end == "velocity":
        assert np.abs(acc[1]).max() < 1e-14
    if end == "free":
        assert np.abs(acc[1]).max() > 1e-6


def test_decision_vector_round_trip(rng):
    for end in ("rest", "velocity", "free"):
        bz = bezier("dasr7", end=end, tf_mode="variable")
        x = rng.uniform(bz.lower_bounds, bz.upper_bounds)
        np.testing.assert_allclose(bz.decision_vector(bz.control_points(x), tf=x[-1]), x,
                                   atol=1e-12)


@pytest.mark.parametrize("end", ["rest", "velocity"])
def test_hull_conditions_imply_limits_on_dense_sampling(end, rng):
    r = robot("dasr7")
    bz = bezier("dasr7", end=end, tf_mode="fixed", tf=90.0)
    center = np.repeat(theta0("dasr7"), bz.n_free)  # the curve that stays at θ₀
    X = center + np.deg2rad(rng.normal(0.0, 15.0, size=(400, bz.n_var)))
    X = np.clip(X, bz.lower_bounds, bz.upper_bounds)
    G = bz.hull_conditions(X)
    feasible = X[np.all(G <= 0, axis=1)]
    assert len(feasible) >= 20, "the test needs feasible samples"
    tau = np.linspace(0.0, 1.0, 2001)
    for x in feasible:
        theta, vel, acc = bz.sample(bz.control_points(x), 90.0, tau)
        assert np.all(theta <= r.upper + 1e-12) and np.all(theta >= r.lower - 1e-12)
        assert np.all(np.abs(vel) <= r.vel_limit + 1e-12)
        assert np.all(np.abs(acc) <= r.acc_limit + 1e-12)
    # and the conditions are not vacuous: the infeasible ones include real violations
    assert np.any(G > 0)


def test_tf_rule_is_the_shortest_time_meeting_the_conditions(rng):
    r = robot("dasr7")
    rule = bezier("dasr7")
    fixed_at = {}
    for seed in range(5):
        p = large_motion("dasr7", np.random.default_rng(seed))
        tf = float(rule.tf_rule(p))
        for scale in (1.0, 0.999):
            fixed = fixed_at.setdefault(scale * tf, bezier("dasr7", tf_mode="fixed",
                                                            tf=scale * tf))
            g = fixed.hull_conditions(rule.decision_vector(p))
            if scale == 1.0:
                assert g.max() == pytest.approx(0.0, abs=1e-12)
            else:
                assert g.max() > 0
        _, vel, acc = rule.sample(p, tf, np.linspace(0, 1, 2001))
        assert np.all(np.abs(vel) <= r.vel_limit * (1 + 1e-12))
        assert np.all(np.abs(acc) <= r.acc_limit * (1 + 1e-12))


def test_tf_rule_floor_and_batch(rng):
    bz = bezier("dasr7")
    still = bz.control_points(bz.straight_line(theta0("dasr7") + 1e-6))
    assert bz.tf_rule(still) == 1.0
    X = rng.uniform(bz.lower_bounds, bz.upper_bounds, size=(7, bz.n_var))
    batch = bz.execution_time(X)
    assert batch.shape == (7,)
    np.testing.assert_allclose(batch, [bz.tf_rule(bz.control_points(x)) for x in X])


@pytest.mark.parametrize("end", ["rest", "velocity", "free"])
def test_symbolic_and_numeric_maps_agree(end, rng):
    bz = bezier("dasr7", end=end, tf_mode="variable")
    x = rng.uniform(bz.lower_bounds, bz.upper_bounds)
    sym = ca.SX.sym("x", bz.n_var)
    f = ca.Function("f", [sym], [bz.control_points(sym), bz.hull_conditions(sym)])
    p_sym, g_sym = (np.array(a) for a in f(x))
    np.testing.assert_allclose(p_sym, bz.control_points(x), atol=1e-14)
    np.testing.assert_allclose(g_sym.ravel(), bz.hull_conditions(x), atol=1e-12)


@pytest.mark.parametrize(("end", "tf_mode"), [("rest", "rule"), ("velocity", "fixed"),
                                              ("free", "variable")])
def test_symbolic_task_numbers_give_the_family_of_those_numbers(end, tf_mode, rng):
    """Expressions with θ₀, t_f and t_min as symbols, given another task's numbers, are that
    task's family: control points, execution time, hull rows and sample offsets."""
    r = robot("dasr7")
    start = np.clip(theta0("dasr7") + rng.uniform(-0.3, 0.3, r.n_joints), r.lower, r.upper)
    times = {"tf": 40.0} if tf_mode == "fixed" else {}
    built = BezierJoints(theta0("dasr7"), r.lower, r.upper, r.vel_limit, r.acc_limit, end=end,
                         tf_mode=tf_mode, t_min=2.0, **times)
    other = BezierJoints(start, r.lower, r.upper, r.vel_limit, r.acc_limit, end=end,
                         tf_mode=tf_mode, t_min=3.0, **({"tf": 55.0} if times else {}))
    sym = CurveNumbers(ca.MX.sym("theta0", r.n_joints), ca.MX.sym("tf"), ca.MX.sym("t_min"))
    x = ca.MX.sym("x", built.n_var)
    f = ca.Function("f", [x, sym.theta0, sym.tf, sym.t_min],
                    [built.control_points(x, sym), built.execution_time(x, sym),
                     built.hull_conditions(x, numbers=sym)])
    tau = [(np.linspace(0.0, 1.0, 9), 0), (np.linspace(0.0, 1.0, 5), 1)]
    np.testing.assert_array_equal(built.sample_offsets(*tau, theta0=start),
                                  other.sample_offsets(*tau))
    for point in rng.uniform(other.lower_bounds, other.upper_bounds, (5, other.n_var)):
        p, tf, g = (np.array(v) for v in f(point, start, 55.0, 3.0))
        np.testing.assert_allclose(p, other.control_points(point), rtol=0, atol=1e-15)
        np.testing.assert_allclose(tf.item(), other.execution_time(point[None])[0], rtol=1e-15)
        np.testing.assert_allclose(g.ravel(), other.hull_conditions(point[None])[0],
                                   rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("end", ["rest", "velocity", "free"])
def test_sample_kernel_is_the_curve_and_its_derivatives(end, rng):
    bz = bezier("dasr7", end=end, tf_mode="variable")
    x = rng.uniform(bz.lower_bounds, bz.upper_bounds)
    tau = np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, 9)])
    samples = [(tau, 0), (tau[::-1], 1), (tau, 2)]
    outputs = bz.sample_kernel(*samples)(x, bz.sample_offsets(*samples))
    p = bz.control_points(x)
    for out, (times, order) in zip(outputs, [(tau, 0), (tau[::-1], 1), (tau, 2)], strict=True):
        expected = p @ derivative_basis(bz.degree, times, order)
        np.testing.assert_allclose(np.array(out), expected, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("end", ["rest", "free"])
def test_sample_kernel_gives_the_bits_of_its_scalar_expansion(end, rng):
    """The kernel is one sparse product (MX); expanded to scalar expressions (SX, as the kernel
    was written before) it gives the same numbers bit for bit."""
    bz = bezier("dasr7", end=end, tf_mode="variable")
    samples = [(np.linspace(0.0, 1.0, 13), 0), (np.linspace(0.0, 1.0, 7), 1)]
    kernel, offsets = bz.sample_kernel(*samples), bz.sample_offsets(*samples)
    assert kernel.is_a("MXFunction")
    scalar = kernel.expand()
    for x in rng.uniform(bz.lower_bounds, bz.upper_bounds, (20, bz.n_var)):
        for a, b in zip(kernel(x, offsets), scalar(x, offsets), strict=True):
            assert np.array_equal(np.array(a), np.array(b))


@pytest.mark.parametrize("end", ["rest", "velocity", "free"])
def test_sample_loops_give_the_bits_of_the_sparse_product(end, rng, tmp_path, monkeypatch):
    """The lane evaluator's samples are C loops over the joints: compiled, the same numbers as
    the sparse product, bit for bit (signs of zero too), at times that include τ = 0 and 1
    (where terms drop out)."""
    from trajopt import codegen
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("TRAJOPT_CACHE", str(tmp_path))
    bz = bezier("dasr7", end=end, tf_mode="variable")
    times = np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, 9), [1.0]])
    samples = [(times, 0), (times, 1), (np.linspace(0.0, 1.0, 21)[1:], 0)]
    sparse, offsets = bz.sample_kernel(*samples), bz.sample_offsets(*samples)
    loops = bz.sample_loops(*samples)
    assert loops.name() == "bezier_samples_loops"
    built = codegen.compile_function(loops)
    assert built.is_a("External")
    for x in rng.uniform(bz.lower_bounds, bz.upper_bounds, (20, bz.n_var)):
        for a, b in zip(built(x, offsets), sparse(x, offsets), strict=True):
            assert np.array_equal(np.array(a).view(np.uint64), np.array(b).view(np.uint64))


def test_bad_bezier_inputs():
    r = robot("dasr7")
    args = (theta0("dasr7"), r.lower, r.upper, r.vel_limit, r.acc_limit)
    cases = [
        (dict(degree=4), "degree"),
        (dict(degree=6.5), "degree"),
        (dict(end="stop"), "end mode"),
        (dict(tf_mode="auto"), "tf_mode"),
        (dict(tf_mode="fixed", tf=0.0), "tf"),
        (dict(tf_mode="fixed", tf=float("nan")), "tf"),
        (dict(t_min=-1.0), "t_min"),
        (dict(tf_bounds=(5.0, 1.0)), "tf_bounds"),
    ]
    for options, field in cases:
        with pytest.raises(ValueError, match=field):
            BezierJoints(*args, **options)
    with pytest.raises(ValueError, match="theta0 must be finite"):
        BezierJoints(np.full(14, np.nan), *args[1:])
    with pytest.raises(ValueError, match="vel_limit must be positive"):
        BezierJoints(args[0], r.lower, r.upper, -r.vel_limit, r.acc_limit)
    with pytest.raises(ValueError, match="lower must have 14 entries"):
        BezierJoints(args[0], r.lower[:3], r.upper, r.vel_limit, r.acc_limit)
    with pytest.raises(ValueError, match="outside the joint range"):
        BezierJoints(args[0] + 10.0, *args[1:])
