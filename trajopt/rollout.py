"""Rollout: Bézier control points → the free-floating motion, as CasADi Functions.

By time scaling (SPEC §3) the base motion depends on the joint path only, so the rollout runs in
normalised time τ ∈ [0, 1] with N fixed RK4 steps of q̇_b = ½ q_b ⊗ (0, ω_b(θ, dθ/dτ)); t_f only
rescales rates. The graph is built from small SX kernels repeated with ``map``/``mapaccum`` (never
one inlined expression, which compilers cannot digest):

* ``base_omega`` at the 2N+1 RK4 stage times (ω_b does not depend on q_b, so stages are known);
* one RK4 step, renormalising the quaternion, accumulated over N steps;
* the poses (base position from the fixed system CoM, end effectors in Σ_I) at the N+1 nodes.

Outputs of :attr:`Rollout.function` (K = N+1 columns, node τ_k = k/N): ``theta`` (n × K, rad),
``dtheta`` (dθ/dτ, rad), ``quat`` (4 × K, w x y z), ``omega`` (3 × K, ω_b per unit τ in Σ_b),
``base_pos`` (3 × K, m, Σ_I), ``ee_pos`` (3·arms × K, m, Σ_I), ``ee_rot`` (9·arms × K, row-major
rotation matrices, Σ_I).
"""

from __future__ import annotations

import os

import casadi as ca
import numpy as np

from trajopt.batch import BatchedFunction
from trajopt.bezier import bernstein, derivative_basis
from trajopt.codegen import compile_function
from trajopt.kinematics import FreeFloatingModel
from trajopt.spatial import quat_rate, quat_to_rotation
from trajopt.trajectory import Trajectory

OUTPUTS = ("theta", "dtheta", "quat", "omega", "base_pos", "ee_pos", "ee_rot")


def rk4_step(steps: int) -> ca.Function:
    """One RK4 step of q̇ = ½ q ⊗ (0, ω) over h = 1/steps, with ω given at the three stage times."""
    q = ca.SX.sym("q", 4)
    w0, wm, w1 = (ca.SX.sym(n, 3) for n in ("w0", "wm", "w1"))
    h = 1.0 / steps
    k1 = quat_rate(q, w0)
    k2 = quat_rate(q + 0.5 * h * k1, wm)
    k3 = quat_rate(q + 0.5 * h * k2, wm)
    k4 = quat_rate(q + h * k3, w1)
    q_next = q + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4_step", [q, w0, wm, w1], [q_next / ca.norm_2(q_next)])


def pose_kernel(model: FreeFloatingModel) -> ca.Function:
    """(θ, q_b, r_g) → base position and end-effector poses in Σ_I at one instant."""
    theta = ca.SX.sym("theta", model.n)
    q = ca.SX.sym("q", 4)
    r_g = ca.SX.sym("r_g", 3)
    e = model.expressions(theta, ca.SX.sym("rate", model.n))  # rates unused here
    if model.base == "fixed":
        rot_b, r_b = ca.SX.eye(3), ca.SX.zeros(3)
    else:
        rot_b = quat_to_rotation(q)
        r_b = r_g - rot_b @ e["c"]
    ee_pos = ca.vertcat(*[r_b + rot_b @ p for p in e["ee_pos"]])
    ee_rot = ca.vertcat(*[ca.reshape((rot_b @ r).T, 9, 1) for r in e["ee_rot"]])
    return ca.Function("pose_kernel", [theta, q, r_g], [r_b, ee_pos, ee_rot])


