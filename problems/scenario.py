"""Scenario problems (SPEC §4): one robot, initial state, task, objective and constraints.

Every term is one CasADi expression of the decision vector x and the execution time t_f, built
once; from it come the batched, compiled ``evaluate`` the particle swarm calls, the ``metrics`` of
the tables and the NLP view that IPOPT differentiates exactly.

Constraint rows (G ≤ 0, dimensionless), in order:

* constrained formulation only — per arm ``‖Δp‖²/tol_p² − 1``, ``‖R − R*‖²_F/(8 sin²(tol_o/2)) − 1``
  (the angle form of ``e_o ≤ tol_o``), for a moving goal ``‖Δv‖²/tol_v² − 1``, and for a
  reactionless task ``Φ_f/Φ_f,max − 1``;
* capsule clearances: ``(d_safe − d)/0.05 m`` per checked pair and check time;
* the Bézier convex-hull limit conditions (:meth:`BezierJoints.hull_conditions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.optimize import least_squares

from problems.options import DEG, Options, make_options
from problems.problem import Problem
from problems.robots import load
from problems.tasks import StaticTargets, TumblingTarget
from trajopt import pinocchio_reference as ref
from trajopt.batch import BatchedFunction
from trajopt.bezier import BezierJoints, bernstein, derivative_basis
from trajopt.codegen import compile_function
from trajopt.distance import capsule_pairs, segment_box, segment_segment
from trajopt.kinematics import FreeFloatingModel
from trajopt.rollout import Rollout
from trajopt.spatial import quat_to_rotation
from trajopt.trajectory import Trajectory

CAPSULE_RADIUS = 0.07  # m, every link capsule
BASE_HALF = (0.5, 0.5, 0.5)  # m, half extents of the base box (Σ_b, centred at its origin)
CLEARANCE_SCALE = 0.05  # m, divisor of the clearance rows
SUCCESS = {"position": 5e-3, "orientation": 0.5 * DEG, "velocity": 1e-3, "violation": 1e-6}
OBJECTIVE_SCALES = {"phi_int": DEG**2, "tf": 100.0}  # of the penalty cost
NLP_OBJECTIVE_SCALES = {"phi_int": DEG**2, "tf": 1.0}  # of the constrained NLP's cost
ATTITUDE_EPS = 1e-30  # keeps δφ = 2 atan2(‖q_v‖, q_w) differentiable at q_v = 0


@dataclass(frozen=True)
class Scenario:
    """The definition of a scenario; :func:`problems.get` turns it into a problem.

    Attributes:
        name: registry name.
        robot: bundled robot name.
        theta0: initial joint angles, rad.
        task: the goal frames per arm.
        objective: ``"phi_int"`` (Φ_int = ∫₀¹ δφ² dτ, rad²) or ``"tf"`` (execution time, s).
        description: one line for listings.
        orientation: whether the task includes the end-effector orientation.
        capsule_links: links (1-based, per arm) whose capsules are checked; () for none.
        reactionless: constrain Φ_f ≤ ``phi_f_max``.
        end: Bézier end condition (``"rest"`` or ``"velocity"`` for capture).
        defaults: option defaults of this scenario (overridden by the user's options).
    """

    name: str
    robot: str
    theta0: np.ndarray
    task: StaticTargets | TumblingTarget
    objective: str
    description: str
    orientation: bool = True
    capsule_links: tuple[int, ...] = (3, 4, 5, 6, 7)
    reactionless: bool = False
    end: str = "rest"
    defaults: dict = field(default_factory=dict)


@dataclass(frozen=True)
class NLP:
    """The NLP view of a problem: minimise f(z) s.t. g(z) ≤ 0, lbz ≤ z ≤ ubz (CasADi MX).

    ``z`` is x, plus t_f as a last entry when the problem's time mode is ``"rule"`` and t_f
    matters (the NLP treats t_f as a variable with smooth limit conditions, SPEC §3). ``f`` is
    the formulation's cost over :meth:`ScenarioProblem._objective_scale`.
    """

    z: ca.MX
    f: ca.MX
    g: ca.MX
    lbz: np.ndarray
    ubz: np.ndarray
    n_var: int  # size of the problem's x

    def to_z(self, x: np.ndarray, tf: float) -> np.ndarray:
        """NLP variables for a problem point x executed in tf seconds."""
        x = np.asarray(x, dtype=float)
        return np.append(x, tf) if self.z.numel() > self.n_var else x.copy()

    def from_z(self, z: np.ndarray) -> np.ndarray:
        """The problem point of NLP variables z."""
        return np.asarray(z, dtype=float).ravel()[: self.n_var].copy()


class ScenarioProblem(Problem):
    """A scenario as a :class:`~problems.problem.Problem` with rollout, metrics and NLP view.

    Args:
        scenario: the definition.
        **options: see :class:`problems.options.Options`.
    """

    def __init__(self, scenario: Scenario, **options) -> None:
        self.scenario = scenario
        self.options: Options = make_options(scenario.defaults, options)
        opts = self.options
        self.name = scenario.name if opts.base == "floating" else f"{scenario.name}[fixed]"
        self.robot = load(scenario.robot)
        self.model = FreeFloatingModel(self.robot, opts.base)
        r = self.robot
        self.bezier = BezierJoints(scenario.theta0, r.lower, r.upper, r.vel_limit, r.acc_limit,
                                   degree=opts.degree, end=scenario.end, tf_mode=opts.tf_mode,
                                   tf=opts.tf, t_min=opts.t_min, tf_bounds=opts.tf_bounds)
        self.rollout_model = Rollout(self.model, opts.degree, opts.steps, opts.threads)
        self.lower, self.upper = self.bezier.lower_bounds, self.bezier.upper_bounds
        self.clearance = self._clearance_kernel()
        x, tf = ca.MX.sym("x", self.n_var), ca.MX.sym("tf")
        f, g, terms = self._expressions(x, tf)
        self.function = ca.Function(f"scenario_{scenario.name}", [x, tf], [f, g, terms],
                                    ["x", "tf"], ["F", "G", "terms"])
        f, g, terms = self.function(x, self.bezier.execution_time(x))
        hull = self.bezier.hull_conditions(x)
        self.evaluator = ca.Function(f"evaluate_{scenario.name}", [x],
                                     [f, ca.vertcat(g, hull), terms], ["x"], ["F", "G", "terms"])
        self.n_con = int(g.numel() + hull.numel())
        self._batched: BatchedFunction | None = None

    # -- expressions ----------------------------------------------------------------------------

    def _clearance_kernel(self) -> ca.Function | None:
        """θ → capsule clearances (m) of the pairs of :func:`~trajopt.distance.capsule_pairs`.

        Link k of an arm is the segment from its joint to the next joint (or the end effector).
        """
        links = self.scenario.capsule_links
        if not links:
            return None
        theta = ca.SX.sym("theta", self.model.n)
        e = self.model.expressions(theta, ca.SX.sym("rate", self.model.n))
        ends = [[e["pos"][j] for j in arm.joints] + [e["ee_pos"][a]]
                for a, arm in enumerate(self.robot.arms)]

        def segment(link: tuple[int, int]) -> tuple[ca.SX, ca.SX]:
            return ends[link[0]][link[1] - 1], ends[link[0]][link[1]]

        dist, self.pair_names = [], []
        arm_names = [arm.name for arm in self.robot.arms]
        for first, second in capsule_pairs(len(ends), links):
            label = f"{arm_names[first[0]]}{first[1]}-"
            if second is None:
                dist.append(segment_box(*segment(first), np.array(BASE_HALF)) - CAPSULE_RADIUS)
                self.pair_names.append(label + "base")
            else:
                dist.append(segment_segment(*segment(first), *segment(second))
                            - 2 * CAPSULE_RADIUS)
                self.pair_names.append(label + f"{arm_names[second[0]]}{second[1]}")
        return ca.Function("clearance", [theta], [ca.vertcat(*dist)])

    def _expressions(self, x: ca.MX, tf: ca.MX) -> tuple[ca.MX, ca.MX, ca.MX]:
        opts, sc, bz = self.options, self.scenario, self.bezier
        p = bz.control_points(x)
        att = self.rollout_model.attitude(p)
        theta_f, quat_f = att["theta"][:, -1], att["quat"][:, -1]
        _, ee_pos, ee_rot = self.rollout_model.poses(theta_f, quat_f, att["r_g"])
        terms: dict[str, ca.MX] = {}
        rows: list[ca.MX] = []  # constrained-formulation task rows
        residuals: list[ca.MX] = []  # penalty-formulation squared normalised errors
        goals = sc.task.frames(self.model, tf)
        if sc.task.moving:
            j_g = self.model.generalized_jacobian(theta_f)
            rate_f = att["dtheta"][:, -1] / tf
            rot_b = quat_to_rotation(quat_f)
        sin_half = math.sin(opts.orientation_tol / 2)
        for a, (arm, goal) in enumerate(zip(self.robot.arms, goals, strict=True)):
            dp = ee_pos[3 * a:3 * a + 3] - goal.pos
            terms[f"e_p_{arm.name}"] = ca.norm_2(dp)
            pos_sq = ca.sumsqr(dp) / opts.position_tol**2
            rows.append(pos_sq - 1)
            residuals.append(pos_sq)
            if sc.orientation:
                rot = ca.reshape(ee_rot[9 * a:9 * a + 9], 3, 3).T
                frob = ca.sumsqr(rot - goal.rot)
                terms[f"e_o_{arm.name}"] = 2 * ca.asin(ca.fmin(1, ca.sqrt(frob / 8)))
                rot_sq = frob / (8 * sin_half**2)
                rows.append(rot_sq - 1)
                residuals.append(rot_sq)
            if sc.task.moving:
                v_e = rot_b @ (j_g[6 * a:6 * a + 3, :] @ rate_f)
                dv = v_e - goal.vel
                terms[f"e_v_{arm.name}"] = ca.norm_2(dv)
                vel_sq = ca.sumsqr(dv) / opts.velocity_tol**2
                rows.append(vel_sq - 1)
                residuals.append(vel_sq)
        quat = att["quat"]
        delta = 2 * ca.atan2(ca.sqrt(ca.sum1(quat[1:, :] ** 2) + ATTITUDE_EPS), quat[0, :])
        terms["phi_int"] = ca.mtimes(delta**2, ca.DM(node_weights(opts.steps)))
        terms["phi_f"] = delta[-1]
        terms["phi_max"] = ca.mmax(delta)
        if sc.reactionless:
            excess = terms["phi_f"] / opts.phi_f_max - 1
            rows.append(excess)
            residuals.append(ca.fmax(excess, 0) ** 2)
        collision: list[ca.MX] = []
        if self.clearance is not None:
            tau = np.linspace(0.0, 1.0, opts.check_times)[1:]  # θ(0) = θ₀ is not a variable
            start = self.clearance(sc.theta0)
            clear = ca.horzcat(start, self.clearance.map(len(tau))(
                ca.mtimes(p, ca.DM(bernstein(opts.degree, tau)))))
            terms["d_min"] = ca.mmin(clear)
            collision.append(ca.vec((opts.d_safe - clear) / CLEARANCE_SCALE))
        nodes, weights = leggauss(opts.degree)
        acc = ca.mtimes(p, ca.DM(derivative_basis(opts.degree, (nodes + 1) / 2, 2)))
        terms["effort"] = ca.mtimes(ca.sum1(acc**2), ca.DM(weights / 2)) / tf**3
        terms["tf"] = tf
        objective = terms[sc.objective]
        if opts.formulation == "constrained":
            f, g = objective, ca.vertcat(*rows, *collision)
        else:
            scale = opts.objective_scale or OBJECTIVE_SCALES[sc.objective]
            f = objective / scale + opts.penalty_weight * sum(residuals)
            g = ca.vertcat(*collision)
        self.term_names = list(terms)
        self.n_task_rows = len(rows) if opts.formulation == "constrained" else 0
        return f, g, ca.vertcat(*terms.values())

    # -- evaluation -----------------------------------------------------------------------------

    @property
    def batched(self) -> BatchedFunction:
        """:attr:`evaluator` (x → F, G, terms; t_f by the time mode, hull rows appended) mapped
        over batches: generated C unless the option ``compiled`` is False."""
        if self._batched is None:
            fn = compile_function(self.evaluator) if self.options.compiled else self.evaluator
            self._batched = BatchedFunction(fn, self.options.threads)
        return self._batched

    def _evaluate_all(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        F, G, T = self.batched(X)
        return F[:, 0], G, T

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        F, G, _ = self._evaluate_all(X)
        return F, G

    def execution_time(self, x: np.ndarray) -> float:
        """t_f of x, s."""
        return float(self.bezier.execution_time(self.check_batch(x, "x"))[0])

    def rollout(self, x: np.ndarray) -> Trajectory:
        """The planned motion of x on the N+1 rollout nodes, with ``d_min`` per node."""
        x = self.check_batch(x, "x")[0]
        p = self.bezier.control_points(x)
        traj = self.rollout_model.trajectory(p, self.execution_time(x))
        clear = self.clearances(traj.theta)
        if clear is None:
            return traj
        return Trajectory(**{**traj.__dict__, "d_min": clear.min(axis=0)})

    def clearances(self, theta: np.ndarray) -> np.ndarray | None:
        """Clearance (m) of every checked capsule pair (rows, in the order of ``pair_names``)
        at each row of joint angles θ (K, n_joints): (n_pairs, K); None without checks."""
        if self.clearance is None:
            return None
        return np.array(self.clearance.map(len(theta))(np.asarray(theta).T))

    def metrics(self, x: np.ndarray, torques: bool = True) -> dict:
        """The table's columns for x (SI units, rad) and ``success`` per SPEC §4.

        Keys: ``objective`` (the physical objective), ``F`` (the formulation's cost),
        ``violation`` (largest G row, 0 if feasible), ``feasible``, per arm ``e_p_<arm>`` (m),
        ``e_o_<arm>`` (rad), ``e_v_<arm>`` (m/s, moving goals), their maxima ``e_p``, ``e_o``,
        ``e_v``, ``phi_int`` (rad²), ``phi_f``, ``phi_max`` (rad), ``d_min`` (m, NaN without
        collision checks), ``tf`` (s), ``effort`` (rad²/s³), ``torque_max`` (N·m, by Pinocchio's
        inverse dynamics along the rollout; skipped with ``torques=False``) and ``success``.
        """
        x = self.check_batch(x, "x")
        F, G, T = self._evaluate_all(x)
        out = {name: float(v) for name, v in zip(self.term_names, T[0], strict=True)}
        out["objective"] = out[self.scenario.objective]
        out["F"] = float(F[0])
        out["violation"] = float(max(0.0, G[0].max(initial=0.0)))
        out["feasible"] = out["violation"] <= SUCCESS["violation"]
        for key in ("e_p", "e_o", "e_v"):
            values = [out[f"{key}_{a.name}"] for a in self.robot.arms if f"{key}_{a.name}" in out]
            if values:
                out[key] = max(values)
        out.setdefault("d_min", float("nan"))
        if torques:
            traj = self.rollout(x[0])
            tau = ref.joint_torques(self.robot, traj.theta, traj.theta_dot, traj.theta_ddot,
                                    self.options.base)
            out["torque_max"] = float(np.abs(tau).max())
        out["success"] = self._success(out, G[0])
        return out

    def _success(self, m: dict, g: np.ndarray) -> bool:
        ok = m["e_p"] <= SUCCESS["position"]
        ok &= m.get("e_o", 0.0) <= SUCCESS["orientation"]
        ok &= m.get("e_v", 0.0) <= SUCCESS["velocity"]
        physical = g[self.n_task_rows:]  # clearances and limit conditions
        ok &= physical.max(initial=0.0) <= SUCCESS["violation"]
        if self.scenario.reactionless:
            ok &= m["phi_f"] / self.options.phi_f_max - 1 <= SUCCESS["violation"]
        return bool(ok)

    # -- NLP view, guesses ----------------------------------------------------------------------

    def nlp(self) -> NLP:
        """The problem as an NLP with exact derivatives (same expressions as ``evaluate``).

        In the ``"rule"`` time mode t_f is a variable when the objective or the task depends on
        it; otherwise it would only be a slack of the velocity and acceleration rows (which the
        rule meets by construction) with no curvature, so the NLP leaves t_f and those rows out
        (x carries no t_f in this mode: the point that ``evaluate`` sees is the same).
        """
        bz = self.bezier
        rule = bz.tf_mode == "rule"
        x, tf = ca.MX.sym("x", self.n_var), ca.MX.sym("tf")
        f, g, _ = self.function(x, tf if rule else bz.execution_time(x))
        hull = bz.hull_conditions(x, tf=tf if rule else None)
        timed = rule and ca.depends_on(ca.vertcat(f, g), tf)
        if rule and not timed:
            hull = hull[[i for i, d in enumerate(ca.which_depends(hull, tf, 1, True)) if not d]]
        terms = ca.Function("nlp_terms", [x, tf], [f / self._objective_scale(),
                                                   ca.vertcat(g, hull)])
        lbz, ubz = self.lower, self.upper
        if not timed:  # f and g do not depend on t_f: pass the rule's, as evaluate does
            return NLP(x, *terms(x, bz.execution_time(x)), lbz, ubz, self.n_var)
        z = ca.MX.sym("z", self.n_var + 1)
        lbz = np.append(lbz, self.options.t_min)
        ubz = np.append(ubz, self.options.tf_bounds[1])
        return NLP(z, *terms(z[: self.n_var], z[self.n_var]), lbz, ubz, self.n_var)

    def _objective_scale(self) -> float:
        """Divisor of the NLP's cost: in the constrained formulation the objective in (1°)²
        (Φ_int in rad² is ~1e-4 where IPOPT's tolerance is 1e-8) or in s; 1 for the penalty
        cost, which is scaled already."""
        if self.options.formulation == "penalty":
            return 1.0
        return self.options.objective_scale or NLP_OBJECTIVE_SCALES[self.scenario.objective]

    def goal_frames(self, tf: float) -> list:
        """Numeric goal frames at time tf (s): (position, rotation, velocity or None) per arm."""
        return [(np.array(f.pos).ravel(), np.array(f.rot),
                 None if f.vel is None else np.array(f.vel).ravel())
                for f in self.scenario.task.frames(self.model, tf)]

    def guess_time(self) -> float:
        """The t_f (s) of guesses: the earliest time (on 21 steps over ``tf_bounds`` for a moving
        goal) at which the straight line to the fixed-base IK of the goals meets the limits."""
        lo, hi = self.options.tf_bounds
        for t in np.linspace(lo, hi, 21) if self.scenario.task.moving else [None]:
            theta = self.fixed_base_ik(lo if t is None else t)[0]
            need = float(self.bezier.tf_rule(self.bezier.control_points(
                self.bezier.straight_line(theta, hi))))
            if t is None:
                return float(np.clip(need, lo, hi))
            if need <= t:
                return float(t)
        return float(hi)

    def fixed_base_ik(self, tf: float | None = None) -> tuple[np.ndarray, dict]:
        """Joint angles that reach the goal frames with the base held at the origin.

        Bounded least squares (scipy, exact Jacobian from CasADi) from θ₀ on the position error
        and R − R* (whose only zero is R = R*); goals of a moving target are taken at ``tf``
        (default :meth:`guess_time`). Returns θ (rad) and the remaining ``e_p`` (m) and ``e_o``
        (rad) of the worst arm.
        """
        tf = self.guess_time() if tf is None else tf
        theta = ca.SX.sym("theta", self.model.n)
        e = self.model.expressions(theta, ca.SX.sym("rate", self.model.n))
        goals = self.goal_frames(tf)
        res = []
        for a, (pos, rot, _) in enumerate(goals):
            res.append(e["ee_pos"][a] - pos)
            if self.scenario.orientation:
                res.append(ca.vec(e["ee_rot"][a] - rot) / 2)
        r = ca.vertcat(*res)
        fun = ca.Function("ik", [theta], [r, ca.jacobian(r, theta)])
        sol = least_squares(lambda t: np.array(fun(t)[0]).ravel(),
                            self.scenario.theta0, jac=lambda t: np.array(fun(t)[1]),
                            bounds=(self.robot.lower, self.robot.upper), xtol=1e-15,
                            ftol=1e-15, gtol=1e-15, max_nfev=1000)
        pos, rot = (np.array(a) for a in self.model.ee_poses(sol.x))
        e_p = max(np.linalg.norm(pos[:, a] - g[0]) for a, g in enumerate(goals))
        e_o = max(2 * math.asin(min(1.0, np.linalg.norm(rot[:, 3 * a:3 * a + 3] - g[1])
                                    / math.sqrt(8))) for a, g in enumerate(goals))
        return sol.x, {"e_p": float(e_p), "e_o": float(e_o) if self.scenario.orientation
                       else 0.0}

    def straight_guess(self, theta_f: np.ndarray, tf: float | None = None) -> np.ndarray:
        """x of the rest-to-rest straight line to ``theta_f`` (with t_f = ``tf``, default
        :meth:`guess_time`, when t_f is a variable)."""
        if self.bezier.tf_mode == "variable" and tf is None:
            tf = self.guess_time()
        return self.bezier.straight_line(theta_f, tf)

    def default_guess(self) -> np.ndarray:
        """SPEC §6: θ_f from the fixed-base IK of the goals at :meth:`guess_time`, interior
        points on the straight line."""
        tf = self.guess_time()
        return self.straight_guess(self.fixed_base_ik(tf)[0], tf)


def node_weights(steps: int) -> np.ndarray:
    """Quadrature weights on the N+1 equally spaced nodes of [0, 1]: Simpson for even N,
    trapezoid otherwise."""
    h = 1.0 / steps
    if steps % 2 == 0:
        w = np.ones(steps + 1)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        return w * h / 3.0
    w = np.full(steps + 1, h)
    w[[0, -1]] = h / 2
    return w
