"""Rollout: Bézier control points → the free-floating motion, as CasADi Functions.

By time scaling (model §3) the base motion depends on the joint path only, so the rollout runs in
normalised time τ ∈ [0, 1]; t_f only rescales rates. ω_b(θ, dθ/dτ) does not depend on the base
attitude, so q̇_b = ½ q_b ⊗ (0, ω_b(τ)) is a linear ODE with a known coefficient: each of the N
equal steps is one 6th-order Magnus step (Blanes, Casas, Oteo, Ros, "The Magnus expansion and
some of its applications", Phys. Rep. 470, 2009) from ω_b at the step's three
Gauss–Legendre nodes, applied by the quaternion exponential (unit norm to rounding). At the
Gauss nodes themselves q_b comes from the same ω values (the two-term Magnus expansion of their
quadratic interpolant from the step's start: ≈ 2e-6 rad off on large DASR-7 motions at N = 20),
which gives Φ_int = ∫₀¹ δφ² dτ by 3-node Gauss quadrature per step: the node errors nearly cancel
in the weighted sum (≈ 3e-8 relative against a converged reference).

The graph is built from small SX kernels repeated with ``map``/``mapaccum`` (never one inlined
expression, which compilers cannot digest): ``base_omega`` at the 3N Gauss nodes, one Magnus
step accumulated over N steps, the poses at the samples.

Samples (K = 4N + 1, :attr:`Rollout.tau`): each step's start and its three Gauss nodes, then
τ = 1. Outputs of :attr:`Rollout.function`, one column per sample: ``theta`` (n × K, rad),
``dtheta`` (dθ/dτ, rad), ``quat`` (4 × K, w x y z), ``omega`` (3 × K, ω_b per unit τ in Σ_b),
``base_pos`` (3 × K, m, Σ_I), ``ee_pos`` (3·arms × K, m, Σ_I), ``ee_rot`` (9·arms × K, row-major
rotation matrices, Σ_I).
"""

from __future__ import annotations

import math
import os

import casadi as ca
import numpy as np
from numpy.polynomial import polynomial as poly

from trajopt.batch import BatchedFunction
from trajopt.bezier import bernstein, derivative_basis
from trajopt.codegen import compile_function
from trajopt.files import identifier
from trajopt.kinematics import FreeFloatingModel
from trajopt.lanes import Mapper, plain_map
from trajopt.spatial import quat_multiply, quat_to_rotation
from trajopt.trajectory import Trajectory

OUTPUTS = ("theta", "dtheta", "quat", "omega", "base_pos", "ee_pos", "ee_rot")
GAUSS_NODES = np.array([0.5 - math.sqrt(15) / 10, 0.5, 0.5 + math.sqrt(15) / 10])  # in a step
GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 18.0
SMALL_ANGLE = 1e-8  # (|φ|/2)² below which exp uses its series (error < 1e-27)


def bracket(a: ca.SX, b: ca.SX) -> ca.SX:
    """Lie bracket of body angular velocities in the Magnus formulas: b × a.

    Ṙ = R [ω]× means Ṙᵀ = −[ω]× Rᵀ, the left form Y' = A Y with A = −[ω]×, and
    [−[a]×, −[b]×] = [a × b]× = −[b × a]×.
    """
    return ca.cross(b, a)


def magnus_rotation(w: ca.SX, h: float) -> ca.SX:
    """6th-order Magnus rotation vector φ (rad, Σ_b) of one step of length h, from ω at the
    step's Gauss nodes (columns of ``w``): R(t + h) = R(t) exp([φ]×)."""
    a1 = h * w[:, 1]
    a2 = math.sqrt(15) * h / 3 * (w[:, 2] - w[:, 0])
    a3 = 10 * h / 3 * (w[:, 2] - 2 * w[:, 1] + w[:, 0])
    c1 = bracket(a1, a2)
    c2 = -bracket(a1, 2 * a3 + c1) * (1 / 60)  # products by constants: no divisions
    return a1 + a3 * (1 / 12) + bracket(-20 * a1 - a3 + c1, a2 + c2) * (1 / 240)


