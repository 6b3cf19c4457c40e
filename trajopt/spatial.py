"""Rotations and quaternions for CasADi symbols (and numbers, through CasADi's DM).

Quaternions are scalar first, (w, x, y, z), and represent the rotation that maps vectors of the
body frame to the reference frame.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def skew(v: ca.SX) -> ca.SX:
    """The matrix [v]× with [v]× u = v × u."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def axis_rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues' formula).

    For a coordinate axis the result has only the nine entries a hand-written rotation has.
    """
    axis = np.asarray(axis, dtype=float)
    c, s = ca.cos(angle), ca.sin(angle)
    for i in range(3):
        if axis[i] == 1.0 and np.count_nonzero(axis) == 1:
            j, k = (i + 1) % 3, (i + 2) % 3
            rot = ca.SX.zeros(3, 3) if isinstance(angle, ca.SX) else ca.MX.zeros(3, 3)
            rot[i, i] = 1
            rot[j, j] = c
            rot[k, k] = c
            rot[k, j] = s
            rot[j, k] = -s
            return rot
    k = ca.DM(axis)
    kx = skew(k)
    return ca.DM.eye(3) + s * kx + (1 - c) * (kx @ kx)


def quat_multiply(p: ca.SX, q: ca.SX) -> ca.SX:
    """Hamilton product p ⊗ q of scalar-first quaternions."""
    pw, pv = p[0], p[1:4]
    qw, qv = q[0], q[1:4]
    return ca.vertcat(pw * qw - ca.dot(pv, qv), pw * qv + qw * pv + ca.cross(pv, qv))


def quat_to_rotation(q: ca.SX) -> ca.SX:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def inverse_sym3(a: ca.SX) -> ca.SX:
    """Inverse of a symmetric 3×3 matrix by its adjugate (a short closed form for SX)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[1, 2]
    c01 = a[0, 2] * a[1, 2] - a[0, 1] * a[2, 2]
    c02 = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    c11 = a[0, 0] * a[2, 2] - a[0, 2] * a[0, 2]
    c12 = a[0, 1] * a[0, 2] - a[0, 0] * a[1, 2]
    c22 = a[0, 0] * a[1, 1] - a[0, 1] * a[0, 1]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    adj = ca.vertcat(ca.horzcat(c00, c01, c02), ca.horzcat(c01, c11, c12),
                     ca.horzcat(c02, c12, c22))
    return adj / det
