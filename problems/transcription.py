"""Bézier single shooting (model §3, §6): a statement → CasADi expressions of x and t_f.

The joint path is a Bézier curve per joint (:class:`~trajopt.bezier.BezierJoints`: degree, end
conditions, t_f mode); the base attitude is rolled out in normalised time
(:class:`~trajopt.rollout.Rollout`, N steps); clearances are checked at ``check_times`` evenly
spaced times; Φ_int is a quadrature over the rollout's samples. Every term is one CasADi expression,
built once: the batched ``evaluate`` and the NLP view both come from
:attr:`BezierShooting.function`. Every number of the task is an input p of these functions
(:mod:`problems.parameters`), so their code depends on the structure of the task alone.

Constraint rows (G ≤ 0, dimensionless), in order:

* constrained formulation only — per arm ``‖Δp‖²/tol_p² − 1``, ``‖R − R*‖²_F/(8 sin²(tol_o/2)) − 1``
  (the angle form of ``e_o ≤ tol_o``), for a moving goal ``‖Δv‖²/tol_v² − 1``, and for a
  reactionless task ``Φ_f/Φ_f,max − 1``;
* capsule clearances: ``(d_safe − d)/0.05 m`` per checked pair and check time;
* with a target's checked boxes, the same of each checked capsule and box at every rollout
  sample, but for the approach corridor (:mod:`problems.obstacles`);
* the Bézier convex-hull limit conditions (:meth:`BezierJoints.hull_conditions`).
"""

from __future__ import annotations

import dataclasses
import hashlib

import casadi as ca
import numpy as np
from numpy.polynomial.legendre import leggauss

from problems.derivatives import (
    DIRECTIONS,
    HessianParts,
    Lift,
    Lifted,
    LiftedTerms,
    blocks,
    derivatives,
)
from problems.obstacles import TargetClearances
from problems.options import Options
from problems.parameters import Parameters, task_numbers
from problems.problem import NLP
from problems.statement import Scenario
from problems.target import Target, motion_vector
from trajopt.bezier import BezierJoints, CurveNumbers, bernstein, derivative_basis
from trajopt.distance import capsule_pairs, segment_box, segment_segment
from trajopt.files import identifier
from trajopt.kinematics import FreeFloatingModel
from trajopt.lanes import Mapper, lane_map_or_map, plain_map
from trajopt.robot import Robot
from trajopt.rollout import Rollout
from trajopt.spatial import quat_to_rotation

CLEARANCE_SCALE = 0.05  # m, divisor of the clearance rows
ATTITUDE_EPS = 1e-30  # keeps δφ = 2 atan2(‖q_v‖, q_w) differentiable at q_v = 0


