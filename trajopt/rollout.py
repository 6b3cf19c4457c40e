"""Rollout: Bézier control points → the free-floating motion, as CasADi Functions.

By time scaling (model §3) the base motion depends on the joint path only, so the rollout runs in
normalised time τ ∈ [0, 1]; t_f only rescales rates. ω_b(θ, dθ/dτ) does not depend on the base
attitude, so q̇_b = ½ q_b ⊗ (0, ω_b(τ)) is a linear ODE with a known coefficient. Each of the N
equal steps takes ω_b at its s = :data:`NODES` Gauss–Legendre nodes, and the degree-(s − 1)
polynomial through them stands for ω_b over the step; one 6th-order Magnus step (Blanes, Casas,
Oteo, Ros, "The Magnus expansion and some of its applications", Phys. Rep. 470, 2009) then spans
each gap between consecutive nodes (and the step's ends), from that polynomial at the gap's three
Gauss points, applied by the quaternion exponential (unit norm to rounding). So q_b at the nodes
is the running product itself, and Φ_int = ∫₀¹ δφ² dτ is s-node Gauss quadrature per step. At
the default N = 8 the final attitude is within 1e-8 rad of a converged reference on uniform
points of the DASR-7 boxes, joint paths that reverse several times (3-node Magnus steps need
N = 40 for that: 120 evaluations of ω_b against 72).

IPOPT's Lagrangian Hessian is taken of a cheaper rollout of the same samples
(:meth:`Rollout.approximate_attitude`: 3-node Magnus steps, the samples inside them from the
two-term Magnus expansion of ω's quadratic interpolant); f, g and their first derivatives, which
decide where IPOPT stops, are this one's.

The graph is built from small SX kernels repeated with ``map``/``mapaccum`` (never one inlined
expression, which compilers cannot digest): ``base_omega`` at the sN nodes, one step accumulated
over N steps, the poses at the samples.

Samples (K = (s + 1)N + 1, :attr:`Rollout.tau`): each step's start and its s nodes, then τ = 1.
Outputs of :attr:`Rollout.function`, one column per sample: ``theta`` (n × K, rad), ``dtheta``
(dθ/dτ, rad), ``quat`` (4 × K, w x y z), ``omega`` (3 × K, ω_b per unit τ in Σ_b), ``base_pos``
(3 × K, m, Σ_I), ``ee_pos`` (3·arms × K, m, Σ_I), ``ee_rot`` (9·arms × K, row-major rotation
matrices, Σ_I).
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
from trajopt.kinematics import ONE_DIRECTION, FreeFloatingModel
from trajopt.lanes import Mapper, plain_map
from trajopt.quadrature import gauss_legendre, lagrange
from trajopt.spatial import quat_multiply, quat_to_rotation
from trajopt.trajectory import Trajectory

OUTPUTS = ("theta", "dtheta", "quat", "omega", "base_pos", "ee_pos", "ee_rot")
NODES = 9
"""Gauss–Legendre nodes s per step: 9 at N = 8 steps (72 evaluations of ω_b, nine blocks of
eight SIMD lanes) keep the final attitude within 1e-8 rad on uniform points of the boxes, where
8 × 9, 12 × 5 and 16 × 4 do not."""
SUBSTEPS = 1
"""3-node Magnus steps per step in :meth:`Rollout.approximate_attitude` (3N evaluations of
ω_b): with two, IPOPT took as many iterations over 20 tasks (within 3 %, either way), each of
them slower."""
GAUSS_NODES = np.array([0.5 - math.sqrt(15) / 10, 0.5, 0.5 + math.sqrt(15) / 10])  # in a step
SMALL_ANGLE = 1e-8  # (|φ|/2)² below which exp uses its series (error < 1e-27)
NODE, WEIGHT = gauss_legendre(NODES)
MAGNUS_MOMENTS = np.array([[0.0, 1.0, 0.0], [-math.sqrt(15) / 3, 0.0, math.sqrt(15) / 3],
                           [10 / 3, -20 / 3, 10 / 3]])
"""The Magnus moments (a₁, a₂, a₃) of a unit step from ω at its three Gauss points."""


def bracket(a: ca.SX, b: ca.SX) -> ca.SX:
    """Lie bracket of body angular velocities in the Magnus formulas: b × a.

    Ṙ = R [ω]× means Ṙᵀ = −[ω]× Rᵀ, the left form Y' = A Y with A = −[ω]×, and
    [−[a]×, −[b]×] = [a × b]× = −[b × a]×.
    """
    return ca.cross(b, a)


def magnus_rotation(a1: ca.SX, a2: ca.SX, a3: ca.SX) -> ca.SX:
    """6th-order Magnus rotation vector φ (rad, Σ_b) of one step from its moments (h times
    :data:`MAGNUS_MOMENTS` applied to ω at the step's Gauss points): R(t + h) = R(t) exp([φ]×)."""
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


def moment_kernel(steps: int) -> ca.Function:
    """ω at one step's :data:`NODES` nodes (3 × s) → the Magnus moments (a₁; a₂; a₃) of each
    gap between them and the step's ends (9 × (s + 1)), h = 1/steps: :data:`MAGNUS_MOMENTS`
    of the nodes' interpolating polynomial at the gap's Gauss points."""
    w = ca.SX.sym("w", 3, NODES)
    edges = [0.0, *NODE, 1.0]
    gaps = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        basis = [lagrange(NODE, a + (b - a) * c) for c in GAUSS_NODES]  # 3 × s
        # plain float sums, not a BLAS product, whose kernels differ by processor
        weights = [[(b - a) / steps * sum(float(m[k]) * basis[k][j] for k in range(3))
                    for j in range(NODES)] for m in MAGNUS_MOMENTS]
        gaps.append(ca.vertcat(*[ca.mtimes(w, ca.DM(row)) for row in weights]))
    return ca.Function("magnus_moments", [w], [ca.horzcat(*gaps)])


def gap_kernel() -> ca.Function:
    """A gap's Magnus moments (9) → the unit quaternion of its rotation."""
    a = ca.SX.sym("a", 9)
    return ca.Function("magnus_exp", [a], [quat_exp(magnus_rotation(a[:3], a[3:6], a[6:]))])


def step_product() -> ca.Function:
    """(q_b at a step's start, its gaps' rotations (4 × (s + 1))) → q_b at its end, q_b at its
    nodes (4 × s): the running product."""
    q0, e = ca.SX.sym("q", 4), ca.SX.sym("e", 4, NODES + 1)
    q = [q0]
    for j in range(NODES + 1):
        q.append(quat_multiply(q[-1], e[:, j]))
    return ca.Function("step_product", [q0, e], [q[-1], ca.horzcat(*q[1:-1])], ONE_DIRECTION)


def approximate_step(steps: int, substeps: int) -> ca.Function:
    """One step over h = 1/steps by ``substeps`` 3-node Magnus steps: (q_b at its start, ω at their
    Gauss nodes (3 × 3·substeps)) → q_b at its end, q_b at the :data:`NODES` nodes (4 × s), each
    from the two-term Magnus expansion of its sub-step's quadratic interpolant of ω."""
    q0 = ca.SX.sym("q", 4)
    w = ca.SX.sym("w", 3, 3 * substeps)
    h = 1.0 / (steps * substeps)
    q, at_nodes = q0, []
    for j in range(substeps):
        wj = w[:, 3 * j:3 * j + 3]
        pairs = {(a, b): bracket(wj[:, a], wj[:, b]) for a in range(3) for b in range(a + 1, 3)}
        for c in NODE[(NODE * substeps >= j) & (NODE * substeps < j + 1)]:
            mu, kappa = interpolant_coefficients(c * substeps - j)
            phi = h * (wj @ mu) + h**2 * sum(k * pairs[ab] for ab, k in kappa.items())
            at_nodes.append(quat_multiply(q, quat_exp(phi)))
        moments = [h * (wj @ row) for row in MAGNUS_MOMENTS]
        q = quat_multiply(q, quat_exp(magnus_rotation(*moments)))
    return ca.Function("approximate_step", [q0, w], [q, ca.horzcat(*at_nodes)],
                       ONE_DIRECTION)


def sample_grid(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The K = (s + 1)N + 1 samples τ (each step's start and nodes, then 1) and their Gauss
    quadrature weights on [0, 1] (0 at the step starts and at τ = 1)."""
    start = np.arange(steps) / steps
    local = np.concatenate([[0.0], NODE])
    tau = np.append((start[:, None] + local / steps).ravel(), 1.0)
    weights = np.append(np.tile(np.concatenate([[0.0], WEIGHT / steps]), steps), 0.0)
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
    return ca.Function("pose_kernel", [theta, q, r_g], [r_b, ee_pos, ee_rot], ONE_DIRECTION)


class Rollout:
    """The rollout of one model for Bézier curves of one degree with N steps.

    Args:
        model: the free-floating (or fixed-base) kinematic model.
        degree: Bézier degree n.
        steps: number N ≥ 1 of integrator steps over τ ∈ [0, 1], :data:`NODES` ω_b
            evaluations each (default 8: the final attitude is within 1e-8 rad of a converged
            reference on uniform points of the DASR-7 boxes).
        threads: threads for batched evaluation (default: the number of CPUs).

    Attributes:
        tau, weights: the samples and their quadrature weights (:func:`sample_grid`).
        gauss: τ of the ω_b evaluations of :meth:`attitude` (sN).
        approximate_gauss: τ of those of :meth:`approximate_attitude` (3N · :data:`SUBSTEPS`).
    """

    def __init__(self, model: FreeFloatingModel, degree: int, steps: int = 8,
                 threads: int | None = None) -> None:
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
            raise ValueError(f"steps (N) must be an integer >= 1, got {steps!r}")
        self.model, self.degree, self.steps = model, int(degree), int(steps)
        self.threads = threads or os.cpu_count() or 1
        self.tau, self.weights = sample_grid(self.steps)
        self.gauss = ((np.arange(self.steps)[:, None] + NODE) / self.steps).ravel()
        fine = self.steps * SUBSTEPS
        self.approximate_gauss = ((np.arange(fine)[:, None] + GAUSS_NODES) / fine).ravel()
        self.poses = pose_kernel(model)
        self.function = self._build()
        self._compiled: ca.Function | None = None
        self._batched: dict[bool, BatchedFunction] = {}

    def attitude(self, p: ca.MX, nodes: tuple[ca.MX, ca.MX] | None = None,
                 mapped: Mapper = plain_map) -> dict[str, ca.MX]:
        """MX expressions for control points ``p``: ``quat`` (4 × K) at the samples
        :attr:`tau`, ``omega`` (3 × sN) at the nodes :attr:`gauss`, and ``r_g`` (the fixed
        system CoM in Σ_I). ∫₀¹ f dτ ≈ f(quat) @ :attr:`weights` for smooth f of the attitude.
        ``nodes``: θ and dθ/dτ (n × sN) at :attr:`gauss` if the caller has them (default: from
        ``p``). ``mapped(kernel, n)``: the map of ω_b over the nodes (default ``kernel.map(n)``;
        :func:`~trajopt.lanes.lane_map_or_map` for code generation)."""
        if nodes is None:
            nodes = self._curve(p, self.gauss)
        omega = mapped(self.model.base_omega, NODES * self.steps)(*nodes)
        moments = mapped(moment_kernel(self.steps), self.steps)(omega)
        rotations = mapped(gap_kernel(), (NODES + 1) * self.steps)(moments)  # independent: on lanes
        return self._samples(step_product(), rotations, omega, p)

    def approximate_attitude(self, p: ca.MX, mapped: Mapper = plain_map) -> dict[str, ca.MX]:
        """:meth:`attitude` at the same samples by :data:`SUBSTEPS` 3-node Magnus steps per
        step (``omega`` at :attr:`approximate_gauss`): 1e-6 to 6e-5 rad from it on large motions,
        from a third of its ω_b evaluations. The NLP's Lagrangian Hessian is taken of this: IPOPT's
        path depends on it, its stopping test (of the accurate terms) does not."""
        nodes = self._curve(p, self.approximate_gauss)
        omega = mapped(self.model.base_omega, nodes[0].shape[1])(*nodes)
        return self._samples(approximate_step(self.steps, SUBSTEPS), omega, omega, p)

    def _samples(self, step: ca.Function, inputs: ca.MX, omega: ca.MX, p: ca.MX
                 ) -> dict[str, ca.MX]:
        """``step`` ((q_b at a step's start, its columns of ``inputs``) → (q_b at its end, at
        its nodes)) accumulated over the N steps, as the outputs of :meth:`attitude`."""
        q0 = ca.DM([1.0, 0.0, 0.0, 0.0])
        ends, inner = step.mapaccum(step.name(), self.steps)(q0, inputs)
        starts = ca.horzcat(q0, ends[:, :-1])
        quat = ca.reshape(ca.vertcat(starts, ca.reshape(inner, 4 * NODES, self.steps)), 4,
                          (NODES + 1) * self.steps)
        return {"quat": ca.horzcat(quat, ends[:, -1]), "omega": omega,
                "r_g": self.model.system_com(p[:, 0])}

    def _curve(self, p: ca.MX, tau: np.ndarray) -> tuple[ca.MX, ca.MX]:
        """θ and dθ/dτ of control points ``p`` at ``tau``."""
        return (ca.mtimes(p, ca.DM(bernstein(self.degree, tau))),
                ca.mtimes(p, ca.DM(derivative_basis(self.degree, tau, 1))))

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
