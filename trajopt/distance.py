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


def segment_segment(p1: ca.SX, q1: ca.SX, p2: ca.SX, q2: ca.SX) -> ca.SX:
    """Distance between segments [p1, q1] and [p2, q2] of positive length (closest-point method).

    The unconstrained closest parameters are clamped to the segments and the other parameter is
    re-projected (Ericson, *Real-Time Collision Detection*, §5.1.9); the result is exact.
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = ca.dot(d1, d1), ca.dot(d2, d2)
    b, c, f = ca.dot(d1, d2), ca.dot(d1, r), ca.dot(d2, r)
    denom = a * e - b * b
    s = ca.if_else(denom > PARALLEL_EPS * a * e, _clamp01((b * f - c * e) / denom), 0.0)
    t = (b * s + f) / e
    s = ca.if_else(t < 0, _clamp01(-c / a), ca.if_else(t > 1, _clamp01((b - c) / a), s))
    t = _clamp01(t)
    gap = (p1 + s * d1) - (p2 + t * d2)
    return ca.sqrt(ca.fmax(ca.dot(gap, gap), TINY))


def segment_box(p: ca.SX, q: ca.SX, half: np.ndarray) -> ca.SX:
    """Distance between segment [p, q] and the axis-aligned box |x_i| ≤ half_i (0 if they meet).

    Along the segment u(s) = p + s d, D(s) = Σ_i dist(u_i(s), [−h_i, h_i])² is convex and
    piecewise quadratic: axis i contributes nothing on the interval [a_i, b_i] of s where
    |u_i| ≤ h_i and d_i²(s − a_i)² or d_i²(s − b_i)² outside it. Its slope
    D'(s)/2 = Σ d_i² (min(s − a_i, 0) + max(s − b_i, 0)) is monotone and linear between the
    breakpoints a_i, b_i: evaluating it at the breakpoints (where axis i itself adds nothing)
    brackets the root between two neighbours, or between one and −1 or 2 with no breakpoint in
    between, where it is found in closed form; by convexity the minimiser on [0, 1] is that root
    clamped to [0, 1]. Exact, with no iteration.
    """
    d = q - p
    half = np.asarray(half, dtype=float)
    moving = [ca.fabs(d[i]) > 1e-12 for i in range(3)]
    inv = [1.0 / ca.if_else(moving[i], d[i], 1.0) for i in range(3)]
    a, b, w = [], [], []
    for i in range(3):
        t1, t2 = (-half[i] - p[i]) * inv[i], (half[i] - p[i]) * inv[i]
        a.append(ca.if_else(moving[i], ca.fmin(t1, t2), -BIG))  # a segment along the slab
        b.append(ca.if_else(moving[i], ca.fmax(t1, t2), BIG))  # never leaves it
        w.append(d[i] * d[i])

    def slope(s: ca.SX, axes: tuple[int, ...] = (0, 1, 2)) -> ca.SX:
        return sum(w[i] * (ca.fmin(s - a[i], 0.0) + ca.fmax(s - b[i], 0.0)) for i in axes)

    lo, hi = ca.SX(-1.0), ca.SX(2.0)  # largest candidate with slope ≤ 0, smallest with ≥ 0
    for i in range(3):
        others = tuple(j for j in range(3) if j != i)
        for cand in (a[i], b[i]):
            g = slope(cand, others)  # axis i adds nothing at its own breakpoints
            lo = ca.fmax(lo, cand - 4 * BIG * (g > 0))  # a candidate 4·BIG below never wins
            hi = ca.fmin(hi, cand + 4 * BIG * (g < 0))
    g_lo, g_hi = slope(lo), slope(hi)
    s = _clamp01(ca.if_else(g_hi > g_lo, lo - g_lo * (hi - lo) / (g_hi - g_lo), lo))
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