class Rollout:
    """The rollout of one model for Bézier curves of one degree with N RK4 steps.

    Args:
        model: the free-floating (or fixed-base) kinematic model.
        degree: Bézier degree n.
        steps: number N ≥ 1 of RK4 steps over τ ∈ [0, 1] (default 50: the attitude error is
            ≈ 5e-8 rad on large DASR-7 motions, 3e-9 rad at N = 100).
        threads: threads for batched evaluation (default: the number of CPUs).
    """

    def __init__(self, model: FreeFloatingModel, degree: int, steps: int = 50,
                 threads: int | None = None) -> None:
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
            raise ValueError(f"steps (N) must be an integer >= 1, got {steps!r}")
        self.model, self.degree, self.steps = model, int(degree), int(steps)
        self.threads = threads or os.cpu_count() or 1
        self.tau = np.linspace(0.0, 1.0, steps + 1)
        self.poses = pose_kernel(model)
        self.function = self._build()
        self._compiled: ca.Function | None = None
        self._batched: dict[bool, BatchedFunction] = {}

    def attitude(self, p: ca.MX) -> dict[str, ca.MX]:
        """MX expressions for control points ``p``: at the N+1 nodes ``theta``, ``dtheta``,
        ``omega`` and ``quat``, plus ``r_g`` (the fixed system CoM in Σ_I)."""
        n, steps = self.degree, self.steps
        stages = np.linspace(0.0, 1.0, 2 * steps + 1)
        theta = ca.mtimes(p, ca.DM(bernstein(n, stages)))
        dtheta = ca.mtimes(p, ca.DM(derivative_basis(n, stages, 1)))
        omega = self.model.base_omega.map(2 * steps + 1)(theta, dtheta)
        q0 = ca.DM([1.0, 0.0, 0.0, 0.0])
        quats = rk4_step(steps).mapaccum("rk4", steps)(
            q0, omega[:, 0:2 * steps:2], omega[:, 1:2 * steps:2], omega[:, 2::2])
        nodes = slice(0, 2 * steps + 1, 2)
        return {"theta": theta[:, nodes], "dtheta": dtheta[:, nodes], "omega": omega[:, nodes],
                "quat": ca.horzcat(q0, quats), "r_g": self.model.system_com(p[:, 0])}

    def _build(self) -> ca.Function:
        p = ca.MX.sym("P", self.model.n, self.degree + 1)
        a = self.attitude(p)
        k = self.steps + 1
        base_pos, ee_pos, ee_rot = self.poses.map(k)(a["theta"], a["quat"],
                                                     ca.repmat(a["r_g"], 1, k))
        name = f"rollout_{self.model.robot.name}_{self.model.base}_n{self.degree}_N{self.steps}"
        return ca.Function(name, [p], [a["theta"], a["dtheta"], a["quat"], a["omega"],
                                       base_pos, ee_pos, ee_rot], ["P"], list(OUTPUTS))

    @property
    def compiled(self) -> ca.Function:
        """:attr:`function` compiled to C (cached on disk; the VM if there is no compiler)."""
        if self._compiled is None:
            self._compiled = compile_function(self.function)
        return self._compiled

    def evaluate(self, control_points: np.ndarray, compiled: bool = True) -> dict[str, np.ndarray]:
        """Roll out a batch of control points (m, n_joints, n+1) in one threaded call.

        Returns every output of :attr:`function` as an array of shape (m, K, rows).
        ``compiled=False`` runs CasADi's virtual machine instead of the generated code.
        """
        if compiled not in self._batched:
            fn = self.compiled if compiled else self.function
            self._batched[compiled] = BatchedFunction(fn, self.threads)
        p = np.asarray(control_points, dtype=float)
        m, k = p.shape[0], self.steps + 1
        out = self._batched[compiled](p.transpose(0, 2, 1).reshape(m, -1))
        return {name: r.reshape(m, k, -1) for name, r in zip(OUTPUTS, out, strict=True)}

    def trajectory(self, control_points: np.ndarray, tf: float) -> Trajectory:
        """The :class:`Trajectory` of one curve executed in ``tf`` seconds, at the N+1 nodes."""
        p = np.asarray(control_points, dtype=float)
        out = {k: v[0] for k, v in self.evaluate(p[None]).items()}
        n_arms = self.model.n_arms
        k = self.steps + 1
        return Trajectory(
            t=self.tau * tf,
            theta=out["theta"],
            theta_dot=out["dtheta"] / tf,
            theta_ddot=(p @ derivative_basis(self.degree, self.tau, 2)).T / tf**2,
            base_quat=out["quat"],
            base_pos=out["base_pos"],
            base_omega=out["omega"] / tf,
            ee_pos=out["ee_pos"].reshape(k, n_arms, 3),
            ee_rot=out["ee_rot"].reshape(k, n_arms, 3, 3),
            control_points=p.copy(),
            tf=float(tf),
        )
