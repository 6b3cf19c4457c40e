"""Scenario problems (model §4, §8): a statement, transcribed, as a :class:`Problem`.

:class:`ScenarioProblem` joins the three parts of a trajectory problem: the statement
(:class:`~problems.statement.Scenario`: robot, initial state, task, objective, geometry), its
transcription (:class:`~problems.transcription.BezierShooting`: Bézier single shooting → CasADi
expressions) and the views the solvers use — the batched, compiled ``evaluate`` the swarm calls
and the NLP with exact derivatives that IPOPT solves, both from the same expressions. For a
solution x, :meth:`ScenarioProblem.analyse` gives the motion, clearances, torques and metrics at
once (:mod:`problems.analysis`); the default guess comes from a fixed-base inverse kinematics.
"""

from __future__ import annotations

import math
import threading

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from problems.analysis import Analysis, succeeded, task_metrics
from problems.options import Options, make_options
from problems.problem import NLP, Problem
from problems.robots import load
from problems.statement import Scenario
from problems.target import motion_vector
from problems.transcription import BezierShooting
from trajopt import codegen
from trajopt.batch import BatchedFunction
from trajopt.codegen import DERIVATIVE_FLAGS, compile_function
from trajopt.dynamics import joint_torques
from trajopt.trajectory import Trajectory