def interpolant_coefficients(sigma: float) -> tuple[np.ndarray, dict[tuple[int, int], float]]:
    """Weights of the two-term Magnus expansion over [0, σ] (in step lengths) of the quadratic
    interpolant of ω through the Gauss nodes: φ = h Σ_a μ_a ω_a + h² Σ_{a<b} κ_ab {ω_a, ω_b}."""
    basis = []
    for a, c in enumerate(GAUSS_NODES):
        p = np.array([1.0])
        for b, d in enumerate(GAUSS_NODES):
            if b != a:
                p = poly.polymul(p, np.array([-d, 1.0]) / (c - d))
        basis.append(p)
    prim = [poly.polyint(p) for p in basis]
    mu = np.array([poly.polyval(sigma, p) for p in prim])
    kappa = {}
    for a in range(3):
        for b in range(a + 1, 3):
            inner = poly.polysub(poly.polymul(basis[a], prim[b]), poly.polymul(basis[b], prim[a]))
            kappa[a, b] = 0.5 * poly.polyval(sigma, poly.polyint(inner))
    return mu, kappa


def quat_exp(phi: ca.SX) -> ca.SX:
    """The unit quaternion of the rotation vector φ (rad): (cos(|φ|/2), sin(|φ|/2) φ/|φ|)."""
    half_sq = ca.dot(phi, phi) * 0.25
    half = ca.sqrt(ca.fmax(half_sq, SMALL_ANGLE))
    small = half_sq < SMALL_ANGLE
    cos = ca.if_else(small, 1 - half_sq * 0.5 + half_sq**2 * (1 / 24), ca.cos(half))
    sinc = ca.if_else(small, 1 - half_sq * (1 / 6) + half_sq**2 * (1 / 120),
                      ca.sin(half) / half)
    return ca.vertcat(cos, 0.5 * sinc * phi)


def magnus_step(steps: int) -> ca.Function:
    """One step over h = 1/steps: (q_b at its start, ω at its Gauss nodes (3 × 3)) → q_b at
    its end, q_b at its Gauss nodes (4 × 3)."""
    q = ca.SX.sym("q", 4)
    w = ca.SX.sym("w", 3, 3)
    h = 1.0 / steps
    pairs = {(a, b): bracket(w[:, a], w[:, b]) for a in range(3) for b in range(a + 1, 3)}
    nodes = []
    for sigma in GAUSS_NODES:
        mu, kappa = interpolant_coefficients(sigma)
        phi = h * (w @ mu) + h**2 * sum(k * pairs[ab] for ab, k in kappa.items())
        nodes.append(quat_multiply(q, quat_exp(phi)))
    end = quat_multiply(q, quat_exp(magnus_rotation(w, h)))
    return ca.Function("magnus_step", [q, w], [end, ca.horzcat(*nodes)])