class CapsuleClearances:
    """Clearances (m) of the checked capsule pairs, from three small kernels: the link end
    points at θ (Σ_b), segment–segment and segment–box distances.

    Two compositions of them: :meth:`kernel`, one scalar kernel of every pair (what
    ``evaluate`` maps over the check times, on SIMD lanes), and the call, each small kernel
    mapped over every pair and configuration at once (what the NLP differentiates: its
    derivative code is a quarter smaller, and IPOPT's derivatives build in half the time). The
    two agree to rounding (≈ 1e-14 m: within one kernel CasADi simplifies across the points'
    expressions).

    Link k of an arm is the segment from its joint k to joint k+1 (the end effector for the
    last); the capsule radius and the base box are constants of the kernels, like the robot's
    own geometry.

    Args:
        model: the kinematic model.
        links: the checked links of each arm (1-based).
        radius: capsule radius, m.
        box: half extents of the base box (Σ_b, about its origin), m; None skips arm–base pairs.

    Attributes:
        pair_names: the pairs, in the order of the rows (``"a3-b5"``, ``"a4-base"``).
    """

    def __init__(self, model: FreeFloatingModel, links: tuple[int, ...], radius: float,
                 box: tuple[float, float, float] | None) -> None:
        robot = model.robot
        theta = ca.SX.sym("theta", model.n)
        e = model.expressions(theta, ca.SX.sym("rate", model.n))
        ends = [[e["pos"][j] for j in arm.joints] + [e["ee_pos"][a]]
                for a, arm in enumerate(robot.arms)]
        used = sorted({(a, k + d) for a in range(len(ends)) for k in links for d in (-1, 0)})
        index = {point: i for i, point in enumerate(used)}
        self.index = index  # (arm, end point k: joint k+1, or the end effector) → column
        self.links, self.radius = tuple(links), radius
        self.n_points = len(used)
        self.points = ca.Function("link_points", [theta],
                                  [ca.cse(ca.horzcat(*[ends[a][k] for a, k in used]))])
        names = [arm.name for arm in robot.arms]
        self.pairs: list[tuple[int, int, int, int]] = []  # end points of the segment pairs
        self.boxed: list[tuple[int, int]] = []  # end points of the segments against the box
        self.pair_names = []
        for first, second in capsule_pairs(len(ends), links, base=box is not None):
            ends_first = index[first[0], first[1] - 1], index[first]
            label = f"{names[first[0]]}{first[1]}-"
            if second is None:
                self.boxed.append(ends_first)
                self.pair_names.append(label + "base")
            else:
                self.pairs.append((*ends_first, index[second[0], second[1] - 1], index[second]))
                self.pair_names.append(label + f"{names[second[0]]}{second[1]}")
        p1, q1, p2, q2 = (ca.SX.sym(n, 3) for n in ("p1", "q1", "p2", "q2"))
        self.pair = ca.Function("capsule_pair", [p1, q1, p2, q2],
                                [segment_segment(p1, q1, p2, q2) - 2 * radius])
        self.box = None if box is None else ca.Function(
            "capsule_box", [p1, q1], [segment_box(p1, q1, np.array(box)) - radius])

    def kernel(self) -> ca.Function:
        """θ → the clearances of every pair, as one scalar (SX) kernel."""
        theta = self.points.sx_in(0)
        points = self.points(theta)
        out = [self.pair(*[points[:, i] for i in ends]) for ends in self.pairs]
        out += [self.box(*[points[:, i] for i in ends]) for ends in self.boxed]
        return ca.Function("clearance", [theta], [ca.cse(ca.vertcat(*out))])  # shared terms once

    def derivatives(self) -> tuple[ca.Function, ca.Function, int]:
        """The derivatives of :meth:`kernel` through its pieces, as
        :func:`~problems.derivatives.kernel_derivatives` gives them (θ → (clearances, their
        Jacobian); (θ, a) → ∇²_θ aᵀ clearances; n): the end points' Jacobian and weighted
        Hessian, and each pair's 12 × 12 (or segment–box 6 × 6) Hessian, chained (a fraction of
        the code of the whole kernel's Hessian)."""
        theta, n = self.points.sx_in(0), self.points.size1_in(0)
        points = ca.vec(self.points(theta))
        mu = ca.SX.sym("mu", points.numel())
        point_jac = ca.Function("link_points_jac", [theta],
                                [points, ca.jacobian(points, theta)])
        point_hess = ca.Function("link_points_hess", [theta, mu],
                                 [ca.hessian(ca.dot(mu, points), theta)[0]])
        t, a = ca.MX.sym("theta", n), ca.MX.sym("a", len(self.pair_names))
        values, grads, hess_points = [], [], []
        p_val, p_jac = point_jac(t)
        first = 0
        for kernel, ends in ((self.pair, self.pairs), (self.box, self.boxed)):
            if not ends:
                continue
            k = kernel.n_in()
            select = ca.DM(ca.Sparsity.triplet(
                3 * k * len(ends), points.numel(),
                [3 * (k * j + i) + r for j in range(len(ends)) for i in range(k)
                 for r in range(3)],
                [3 * e[i] + r for e in ends for i in range(k) for r in range(3)]), 1.0)
            v = ca.SX.sym("v", 3 * k)
            args = ca.vertsplit(v, 3)
            c = kernel(*args)
            d = ca.Function(f"{kernel.name()}_jac", [v], [c, ca.jacobian(c, v)])
            w = ca.SX.sym("w")
            h = ca.Function(f"{kernel.name()}_hess", [v, w], [ca.hessian(w * c, v)[0]])
            stacked = ca.reshape(ca.mtimes(select, p_val), 3 * k, len(ends))
            c_val, c_grad = d.map(len(ends))(stacked)
            weights = a[first:first + len(ends)]
            first += len(ends)
            values.append(c_val.T)
            grads.append(ca.mtimes(blocks(c_grad, len(ends)), select))
            weighted = h.map(len(ends))(stacked, weights.T)
            hess_points.append(ca.mtimes([select.T, blocks(weighted, len(ends)), select]))
        grad = ca.vertcat(*grads)  # ∂ clearances / ∂ points
        mu_val = ca.mtimes(grad.T, a)
        h_points = sum(hess_points[1:], hess_points[0])
        jac = ca.Function("clearance_jac", [t], [ca.vertcat(*values), ca.mtimes(grad, p_jac)])
        hess = ca.Function("clearance_hess", [t, a], [
            ca.mtimes([p_jac.T, h_points, p_jac]) + point_hess(t, mu_val)])
        return jac, hess, n

    def __call__(self, theta: ca.MX, mapped: Mapper = plain_map) -> ca.MX:
        """Clearances (n_pairs × K) at the K columns of θ (n × K); ``mapped`` maps the
        kernels."""
        k = theta.shape[1]
        points = mapped(self.points, k)(theta)  # 3 × (n_points · K), configuration-major

        def at(which: list[int]) -> ca.MX:
            return points[:, [c * self.n_points + i for c in range(k) for i in which]]

        rows = []
        for kernel, ends in ((self.pair, self.pairs), (self.box, self.boxed)):
            if ends:
                out = mapped(kernel, len(ends) * k)(*[at([e[i] for e in ends])
                                                      for i in range(kernel.n_in())])
                rows.append(ca.reshape(out, len(ends), k))
        return ca.vertcat(*rows)