class ScenarioProblem(Problem):
    """A scenario as a :class:`~problems.problem.Problem` with rollout, analysis and NLP view.

    Args:
        scenario: the statement.
        **options: see :class:`problems.options.Options`.

    Attributes:
        scenario, options, robot: the statement, the checked options, the robot.
        transcription: the :class:`~problems.transcription.BezierShooting` of the statement;
            its ``model``, ``bezier``, ``rollout_model``, ``clearance``, ``pair_names``,
            ``function`` and ``evaluator`` are also attributes of the problem.
        parameters: the task's numbers, the last input p of ``function`` and ``evaluator``
            (:class:`~problems.parameters.Parameters`): a problem of the same structure runs
            the same compiled code.
    """

    def __init__(self, scenario: Scenario, **options) -> None:
        self.scenario = scenario
        self.options: Options = make_options(scenario.defaults, options)
        self.name = scenario.name if self.options.base == "floating" \
            else f"{scenario.name}[fixed]"
        self.robot = load(scenario.robot) if isinstance(scenario.robot, str) else scenario.robot
        tr = self.transcription = BezierShooting(scenario, self.robot, self.options)
        self.pair_names, self.term_names, self.n_con = tr.pair_names, tr.term_names, tr.n_con
        self.lower, self.upper = tr.bezier.lower_bounds, tr.bezier.upper_bounds
        self._batched: BatchedFunction | None = None
        self._batched_jacobian: BatchedFunction | None = None
        self._building = threading.Lock()
        self._iks: dict[float, tuple[np.ndarray, dict]] = {}

    # -- evaluation -----------------------------------------------------------------------------

    @property
    def batched(self) -> BatchedFunction:
        """:attr:`evaluator` ((x, p) → F, G, terms; t_f by the time mode, hull rows appended)
        mapped over batches: generated C with the kernels on SIMD lanes
        (:meth:`~problems.transcription.BezierShooting.lane_evaluator`) unless the option
        ``compiled`` is False."""
        with self._building:
            if self._batched is None:
                self._batched = self._build_batched()
        return self._batched

    def _build_batched(self) -> BatchedFunction:
        fn = self.transcription.evaluator
        if self.options.compiled and codegen.find_compiler() is not None:
            with codegen.CASADI_LOCK:  # a CasADi build
                lanes = self.transcription.lane_evaluator()
            fn = compile_function(lanes, fallback=fn)
        if self.options.compiled and fn is self.transcription.evaluator:  # no compiler or lanes:
            fn = compile_function(fn)  # CasADi's kernels, or the VM with a warning
        return BatchedFunction(fn, self.options.threads)

    def compile(self, wait: bool = True) -> None:
        """Build (or load from the cache) the compiled ``evaluate`` now. With ``wait=False``
        in a background thread, so that another library (IPOPT's derivatives) builds beside it
        on a second core; the first ``evaluate`` waits for it, and a build error is raised
        there."""
        if wait:
            self.batched  # noqa: B018 (built on first access)
        elif self._batched is None and not self._building.locked():
            threading.Thread(target=self._compile_in_background, daemon=True,
                             name=f"compile {self.name}").start()

    def _compile_in_background(self) -> None:
        try:
            self.batched  # noqa: B018 (built on first access)
        except Exception:  # noqa: BLE001 (evaluate builds again, and raises it)
            pass

    def batch_inputs(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The inputs of :attr:`batched` for the batch X (m, n_var): X and the task's numbers
        p as one row, which every point shares."""
        return X, self.transcription.parameters.values[None, :]

    def evaluate_all(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """F (m,), G (m, n_con) and the terms (m, len(term_names); e_p in m, Φ_int in rad², ...)
        of X (m, n_var) in one batched call: the numbers of :meth:`evaluate` and
        :meth:`metrics`."""
        return self._evaluate_with_terms(self.check_batch(X))

    def _evaluate_with_terms(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        F, G, T = self.batched(*self.batch_inputs(X))
        return F[:, 0], G, T

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        F, G, _ = self._evaluate_with_terms(X)
        return F, G

    has_jacobian = True

    def jacobian(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact ∂F/∂x (m, n_var) and ∂G/∂x (m, n_con, n_var) at X (m, n_var), from the same
        expressions as ``evaluate``, mapped over the batch (generated C, built once and cached
        like the evaluator, unless the option ``compiled`` is False). A solver's budget charges
        each row :attr:`jacobian_cost` = n_var + 1 evaluations, the price of the forward
        differences it replaces (its wall time is 1.5 times that on ``single_arm_reach``)."""
        X = self.check_batch(X)
        if self._batched_jacobian is None:
            fn = self.transcription.jacobian_function()
            fn = compile_function(fn, DERIVATIVE_FLAGS) if self.options.compiled else fn
            self._batched_jacobian = BatchedFunction(fn, self.options.threads)
        dF, dG = self._batched_jacobian(*self.batch_inputs(X))
        return dF, dG.reshape(len(X), self.n_var, self.n_con).transpose(0, 2, 1)

    def nlp(self) -> NLP:
        """The problem as an NLP with exact derivatives (same expressions as ``evaluate``)."""
        return self.transcription.nlp()

    def execution_time(self, x: np.ndarray) -> float:
        """t_f of x, s."""
        return float(self.transcription.bezier.execution_time(self.check_point(x, "x")[None, :])[0])

    # -- a solution: motion, analysis -----------------------------------------------------------

    def rollout(self, x: np.ndarray) -> Trajectory:
        """The planned motion of x on the rollout samples, with ``d_min`` per sample."""
        return self._motion(self.check_point(x, "x", in_box=True))[0]

    def _motion(self, x: np.ndarray) -> tuple[Trajectory, np.ndarray | None]:
        p = self.transcription.bezier.control_points(x)
        traj = self.transcription.rollout_model.trajectory(p, self.execution_time(x))
        clear = self.clearances(traj.theta)
        if clear is None:
            return traj, None
        return Trajectory(**{**traj.__dict__, "d_min": clear.min(axis=0)}), clear

    def clearances(self, theta: np.ndarray) -> np.ndarray | None:
        """Clearance (m) of every checked capsule pair (rows, in the order of ``pair_names``)
        at each row of joint angles θ (K, n_joints): (n_pairs, K); None without checks."""
        if self.transcription.clearance is None:
            return None
        return np.array(self.transcription.clearance.map(len(theta))(np.asarray(theta).T))

    def target_clearances(self, traj: Trajectory) -> np.ndarray | None:
        """Clearance (m) of every checked capsule from every checked box of the target (rows,
        in the order of ``transcription.obstacles.names``) at each sample of the motion
        ``traj``: (rows, K), the approach corridor included; None without such boxes."""
        obstacles = self.transcription.obstacles
        if obstacles is None:
            return None
        model, k = self.transcription.model, len(traj.t)
        r_g = np.array(model.system_com(traj.theta[0])).ravel()  # base at the origin at t = 0
        motion = np.array(motion_vector(self.scenario.task.numbers(model))).ravel()
        out = obstacles.kernel.map(k)(traj.theta.T, traj.base_quat.T, np.tile(r_g, (k, 1)).T,
                                      traj.t[None, :], np.tile(motion, (k, 1)).T)
        return np.array(out)

    def metrics(self, x: np.ndarray, torques: bool = True) -> dict:
        """The table's columns for x (SI units, rad) and ``success`` per model §4.

        Keys: ``objective`` (the physical objective), ``F`` (the formulation's cost),
        ``violation`` (largest G row, 0 if feasible), ``feasible``, per arm ``e_p_<arm>`` (m),
        ``e_o_<arm>`` (rad), ``e_v_<arm>`` (m/s, moving goals), their maxima ``e_p``, ``e_o``,
        ``e_v``, ``phi_int`` (rad²), ``phi_f``, ``phi_max`` (rad), ``d_min`` (m, NaN without
        collision checks), ``tf`` (s), ``effort`` (rad²/s³), ``torque_max`` (N·m, by Pinocchio's
        inverse dynamics along the rollout; skipped with ``torques=False``) and ``success``.
        x must be one point in the box [lower, upper] (else a ValueError: outside it, t_f or
        the joint positions leave their bounds and the plan is not defined).
        """
        return self.analyse(x, motion=torques).metrics

    def succeeded(self, x: np.ndarray) -> bool:
        """model §4 success of x (``metrics(x)["success"]``): what solvers report as success."""
        return self.metrics(x, torques=False)["success"]

    def analyse(self, x: np.ndarray, motion: bool = True) -> Analysis:
        """The metrics of x and, with ``motion``, its trajectory, clearances at every node and
        joint torques (one rollout, one inverse-dynamics pass); x as for :meth:`metrics`."""
        x = self.check_point(x, "x", in_box=True)[None, :]
        F, G, T = self._evaluate_with_terms(x)
        out = task_metrics(self.term_names, [a.name for a in self.robot.arms],
                           self.scenario.objective, F[0], G[0], T[0])
        traj = clear = tau = None
        if motion:
            traj, clear = self._motion(x[0])
            tau = joint_torques(self.robot, traj.theta, traj.theta_dot, traj.theta_ddot,
                                self.options.base)
            out["torque_max"] = float(np.abs(tau).max())
        out["success"] = succeeded(out, G[0][self.transcription.n_task_rows:],
                                   self.options.phi_f_max if self.scenario.reactionless else None)
        return Analysis(out, traj, clear, tau)

    # -- guesses --------------------------------------------------------------------------------

    def goal_frames(self, tf: float) -> list:
        """Numeric goal frames at time tf (s): (position, rotation, velocity or None) per arm."""
        return [(np.array(f.pos).ravel(), np.array(f.rot),
                 None if f.vel is None else np.array(f.vel).ravel())
                for f in self.scenario.task.frames(self.transcription.model, tf)]

    def guess_time(self) -> float:
        """The t_f (s) of guesses: the earliest time (on 21 steps over ``tf_bounds`` for a moving
        goal) at which the straight line to the fixed-base IK of the goals meets the limits."""
        lo, hi = self.options.tf_bounds
        for t in np.linspace(lo, hi, 21) if self.scenario.task.moving else [None]:
            theta = self.fixed_base_ik(lo if t is None else t)[0]
            bz = self.transcription.bezier
            need = float(bz.tf_rule(bz.control_points(bz.straight_line(theta, hi))))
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
        (rad) of the worst arm, and under ``"arms"`` per arm name its (e_p, e_o) and the joints
        that ended on a limit. Computed once per ``tf``.
        """
        tf = self.guess_time() if tf is None else tf
        with codegen.CASADI_LOCK:  # a CasADi build, and the cache filled once
            if tf not in self._iks:
                self._iks[tf] = self._fixed_base_ik(tf)
            theta, info = self._iks[tf]
        return theta.copy(), dict(info)

    def _fixed_base_ik(self, tf: float) -> tuple[np.ndarray, dict]:
        model = self.transcription.model
        theta = ca.SX.sym("theta", model.n)
        e = model.expressions(theta, ca.SX.sym("rate", model.n))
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
        pos, rot = (np.array(a) for a in self.transcription.model.ee_poses(sol.x))
        arms = {}
        for a, (arm, goal) in enumerate(zip(self.robot.arms, goals, strict=True)):
            e_o = 2 * math.asin(min(1.0, np.linalg.norm(rot[:, 3 * a:3 * a + 3] - goal[1])
                                    / math.sqrt(8))) if self.scenario.orientation else 0.0
            ends = [self.robot.joint_names[j] for j in arm.joints
                    if min(sol.x[j] - self.robot.lower[j], self.robot.upper[j] - sol.x[j]) < 1e-9]
            arms[arm.name] = {"e_p": float(np.linalg.norm(pos[:, a] - goal[0])),
                              "e_o": float(e_o), "at_limit": ends}
        return sol.x, {"e_p": max(v["e_p"] for v in arms.values()),
                       "e_o": max(v["e_o"] for v in arms.values()), "arms": arms}

    def straight_guess(self, theta_f: np.ndarray, tf: float | None = None) -> np.ndarray:
        """x of the rest-to-rest straight line to ``theta_f`` (with t_f = ``tf``, default
        :meth:`guess_time`, when t_f is a variable)."""
        if self.transcription.bezier.tf_mode == "variable" and tf is None:
            tf = self.guess_time()
        return self.transcription.bezier.straight_line(theta_f, tf)

    def default_guess(self) -> np.ndarray:
        """model §6: θ_f from the fixed-base IK of the goals at :meth:`guess_time`, interior
        points on the straight line; clipped to the box (a θ0 on a joint limit puts the
        line's first control points a rounding error outside it)."""
        tf = self.guess_time()
        return np.clip(self.straight_guess(self.fixed_base_ik(tf)[0], tf), self.lower,
                       self.upper)