def sample_grid(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The K = 4N + 1 samples τ (each step's start and Gauss nodes, then 1) and their Gauss
    quadrature weights on [0, 1] (0 at the step starts and at τ = 1)."""
    start = np.arange(steps) / steps
    local = np.concatenate([[0.0], GAUSS_NODES])
    tau = np.append((start[:, None] + local / steps).ravel(), 1.0)
    weights = np.append(np.tile(np.concatenate([[0.0], GAUSS_WEIGHTS / steps]), steps), 0.0)
    return tau, weights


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
    """The rollout of one model for Bézier curves of one degree with N Magnus steps.

    Args:
        model: the free-floating (or fixed-base) kinematic model.
        degree: Bézier degree n.
        steps: number N ≥ 1 of integrator steps over τ ∈ [0, 1], 3 ω_b evaluations each
            (default 20: the final attitude error is below 5e-9 rad on large DASR-7 motions
            and falls as N⁻⁶).
        threads: threads for batched evaluation (default: the number of CPUs).
    """

    def __init__(self, model: FreeFloatingModel, degree: int, steps: int = 20,
                 threads: int | None = None) -> None:
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
            raise ValueError(f"steps (N) must be an integer >= 1, got {steps!r}")
        self.model, self.degree, self.steps = model, int(degree), int(steps)
        self.threads = threads or os.cpu_count() or 1
        self.tau, self.weights = sample_grid(self.steps)
        self.gauss = ((np.arange(self.steps)[:, None] + GAUSS_NODES) / self.steps).ravel()
        self.poses = pose_kernel(model)
        self.function = self._build()
        self._compiled: ca.Function | None = None
        self._batched: dict[bool, BatchedFunction] = {}

    def attitude(self, p: ca.MX, nodes: tuple[ca.MX, ca.MX] | None = None,
                 mapped: Mapper = plain_map) -> dict[str, ca.MX]:
        """MX expressions for control points ``p``: ``quat`` (4 × K) at the samples
        :attr:`tau`, ``omega`` (3 × 3N) at the Gauss nodes, and ``r_g`` (the fixed system CoM
        in Σ_I). ∫₀¹ f dτ ≈ f(quat) @ :attr:`weights` for smooth f of the attitude.
        ``nodes``: θ and dθ/dτ (n × 3N) at :attr:`gauss` if the caller has them (default: from
        ``p``). ``mapped(kernel, n)``: the map of ω_b over the nodes (default ``kernel.map(n)``;
        :func:`~trajopt.lanes.lane_map_or_map` for code generation)."""
        steps = self.steps
        if nodes is None:
            nodes = (ca.mtimes(p, ca.DM(bernstein(self.degree, self.gauss))),
                     ca.mtimes(p, ca.DM(derivative_basis(self.degree, self.gauss, 1))))
        omega = mapped(self.model.base_omega, 3 * steps)(*nodes)
        q0 = ca.DM([1.0, 0.0, 0.0, 0.0])
        ends, inner = magnus_step(steps).mapaccum("magnus", steps)(q0, omega)
        starts = ca.horzcat(q0, ends[:, :-1])
        quat = ca.reshape(ca.vertcat(starts, ca.reshape(inner, 12, steps)), 4, 4 * steps)
        return {"quat": ca.horzcat(quat, ends[:, -1]), "omega": omega,
                "r_g": self.model.system_com(p[:, 0])}

    def _build(self) -> ca.Function:
        p = ca.MX.sym("P", self.model.n, self.degree + 1)
        a = self.attitude(p)
        k = len(self.tau)
        theta = ca.mtimes(p, ca.DM(bernstein(self.degree, self.tau)))
        dtheta = ca.mtimes(p, ca.DM(derivative_basis(self.degree, self.tau, 1)))
        omega = self.model.base_omega.map(k)(theta, dtheta)
        base_pos, ee_pos, ee_rot = self.poses.map(k)(theta, a["quat"], ca.repmat(a["r_g"], 1, k))
        name = identifier(f"rollout_{self.model.robot.name}_{self.model.base}_n{self.degree}"
                          f"_N{self.steps}")
        return ca.Function(name, [p], [theta, dtheta, a["quat"], omega, base_pos, ee_pos,
                                       ee_rot], ["P"], list(OUTPUTS))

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
        m, k = p.shape[0], len(self.tau)
        out = self._batched[compiled](p.transpose(0, 2, 1).reshape(m, -1))
        return {name: r.reshape(m, k, -1) for name, r in zip(OUTPUTS, out, strict=True)}

    def trajectory(self, control_points: np.ndarray, tf: float) -> Trajectory:
        """The :class:`Trajectory` of one curve executed in ``tf`` seconds, at the samples
        :attr:`tau` (t = τ t_f)."""
        p = np.asarray(control_points, dtype=float)
        out = {k: v[0] for k, v in self.evaluate(p[None]).items()}
        n_arms = self.model.n_arms
        k = len(self.tau)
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
