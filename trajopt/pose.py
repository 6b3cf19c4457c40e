"""A pose of an end effector in Σ_I: a task's goal, or what forward kinematics gives."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose:
    """A goal pose of one end effector in Σ_I.

    Attributes:
        position: m, shape (3,).
        rotation: end-effector frame → Σ_I, a 3×3 rotation matrix.
    """

    position: np.ndarray
    rotation: np.ndarray

    def checked(self, field: str) -> Pose:
        """A float copy, or ValueError naming ``field``: finite, shapes (3,) and (3, 3), and a
        rotation (orthonormal to 1e-6, determinant +1)."""
        try:
            pos = np.array(self.position, dtype=float)
            rot = np.array(self.rotation, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{field} must hold numbers, got {self!r}") from None
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"{field}.position must be 3 finite numbers (m), got "
                             f"{self.position!r}")
        if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
            raise ValueError(f"{field}.rotation must be a finite 3x3 matrix, got "
                             f"{self.rotation!r}")
        if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6 or np.linalg.det(rot) < 0:
            raise ValueError(f"{field}.rotation is not a rotation (RᵀR = I, det R = +1 to "
                             f"1e-6), got {rot.tolist()!r}")
        return Pose(pos, rot)
