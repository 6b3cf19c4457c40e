"""Exact distances between segments and boxes, as CasADi expressions (capsule collision checks).

A capsule is a segment with a radius; the clearance of two capsules is the segment distance minus
both radii, of a capsule and a box the segment–box distance minus the radius.

Smoothness (what IPOPT sees): both distances are exact and continuous. They are differentiable
wherever the closest points are unique and the distance is positive; the closest points move
continuously, so the gradient only jumps where they do not — (near-)parallel segments, where the
closest pair slides along an overlap, and a segment touching the box. Inside the box the distance
is 0 (no penetration depth; 1e-150 m, with a zero gradient). Branches are CasADi ``if_else``,
whose unused side never leaks a NaN.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

PARALLEL_EPS = 1e-12  # relative: a e − b² ≤ eps·a·e counts as parallel
TINY = 1e-300  # floor under squared distances: a finite derivative at contact (1e-150 m)
BIG = 1e30  # an interval end that is never reached


def _clamp01(v: ca.SX) -> ca.SX:
    return ca.fmin(ca.fmax(v, 0.0), 1.0)


def _clamp(v: ca.SX, lo: ca.SX, hi: ca.SX) -> ca.SX:
    return ca.fmin(ca.fmax(v, lo), hi)


def segment_segment(p1: ca.SX, q1: ca.SX, p2: ca.SX, q2: ca.SX) -> ca.SX:
    """Distance between segments [p1, q1] and [p2, q2] (closest-point method).

    The unconstrained closest parameters are clamped to the segments and the other parameter is
    re-projected (Ericson, *Real-Time Collision Detection*, §5.1.9); the result is exact. The
    re-projection is done whether or not t was clamped: for an unclamped t the pair is already
    optimal, so s is the projection of t's point onto the first segment (to rounding), and no
    data-dependent branch is left. A segment of zero length (a link whose two joints coincide,
    as in the Panda's wrist) is its point: its parameter is 0.
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = ca.dot(d1, d1), ca.dot(d2, d2)
    b, c, f = ca.dot(d1, d2), ca.dot(d1, r), ca.dot(d2, r)
    denom = a * e - b * b
    s = ca.if_else(denom > PARALLEL_EPS * a * e, _clamp01((b * f - c * e) / denom), 0.0)
    t = ca.if_else(e > 0, (b * s + f) / ca.if_else(e > 0, e, 1.0), 0.0)
    t_in = _clamp01(t)
    s = ca.if_else(a > 0, _clamp01((b * t_in - c) / ca.if_else(a > 0, a, 1.0)), 0.0)
    gap = r + s * d1 - t_in * d2
    return ca.sqrt(ca.fmax(ca.dot(gap, gap), TINY))


def segment_box(p: ca.SX, q: ca.SX, half: np.ndarray) -> ca.SX:
    """Distance between segment [p, q] and the axis-aligned box |x_i| ≤ half_i (0 if they meet).

    Along the segment u(s) = p + s d, D(s) = Σ_i dist(u_i(s), [−h_i, h_i])² is convex and
    piecewise quadratic: axis i contributes nothing on the interval [a_i, b_i] of s where
    |u_i| ≤ h_i and d_i²(s − a_i)² or d_i²(s − b_i)² outside it, so its slope is
    D'(s)/2 = Σ w_i (s − clamp(s, a_i, b_i)) with w_i = d_i². Let A = max a_i (axis k) and
    B = min b_i (axis m). If A ≤ B the line runs through the box on [A, B], where D = 0. Else
    the slope is negative below B and positive above A, so its root s* lies in [B, A], where
    axis k is below its interval and axis m above its own: with the third axis left out the
    root is s₂ = (w_k A + w_m B)/(w_k + w_m), and on whichever side of the third interval s₂
    falls, that axis keeps its state between s₂ and s*, so s* = Σ w_i clamp(s₂, a_i, b_i)/Σ w_i
    (the clamps return A for k and B for m). By convexity the minimiser on [0, 1] is s*, or the
    point of [A, B], clamped to [0, 1]. Exact, with no iteration.
    """
    d = q - p
    half = np.asarray(half, dtype=float)
    a, b, w = [], [], []
    for i in range(3):
        moving = ca.fabs(d[i]) > 1e-12
        inv = 1.0 / ca.if_else(moving, d[i], 1.0)
        t1, t2 = (-half[i] - p[i]) * inv, (half[i] - p[i]) * inv
        a.append(ca.if_else(moving, ca.fmin(t1, t2), -BIG))  # a segment along the slab
        b.append(ca.if_else(moving, ca.fmax(t1, t2), BIG))  # never leaves it
        w.append(d[i] * d[i])
    first = ca.fmax(ca.fmax(a[0], a[1]), a[2])  # A: both are ends of moving axes
    last = ca.fmin(ca.fmin(b[0], b[1]), b[2])  # B
    w_first = sum(w[i] * (a[i] == first) for i in range(3))  # products, not branches; tied
    w_last = sum(w[i] * (b[i] == last) for i in range(3))  # axes share the same state
    s2 = (w_first * first + w_last * last) / (w_first + w_last)
    root = sum(w[i] * _clamp(s2, a[i], b[i]) for i in range(3)) / (w[0] + w[1] + w[2])
    s = _clamp01(ca.if_else(first > last, root, _clamp(0.5, first, last)))
    pt = p + s * d
    outside = ca.vertcat(*[ca.fmax(ca.fabs(pt[i]) - half[i], 0.0) for i in range(3)])
    return ca.sqrt(ca.fmax(ca.dot(outside, outside), TINY))


Link = tuple[int, int]  # (arm index, 1-based link number within the arm)


def capsule_pairs(n_arms: int, links: tuple[int, ...],
                  base: bool = True) -> list[tuple[Link, Link | None]]:
    """The checked pairs, in one fixed order: every link of each arm against every link of each
    later arm, then (with ``base``) every link of each arm against the base box (``None``)."""
    pairs: list[tuple[Link, Link | None]] = []
    for a in range(n_arms):
        for b in range(a + 1, n_arms):
            pairs += [((a, i), (b, j)) for i in links for j in links]
    if base:
        for a in range(n_arms):
            pairs += [((a, i), None) for i in links]
    return pairs
