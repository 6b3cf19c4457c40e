"""Clearances (m) of the arms' capsules from a tumbling target's boxes (model §4), at every
rollout sample.

A capsule's end points are in Σ_b (:class:`~problems.transcription.CapsuleClearances`); the
base pose at a sample follows from the rollout's attitude and the fixed system CoM r_g:
r_b = r_g − R_b c(θ). The target's pose at clock time t is the closed form of
:mod:`problems.target`. Each segment is taken into each box's frame, where the exact
segment–box distance of :func:`~trajopt.distance.segment_box` applies; the row is that distance
minus the capsule radius. The rows near the grasp — the last ``corridor_links`` links of each
arm in the last ``corridor`` share of the motion — are left out: the approach corridor.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from problems.target import MOTION_SIZE, Target, motion_numbers, pose_of
from trajopt.distance import segment_box
from trajopt.kinematics import FreeFloatingModel
from trajopt.spatial import quat_to_rotation


class TargetClearances:
    """The kernel of the target clearances at one sample, and which rows the task keeps.

    Args:
        model: the kinematic model (for c(θ)).
        capsules: the checked capsules (their end points and radius).
        target: the target (its checked boxes; the corridor).
        arm_names: the arms' names, for the row names.

    Attributes:
        kernel: (θ, q_b, r_g, t, motion numbers) → clearances (n_capsules · n_boxes), m.
        names: the rows of :attr:`kernel`: ``"a7-panel"`` (arm, link, box).
    """

    def __init__(self, model: FreeFloatingModel, capsules, target: Target,
                 arm_names: list[str]) -> None:
        self.target = target
        boxes = target.obstacles
        theta = ca.SX.sym("theta", model.n)
        quat, r_g, t = ca.SX.sym("q", 4), ca.SX.sym("r_g", 3), ca.SX.sym("t")
        motion = ca.SX.sym("motion", MOTION_SIZE)
        rot_b = quat_to_rotation(quat)
        r_b = r_g - rot_b @ model.system_com(theta)
        rot_t, pos_t = pose_of(motion_numbers(motion), t)
        points = capsules.points(theta)
        local = [rot_t.T @ (r_b + rot_b @ points[:, i] - pos_t) for i in range(capsules.n_points)]
        out, self.names, self.capsules = [], [], []
        for a, name in enumerate(arm_names):
            for k in capsules.links:
                ends = [local[capsules.index[a, k - 1]], local[capsules.index[a, k]]]
                self.capsules.append((a, k))
                for box in boxes:
                    axes, centre = ca.DM(np.array(box.rotation)), ca.DM(box.center)
                    p, q = (axes.T @ (e - centre) for e in ends)
                    out.append(segment_box(p, q, np.array(box.half)) - capsules.radius)
                    self.names.append(f"{name}{k}-{box.name}")
        self.kernel = ca.Function("target_clearance", [theta, quat, r_g, t, motion],
                                  [ca.cse(ca.vertcat(*out))])
        self.n_boxes, self.links = len(boxes), capsules.links

    def kept(self, tau: np.ndarray) -> np.ndarray:
        """Flat indices (column-major, as ``ca.vec`` of rows × samples) of the rows kept at the
        samples τ: all but the corridor's."""
        freed = self.target.corridor_links
        last = sorted(self.links)[-freed:] if freed else []
        keep = []
        rows = len(self.names)
        for j, s in enumerate(tau):
            for c, (_, k) in enumerate(self.capsules):
                if s > 1 - self.target.corridor and k in last:
                    continue
                keep.extend(j * rows + c * self.n_boxes + b for b in range(self.n_boxes))
        return np.array(keep, dtype=int)
