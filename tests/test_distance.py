"""Exact segment distances against brute-force sampling, coal, and finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from trajopt.distance import capsule_pairs, segment_box, segment_segment

P1, Q1, P2, Q2 = (ca.SX.sym(n, 3) for n in ("p1", "q1", "p2", "q2"))
HALF = np.array([0.5, 0.4, 0.3])
SEG_SEG = ca.Function("seg_seg", [P1, Q1, P2, Q2], [segment_segment(P1, Q1, P2, Q2)])
SEG_BOX = ca.Function("seg_box", [P1, Q1], [segment_box(P1, Q1, HALF)])


def point_segment(x: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distances of points x (..., 3) to segment [p, q], by projection."""
    d = q - p
    t = np.clip((x - p) @ d / (d @ d), 0, 1)[..., None]
    return np.linalg.norm(x - p - t * d, axis=-1)


def point_box(x: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.maximum(np.abs(x) - HALF, 0.0), axis=-1)


def brute_min(f) -> float:
    """Minimum of a convex function of s ∈ [0, 1]: dense sampling, then a bounded polish."""
    s = np.linspace(0.0, 1.0, 4001)
    values = f(s[:, None])
    k = int(np.argmin(values))
    polish = minimize_scalar(lambda v: float(f(np.array([[v]]))[0]),
                             bounds=(s[max(k - 1, 0)], s[min(k + 1, 4000)]),
                             method="bounded", options={"xatol": 1e-12})
    return min(values.min(), polish.fun)


def test_segment_segment_against_brute_force(rng):
    for i in range(150):
        p1, q1, p2, q2 = rng.normal(size=(4, 3))
        if i % 5 == 0:  # parallel and anti-parallel segments
            q2 = p2 + (q1 - p1) * rng.choice([-0.7, 1.3])
        if i % 7 == 0:  # crossing segments: distance 0
            p2, q2 = (p1 + q1) / 2 - rng.normal(size=3), (p1 + q1) / 2
        exact = float(SEG_SEG(p1, q1, p2, q2))
        expected = brute_min(lambda s, a=p1, b=q1, c=p2, d=q2: point_segment(a + s * (b - a),
                                                                            c, d))
        assert exact == pytest.approx(expected, abs=1e-6)


def test_a_segment_of_zero_length_is_its_point(rng):
    """Coinciding link ends (numbers, not a structural zero): the point's distance to the other
    segment, with a finite gradient."""
    grad = ca.Function("grad", [P1, Q1, P2, Q2],
                       [ca.gradient(segment_segment(P1, Q1, P2, Q2), ca.vertcat(P1, Q1, P2))])
    for _ in range(20):
        point, p, q = rng.normal(size=(3, 3))
        for args, other in (((point, point, p, q), (p, q)), ((p, q, point, point), (p, q))):
            assert float(SEG_SEG(*args)) == pytest.approx(point_segment(point, *other),
                                                          rel=1e-12, abs=1e-12)
            assert np.all(np.isfinite(np.array(grad(*args))))


def test_segment_box_against_brute_force(rng):
    for i in range(300):
        p, q = rng.normal(size=(2, 3)) * (0.9 if i % 2 else 3.0)  # near and far, all sides
        if i % 6 == 0:
            q[i % 3] = p[i % 3]  # parallel to a face
        if i % 10 == 0:
            q[(i + 1) % 3] = p[(i + 1) % 3]  # parallel to an edge
        exact = float(SEG_BOX(p, q))
        expected = brute_min(lambda s, a=p, b=q: point_box(a + s * (b - a)))
        assert exact == pytest.approx(expected, abs=1e-6)
    assert float(SEG_BOX([-2, 0, 0], [2, 0, 0])) < 1e-100  # through the box


def test_capsule_clearances_match_coal(rng):
    import coal

    for _ in range(100):
        p1, q1, p2, q2 = rng.normal(size=(4, 3)) * 1.5
        shapes = []
        for p, q in ((p1, q1), (p2, q2)):
            length = np.linalg.norm(q - p)
            z = (q - p) / length
            x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
            x /= np.linalg.norm(x)
            pose = coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (p + q) / 2)
            shapes.append((coal.Capsule(0.07, length), pose))
        result = coal.DistanceResult()
        coal.distance(shapes[0][0], shapes[0][1], shapes[1][0], shapes[1][1],
                      coal.DistanceRequest(), result)
        if result.min_distance > 1e-6:
            assert float(SEG_SEG(p1, q1, p2, q2)) - 0.14 == pytest.approx(result.min_distance,
                                                                           abs=1e-9)


@pytest.mark.parametrize("kind", ["segments", "box"])
def test_gradients_match_finite_differences(kind, rng):
    fn = SEG_SEG if kind == "segments" else SEG_BOX
    args = [ca.SX.sym(f"a{i}", 3) for i in range(fn.n_in())]
    flat = ca.vertcat(*args)
    value = fn(*args)
    grad = ca.Function("grad", [flat], [value, ca.gradient(value, flat)])
    checked = 0
    while checked < 30:
        x = rng.normal(size=3 * fn.n_in()) * (1.5 if kind == "segments" else 0.9)
        d, g = (np.array(v).ravel() for v in grad(x))
        if d[0] < 1e-3:
            continue
        h = 1e-6
        fd = [(float(grad(x + h * e)[0]) - float(grad(x - h * e)[0])) / (2 * h)
              for e in np.eye(x.size)]
        np.testing.assert_allclose(g, fd, atol=1e-5)
        checked += 1


def test_capsule_pair_order():
    pairs = capsule_pairs(2, (3, 4))
    assert pairs == [((0, 3), (1, 3)), ((0, 3), (1, 4)), ((0, 4), (1, 3)), ((0, 4), (1, 4)),
                     ((0, 3), None), ((0, 4), None), ((1, 3), None), ((1, 4), None)]