class BezierShooting:
    """The transcription of one statement with one set of options.

    Attributes:
        model, bezier, rollout_model: the kinematic model, the curve and the attitude rollout.
        parameters: the task's numbers (:class:`~problems.parameters.Parameters`); p below.
        clearance: θ → clearances (m) of the checked pairs (:attr:`pair_names`); None without.
        capsules: the :class:`CapsuleClearances` behind it (None without checks).
        obstacles: the clearances from a target's checked boxes
            (:class:`~problems.obstacles.TargetClearances`; None without them).
        samples: (τ, order) of the curve samples the expressions take.
        function: (x, t_f, p) → F, G (task and clearance rows), terms.
        evaluator: (x, p) → F, G (with the hull rows), terms, t_f by the time mode: what
            ``evaluate`` computes.
        n_con, term_names, n_task_rows: sizes and names of those outputs.
    """

    def __init__(self, scenario: Scenario, robot: Robot, options: Options) -> None:
        self.scenario, self.robot, self.options = scenario, robot, options
        opts = options
        self.model = FreeFloatingModel(robot, opts.base)
        self.bezier = BezierJoints(scenario.theta0, robot.lower, robot.upper, robot.vel_limit,
                                   robot.acc_limit, degree=opts.degree, end=scenario.end,
                                   tf_mode=opts.tf_mode, tf=opts.tf, t_min=opts.t_min,
                                   tf_bounds=opts.tf_bounds)
        self.rollout_model = Rollout(self.model, opts.degree, opts.steps, opts.threads)
        numbers = task_numbers(scenario, self.model, opts)
        self.clearance = self._clearance_kernel()
        self.obstacles = self._target_clearances()
        self.samples = self._samples()
        numbers.update(self._derived_numbers(numbers))
        self.parameters = Parameters(numbers)
        sym = self.parameters.symbols
        self.curve = CurveNumbers(sym["theta0"], sym.get("tf"), sym.get("t_min"))
        self.function, self.evaluator = self._functions(plain_map)
        self.n_con = int(self.evaluator.numel_out(1))

    def _functions(self, mapped: Mapper, loops: bool = False
                   ) -> tuple[ca.Function, ca.Function]:
        """:attr:`function` and :attr:`evaluator`, with the kernels mapped by ``mapped`` and
        the curve's samples in ``loops`` or not (:meth:`expressions`). Named after the robot:
        the code depends on the task's structure, not its name."""
        name = identifier(self.robot.name)
        x, tf, p = ca.MX.sym("x", self.bezier.n_var), ca.MX.sym("tf"), self.parameters.symbol
        f, g, terms = self.expressions(x, tf, mapped, loops=loops)
        function = ca.Function(f"scenario_{name}", [x, tf, p], [f, g, terms], ["x", "tf", "p"],
                               ["F", "G", "terms"])
        tf_x = self.bezier.execution_time(x, self.curve)  # one t_f for the terms and the hull
        f, g, terms = function(x, tf_x, p)
        hull = self.bezier.hull_conditions(x, tf=tf_x, numbers=self.curve)
        evaluator = ca.Function(f"evaluate_{name}", [x, p], [f, ca.vertcat(g, hull), terms],
                                ["x", "p"], ["F", "G", "terms"])
        return function, evaluator

    def lane_evaluator(self) -> ca.Function:
        """:attr:`evaluator` with ω_b at the Gauss nodes and the clearances at the check times
        on SIMD lanes (:mod:`trajopt.lanes`): the same expressions, for code generation
        only (no derivatives, no VM); sin and cos in those kernels within 1 ulp of the C
        library's. Its curve samples are C loops over the joints (the same bits:
        :meth:`~trajopt.bezier.BezierJoints.sample_loops`)."""
        return self._functions(lane_map_or_map, loops=True)[1]

    def jacobian_function(self) -> ca.Function:
        """(x, p) → ∂F/∂x (1, n_var) and ∂G/∂x (n_con, n_var), dense, of :attr:`evaluator`
        (hull rows included): exact, by CasADi's algorithmic differentiation of the same
        expressions."""
        x, p = ca.MX.sym("x", self.bezier.n_var), ca.MX.sym("p", len(self.parameters.values))
        f, g, _ = self.evaluator(x, p)
        return ca.Function(f"jacobian_{identifier(self.robot.name)}", [x, p],
                           [ca.densify(ca.jacobian(f, x)), ca.densify(ca.jacobian(g, x))],
                           ["x", "p"], ["dF", "dG"])

    def _samples(self) -> list[tuple[np.ndarray, int]]:
        """(τ, order) of the curve's samples: θ and dθ/dτ at the rollout's Gauss nodes, θ at the
        check times after τ = 0 (θ(0) = θ₀ is not a variable)."""
        gauss = self.rollout_model.gauss
        check = np.linspace(0.0, 1.0, self.options.check_times)[1:]
        return [(gauss, 0), (gauss, 1), *[(check, 0)] * (self.clearance is not None)]

    def _derived_numbers(self, numbers: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Numbers that follow from the task's alone, computed here rather than in the compiled
        code (whose derivatives would visit them): θ₀'s part of the curve samples
        (``sample_offsets``) and the clearances at θ₀ (``start_clearance``, m)."""
        out = {"sample_offsets": self.bezier.sample_offsets(*self.samples)}
        if self.clearance is not None:
            out["start_clearance"] = np.array(self.clearance(numbers["theta0"])).ravel()
        return out

    def _clearance_kernel(self) -> ca.Function | None:
        """θ → capsule clearances (m) of the pairs of :func:`~trajopt.distance.capsule_pairs`
        (:class:`CapsuleClearances` on one configuration); None without checked links."""
        links = self.scenario.capsule_links
        self.capsules = CapsuleClearances(self.model, links, self.scenario.capsule_radius,
                                          self.scenario.base_box) if links else None
        self.pair_names = self.capsules.pair_names if links else []
        if not links:
            return None
        return self.capsules.kernel()

    def _target_clearances(self) -> TargetClearances | None:
        """The clearances from a target's checked boxes (:mod:`problems.obstacles`); None
        without such boxes."""
        task = self.scenario.task
        if not isinstance(task, Target) or not task.obstacles:
            return None
        if self.capsules is None:
            raise ValueError("a target with checked boxes needs checked capsule links "
                             "(capsule_links is empty)")
        return TargetClearances(self.model, self.capsules, task,
                                [arm.name for arm in self.robot.arms])

    def target_clearance(self, p: ca.MX, quat: ca.MX, r_g: ca.MX, tf: ca.MX,
                         mapped: Mapper = plain_map) -> ca.MX:
        """Clearances (m) from the target's boxes, rows × every rollout sample
        (:attr:`~problems.obstacles.TargetClearances.names`), for control points ``p`` and the
        rollout's ``quat`` (4 × K)."""
        tau = self.rollout_model.tau
        k = len(tau)
        theta = ca.mtimes(p, ca.DM(bernstein(self.options.degree, tau)))
        motion = motion_vector(self.parameters.symbols)
        return mapped(self.obstacles.kernel, k)(theta, quat, ca.repmat(r_g, 1, k),
                                                 tf * ca.DM(tau).T, ca.repmat(motion, 1, k))

    def expressions(self, x: ca.MX, tf: ca.MX, mapped: Mapper = plain_map,
                    pairwise: bool = False, loops: bool = False, approximate: bool = False
                    ) -> tuple[ca.MX, ca.MX, ca.MX]:
        """F (the formulation's cost), G (task rows, then clearances; no hull rows) and the
        terms (in the order of :attr:`term_names`) of x executed in tf seconds; ``mapped``
        maps the ω_b and clearance kernels (:class:`~trajopt.lanes.Mapper`); ``pairwise``
        takes the clearances pair by pair (:class:`CapsuleClearances`) instead of from
        :attr:`clearance`; ``loops`` takes the curve's samples from C loops, for code that is
        only compiled (:meth:`~trajopt.bezier.BezierJoints.sample_loops`); ``approximate``
        takes the attitude from :meth:`~trajopt.rollout.Rollout.approximate_attitude` (what
        IPOPT's Hessian is of)."""
        opts, sc, bz = self.options, self.scenario, self.bezier
        num = self.parameters.symbols
        p = bz.control_points(x, self.curve)
        kernel = bz.sample_loops if loops else bz.sample_kernel
        samples = kernel(*self.samples)(x, num["sample_offsets"])
        att = self.rollout_model.approximate_attitude(p, mapped) if approximate else \
            self.rollout_model.attitude(p, nodes=samples[:2], mapped=mapped)
        theta_f, quat_f = p[:, -1], att["quat"][:, -1]
        _, ee_pos, ee_rot = self.rollout_model.poses(theta_f, quat_f, att["r_g"])
        terms: dict[str, ca.MX] = {}
        rows: list[ca.MX] = []  # constrained-formulation task rows
        residuals: list[ca.MX] = []  # penalty-formulation squared normalised errors
        goals = sc.task.frames_of(num, self.model.n_arms, tf)
        if sc.task.moving:
            j_g = self.model.generalized_jacobian(theta_f)
            rate_f = ca.mtimes(p, ca.DM(derivative_basis(opts.degree, 1.0, 1))) / tf
            rot_b = quat_to_rotation(quat_f)
        for a, (arm, goal) in enumerate(zip(self.robot.arms, goals, strict=True)):
            dp = ee_pos[3 * a:3 * a + 3] - goal.pos
            terms[f"e_p_{arm.name}"] = ca.norm_2(dp)
            pos_sq = ca.sumsqr(dp) / num["position_tol_sq"]
            rows.append(pos_sq - 1)
            residuals.append(pos_sq)
            if sc.orientation:
                rot = ca.reshape(ee_rot[9 * a:9 * a + 9], 3, 3).T
                frob = ca.sumsqr(rot - goal.rot)
                terms[f"e_o_{arm.name}"] = 2 * ca.asin(ca.fmin(1, ca.sqrt(frob / 8)))
                rot_sq = frob / num["orientation_scale"]
                rows.append(rot_sq - 1)
                residuals.append(rot_sq)
            if sc.task.moving:
                v_e = rot_b @ (j_g[6 * a:6 * a + 3, :] @ rate_f)
                dv = v_e - goal.vel
                terms[f"e_v_{arm.name}"] = ca.norm_2(dv)
                vel_sq = ca.sumsqr(dv) / num["velocity_tol_sq"]
                rows.append(vel_sq - 1)
                residuals.append(vel_sq)
        quat = att["quat"]
        delta = 2 * ca.atan2(ca.sqrt(ca.sum1(quat[1:, :] ** 2) + ATTITUDE_EPS), quat[0, :])
        terms["phi_int"] = ca.mtimes(delta**2, ca.sparsify(ca.DM(self.rollout_model.weights)))
        terms["phi_f"] = delta[-1]
        terms["phi_max"] = ca.mmax(delta)
        if sc.reactionless:
            excess = terms["phi_f"] / num["phi_f_max"] - 1
            rows.append(excess)
            residuals.append(ca.fmax(excess, 0) ** 2)
        collision: list[ca.MX] = []
        if self.clearance is not None:
            later = self.capsules(samples[2], mapped) if pairwise \
                else mapped(self.clearance, samples[2].shape[1])(samples[2])
            clear = ca.horzcat(num["start_clearance"], later)
            terms["d_min"] = ca.mmin(clear)
            collision.append(ca.vec((num["d_safe"] - clear) / CLEARANCE_SCALE))
        if self.obstacles is not None:
            near = self.target_clearance(p, att["quat"], att["r_g"], tf, mapped)
            kept = ca.vec(near)[self.obstacles.kept(self.rollout_model.tau)]
            terms["d_target"] = ca.mmin(kept)
            collision.append((num["d_safe"] - kept) / CLEARANCE_SCALE)
        nodes, weights = leggauss(opts.degree)
        acc = ca.mtimes(p, ca.DM(derivative_basis(opts.degree, (nodes + 1) / 2, 2)))
        terms["effort"] = ca.mtimes(ca.sum1(acc**2), ca.DM(weights / 2)) / tf**3
        terms["tf"] = tf
        objective = terms[sc.objective]
        if opts.formulation == "constrained":
            f, g = objective, ca.vertcat(*rows, *collision)
        else:
            f = objective / num["objective_scale"] + num["penalty_weight"] * sum(residuals)
            g = ca.vertcat(*collision)
        self.term_names = list(terms)
        self.n_task_rows = len(rows) if opts.formulation == "constrained" else 0
        return f, g, ca.vertcat(*terms.values())

    def nlp(self) -> NLP:
        """The problem as an NLP with exact derivatives (the expressions of ``evaluate``, with
        its clearances composed pair by pair: equal to rounding).

        In the ``"rule"`` time mode t_f is a variable when the objective or the task depends on
        it; otherwise it would only be a slack of the velocity and acceleration rows (which the
        rule meets by construction) with no curvature, so the NLP leaves t_f and those rows out
        (x carries no t_f in this mode: the point that ``evaluate`` sees is the same).

        The cost is divided by ``nlp_scale`` in the constrained formulation (the objective in
        (1°)²: Φ_int in rad² is ~1e-4 where IPOPT's tolerance is 1e-8; or in s); the penalty
        cost is scaled already. The task's numbers are the NLP's parameters.
        """
        bz = self.bezier
        n_var, rule = bz.n_var, bz.tf_mode == "rule"
        lbz, ubz = bz.lower_bounds, bz.upper_bounds
        x, tf, p = ca.MX.sym("x", n_var), ca.MX.sym("tf"), self.parameters.symbol
        # the expressions themselves, not a call of :attr:`function`, inside one Function
        # of (x, t_f, p): through the nested call CasADi differentiated the clearances once
        # more, and without the Function it differentiates a graph three times the size;
        # the clearances pair by pair, whose derivatives are smaller
        cost, rows = self._nlp_rows(x, tf, plain_map, pairwise=True)
        timed = rule and ca.depends_on(ca.vertcat(cost, rows), tf)
        lifts = [(self.model.base_omega, None)]
        if self.capsules is not None:
            lifts.append((self.clearance, self.capsules.derivatives()))
        # the rows twice with the kernels lifted: f, g and their Jacobians are the first's,
        # the Lagrangian Hessian is the second's, of the rollout's cheaper approximation
        lift, curve = Lift(lifts), Lift(lifts)
        lifted_terms = [self._nlp_rows(x, tf, lift, pairwise=False),
                        self._nlp_rows(x, tf, curve, pairwise=False, approximate=True)]
        symbols = [item.out for item in lift.lifted + curve.lifted]
        args = [ca.vertcat(*item.args) for item in lift.lifted + curve.lifted]
        # the lifted kernels' inputs must be of x and t_f alone (not of another's output)
        separable = bool(lift.lifted) and bool(curve.lifted) and not ca.depends_on(
            ca.vertcat(*map(ca.vec, args)), ca.vertcat(*map(ca.vec, symbols)))
        terms = ca.Function("nlp_terms", [x, tf, p], [cost, rows])
        if timed:
            z = ca.MX.sym("z", n_var + 1)
            lbz = np.append(lbz, self.options.t_min)
            ubz = np.append(ubz, self.options.tf_bounds[1])
            at = (z[:n_var], z[n_var], p)
        else:  # f and g do not depend on t_f: pass the rule's, as evaluate does
            z = x
            at = (x, bz.execution_time(x, self.curve), p)
        f, g = terms(*at)
        graphs = [ca.Function("nlp", [z, p], [f, g])]
        derive = None
        if separable:
            lifted = [LiftedTerms(*self._lifted_at(at, x, tf, p, costs, mapping))
                      for (costs, mapping) in zip(lifted_terms, (lift, curve), strict=True)]

            def derive() -> tuple[dict[str, ca.Function], HessianParts] | None:
                built = derivatives(z, p, *lifted)
                if built is None:
                    return None
                plain = ca.Function("nlp_terms", [x, tf, p], self._nlp_rows(
                    x, tf, plain_map, pairwise=True, approximate=True))
                model = ca.Function("nlp_hessian_model", [z, p], plain.call(list(at)),
                                    ["x", "p"], ["f", "g"])
                return built[0], dataclasses.replace(built[1], model=model)

            # everything derivatives() is built from: the lifted graphs, each kernel and the
            # kernel's own derivatives
            for terms_of in lifted:
                graphs.append(ca.Function("nlp_lifted", [z, p, *[i.out for i in terms_of.lifted]],
                                          [terms_of.cost, terms_of.rows,
                                           *[a for i in terms_of.lifted for a in i.args]]))
                for item in terms_of.lifted:
                    graphs += [item.kernel, *(item.derivatives or ())[:2]]
        digest = hashlib.sha256()
        for graph in graphs:
            digest.update(graph.serialize().encode())
        return NLP(z, f, g, lbz, ubz, n_var, p, self.parameters.values, digest.hexdigest(),
                   derive, self.options.threads)

    @staticmethod
    def _lifted_at(at: tuple[ca.MX, ca.MX, ca.MX], x: ca.MX, tf: ca.MX, p: ca.MX,
                   terms: tuple[ca.MX, ca.MX], lift: Lift
                   ) -> tuple[ca.MX, ca.MX, list[Lifted]]:
        """The lifted cost and rows (of x, t_f, p and ℓ) and their :class:`Lifted` maps, at
        the NLP's ``at`` = (x, t_f, p) of z."""
        symbols = [item.out for item in lift.lifted]
        cost, rows = ca.Function("nlp_lifted", [x, tf, p, *symbols], list(terms),
                                 {"max_num_dir": DIRECTIONS})(*at, *symbols)
        inputs = ca.Function("nlp_lifted_inputs", [x, tf, p],
                             [ca.vertcat(*item.args) for item in lift.lifted]).call(list(at))
        items = [Lifted(item.kernel, item.n, (u,), item.out, item.derivatives)
                 for item, u in zip(lift.lifted, inputs, strict=True)]
        return cost, rows, items

    def _nlp_rows(self, x: ca.MX, tf: ca.MX, mapped: Mapper, pairwise: bool,
                  approximate: bool = False) -> tuple[ca.MX, ca.MX]:
        """The NLP's cost and rows (task, clearance and hull rows) of x and t_f (:meth:`nlp`);
        in the ``"rule"`` time mode without a use of t_f, the hull rows that the rule meets
        are left out."""
        bz, num = self.bezier, self.parameters.symbols
        rule = bz.tf_mode == "rule"
        f, g, _ = self.expressions(x, tf if rule else bz.execution_time(x, self.curve),
                                   mapped, pairwise=pairwise, approximate=approximate)
        hull = bz.hull_conditions(x, tf=tf if rule else None, numbers=self.curve)
        if rule and not ca.depends_on(ca.vertcat(f, g), tf):
            hull = hull[[i for i, d in enumerate(ca.which_depends(hull, tf, 1, True)) if not d]]
        cost = f / num["nlp_scale"] if "nlp_scale" in num else f
        return cost, ca.vertcat(g, hull)
