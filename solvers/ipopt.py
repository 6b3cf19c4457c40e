"""IPOPT through CasADi on a problem's NLP view, with its exact derivatives (model §6).

Needs a problem with an NLP view (``Problem.nlp()``; every scenario has one): the same CasADi
expressions that the swarm evaluates, differentiated exactly (the Lagrangian Hessian, by
default, made positive definite: the ``hessian`` option). Modes: from the problem's default
guess, from a given x0 (warm start), or multistart from M random points. IPOPT's return status,
iteration count and time are reported as they are; a failed solve is never dressed up as a
success.
"""

from __future__ import annotations

import contextlib
import io
import json
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, fields
from typing import Any

import casadi as ca
import numpy as np

from problems.derivatives import HessianParts
from problems.problem import NLP, Problem
from solvers import parallel_derivatives
from solvers.feasibility import best_index, violation
from solvers.modified_hessian import ModifiedHessian
from solvers.result import Result, judge
from trajopt import checks as opt
from trajopt import schur, symmetric
from trajopt.codegen import (
    CASADI_LOCK,
    DERIVATIVE_FLAGS,
    HESSIAN_FLAGS,
    compile_functions,
    compile_side_by_side,
)


@dataclass(frozen=True)
class IpoptOptions:
    """The options of :class:`Ipopt`, checked when made (errors name the option and the value);
    docs/solvers.md has their reference, :class:`Ipopt` their meaning."""

    hessian: str = "modified"
    max_iterations: int = 500
    tol: float = 1e-4
    constr_viol_tol: float = 1e-8
    max_time: float | None = None
    multistart: int = 1
    spread: float = 0.1
    feasibility_tol: float = 1e-6
    print_level: int = 0
    compiled: bool = True
    linear_solver: str = "schur"
    ipopt_options: dict | None = None

    @classmethod
    def of(cls, **given) -> IpoptOptions:
        """The defaults updated by ``given``; an unknown name is a ValueError that lists the
        valid ones."""
        return cls(**opt.merge("Ipopt", DEFAULTS, given))

    def __post_init__(self) -> None:
        opt.choice("hessian", self.hessian, HESSIANS)
        opt.integer("max_iterations", self.max_iterations, 1)
        opt.number("tol", self.tol)
        opt.number("constr_viol_tol", self.constr_viol_tol)
        opt.number("max_time", self.max_time, optional=True)
        opt.integer("multistart", self.multistart, 1)
        opt.number("spread", self.spread)
        opt.number("feasibility_tol", self.feasibility_tol, strict=False)
        opt.integer("print_level", self.print_level, 0)
        opt.boolean("compiled", self.compiled)
        opt.choice("linear_solver", self.linear_solver, LINEAR_SOLVERS)
        if self.ipopt_options is not None and not isinstance(self.ipopt_options, dict):
            raise ValueError(f"option ipopt_options must be a dict, got {self.ipopt_options!r}")
        if self.ipopt_options:
            check_ipopt_options(self.ipopt_options)


HESSIANS = ("exact", "modified", "limited-memory")
"""The ``hessian`` option's values: the NLP's Lagrangian Hessian (a scenario's is the exact
Hessian of its approximate attitude rollout, :mod:`problems.derivatives`), the same made
positive definite (:mod:`solvers.modified_hessian`, the default), or IPOPT's quasi-Newton
approximation."""
LINEAR_SOLVERS = ("schur", "mumps")
"""The ``linear_solver`` option's values: :mod:`trajopt.schur` (each constraint row's slack
and multiplier eliminated onto the dense Schur complement of the variables), or IPOPT's
MUMPS."""
DEFAULTS = {f.name: f.default for f in fields(IpoptOptions)}
"""Every option's default, by name."""
DERIVATIVES = (("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"), ("hess_lag", "nlp_hess_l"))
DERIVATIVE_NAMES = tuple(name for _, name in DERIVATIVES)
FUNCTIONS = ("nlp_f", "nlp_g")
SUCCEEDED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class SharedSolvers:
    """IPOPT's nlpsol Functions (or what they are built of) by NLP structure and settings, in
    this process: a new task of a structure solved before (other goals, another start) takes
    the solver built for it and generates, compiles and loads nothing. The key is
    :attr:`~problems.problem.NLP.structure` (a digest of the graphs the code is generated from,
    so as exact as the code itself) with the solver's settings. Solves take turns under
    :data:`CASADI_LOCK`, so problems can share one nlpsol. The ``size`` last used are kept."""

    def __init__(self, size: int = 16) -> None:
        self.size = size
        self._solvers: OrderedDict[tuple, Any] = OrderedDict()
        self._lock = threading.Lock()

    def find(self, key: tuple) -> Any:
        """The solver kept for ``key``, or None."""
        with self._lock:
            if key in self._solvers:
                self._solvers.move_to_end(key)
            return self._solvers.get(key)

    def keep(self, key: tuple, solver: Any) -> Any:
        """Keep ``solver`` for ``key`` unless one is kept already, and return the kept one.
        Nothing is held while a solver builds (a sweep prepares under :data:`CASADI_LOCK`,
        which building takes): two threads that need a new key at once both build it (the disk
        cache compiles it once), and the first to keep it gives every caller its solver."""
        with self._lock:
            solver = self._solvers.setdefault(key, solver)
            self._solvers.move_to_end(key)
            while len(self._solvers) > self.size:
                self._solvers.popitem(last=False)
        return solver


SHARED = SharedSolvers()
"""The process's :class:`SharedSolvers`, which every :class:`Ipopt` uses."""
COMPILED = SharedSolvers()
"""The process's f and g with the derivatives IPOPT calls, as compiled (and loaded) for an NLP
structure, by structure, ``compiled`` and whether the Hessian is among them: an :class:`Ipopt`
of another ``hessian`` (a Hybrid's exact one beside the default modified one) takes them and
builds only its nlpsol."""


class Ipopt:
    """IPOPT with the NLP's exact derivatives, from the default guess, a given x0 or multistart.

    ``Ipopt(**options).solve(problem, x0=None, seed=None)``.

    Options (defaults in brackets): hessian [``"modified"``, the NLP's own Lagrangian Hessian
    (a scenario's: that of its approximate attitude rollout; the gradient and Jacobian are
    exact) with its eigenvalues replaced by their absolute values, positive definite
    (:mod:`solvers.modified_hessian`: IPOPT factorises once per iteration and takes fewer
    iterations from the default guess, to other local optima at times); ``"exact"``: that
    Lagrangian Hessian with IPOPT's own inertia correction (the paper's comparison runs it);
    or ``"limited-memory"``];
    max_iterations [500] per start; tol [1e-4] (IPOPT's scaled NLP error: dual infeasibility
    in units of the NLP's cost, (1°)² or s, per unit of x); constr_viol_tol [1e-8] (the
    constraint rows, unscaled); max_time [None] (s, per
    start); multistart [1] (M starts: the given x0 or the default guess first, then random
    points drawn with the seed); spread [0.1] (the random starts: the first start plus uniform
    offsets within ± spread × half the box's width per variable, clipped to the box; 2 covers
    the whole box); feasibility_tol [1e-6] (for the result's ``feasible``);
    print_level [0]; compiled [True] (f and g, and the gradient, constraint Jacobian and
    Lagrangian Hessian that IPOPT calls, the problem's own where its NLP has them (a
    scenario's, by the chain rule through its kernels: :mod:`problems.derivatives`), are
    generated as C into libraries that gcc builds side by side (the Hessian's terms a
    library each, its kernels' curvature at -Og, the rest at -O1), once per robot and
    structure of the task, and cached on disk: the task's numbers are its parameters, so a
    new goal compiles nothing; in one process the nlpsol of one structure and settings is
    shared (:data:`SHARED`), so a new goal generates no code either);
    linear_solver [``"schur"``: :mod:`trajopt.schur`, which eliminates each constraint row's
    slack and multiplier exactly and factorises the dense Schur complement of the variables,
    for NLPs whose rows are dense in few variables (a scenario's), built by gcc like the
    derivatives; ``"mumps"``: IPOPT's own, for NLPs with many variables and sparse rows, or
    a machine without a C compiler];
    ipopt_options [None] (more IPOPT options, passed through).
    """

    name = "ipopt"

    def __init__(self, **options) -> None:
        self.options = IpoptOptions.of(**options)
        self._solvers: dict[int, tuple] = {}
        self._lock = threading.Lock()

    def prepare(self, problem: Problem) -> None:
        """Build ``problem``'s NLP solver now (its derivatives compiled, or loaded from the
        cache; or the one of its structure this process has: :data:`SHARED`), as the first
        :meth:`solve` would: a problem IPOPT cannot take fails here, and
        parallel runs do not compile the same code twice. The problem's own compiled code
        (what ``evaluate`` runs, needed at the end of a solve) builds beside it, in the
        background."""
        self.nlpsol(problem)

    def nlpsol(self, problem: Problem) -> tuple:
        """(the problem's :class:`~problems.problem.NLP`, IPOPT's ``nlpsol`` Function with this
        solver's options and compiled derivatives), built once per problem object: for calling
        IPOPT directly, or its derivative Functions (``get_function``)."""
        key = id(problem)
        with self._lock:
            if key not in self._solvers:
                problem.compile(wait=False)
                self._solvers[key] = self._build(problem, key)
        return self._solvers[key][1:]

    def _build(self, problem: Problem, key: int) -> tuple:
        """(problem, its NLP, the nlpsol): the problem is kept so that its id stays its own.
        CasADi builds under its lock; gcc runs without it."""
        o = self.options
        # bound_relax_factor 0: IPOPT's default relaxes bounds by 1e-8, and the final point,
        # put back on them, then missed squared task rows by up to 1e-5
        # the adaptive barrier, capped at 1e-3: the monotone one spent ~90 iterations of
        # dual_arm_reach at μ = 0.1, where ~800 barrier terms outweigh a cost of ~1 (1°)²;
        # uncapped, the adaptive μ rose to 3 on dual_arm_reactionless (166 iterations, 55
        # capped). tol 1e-4: dual_arm_reach ends in a flat valley of Φ_int ≈ 0, where the
        # iteration count at a tighter tol follows round-off (at 1e-5: 71 iterations, and 103
        # after a rewrite of the kernels that changed only rounding; at 1e-4: 71, Φ_int
        # 3.4e-6 (1°)² against 1.7e-6)
        ipopt = {"max_iter": o.max_iterations, "tol": o.tol,
                 "constr_viol_tol": o.constr_viol_tol, "print_level": o.print_level,
                 "hessian_approximation": "limited-memory" if o.hessian == "limited-memory"
                 else "exact", "bound_relax_factor": 0.0,
                 "mu_strategy": "adaptive", "mu_max": 1e-3, "sb": "yes"}
        if o.max_time is not None:
            ipopt["max_wall_time"] = float(o.max_time)
        if o.linear_solver == "schur":
            try:
                ipopt.update(schur.ipopt_options())
            except RuntimeError as e:
                raise RuntimeError(f"{e}; Ipopt(linear_solver='mumps') needs no compiler"
                                   ) from e
        else:
            # MUMPS unscaled: scaling these KKT systems (a few dense columns against hundreds
            # of clearance rows) cost more than the factorisations it eased, with the same or
            # fewer iterations on the bundled tasks
            ipopt.update({"mumps_permuting_scaling": 0, "mumps_scaling": 0})
        ipopt.update(o.ipopt_options or {})
        # the task's numbers are the parameters p: NLPs of one structure share their code,
        # and in one process their nlpsol (SHARED)
        settings = {"ipopt": ipopt, "print_time": False, "error_on_fail": False}
        if o.hessian == "modified":
            symmetric.prepare()  # its gcc run now, not inside the first solve (under the lock)
        with CASADI_LOCK:
            nlp = problem.nlp()
        shared = (nlp.structure, o.hessian, o.compiled,
                  json.dumps(settings, sort_keys=True, default=repr))
        solver = SHARED.find(shared) if nlp.structure else None
        if solver is None:
            solver, complete = self._nlpsol(nlp, settings, key)
            if nlp.structure and complete:  # one left on the VM by a failed build is not
                solver = SHARED.keep(shared, solver)  # kept: the next task tries again
        return problem, nlp, solver

    def _nlpsol(self, nlp: NLP, settings: dict, key: int) -> tuple[ca.Function, bool]:
        """IPOPT's nlpsol of ``nlp`` with ``settings``, its derivatives compiled (or loaded
        from the disk cache) as the options say; and whether they are (False when a build fell
        back to CasADi's virtual machine)."""
        o = self.options
        needed = [(option, name) for option, name in DERIVATIVES
                  if option != "hess_lag" or o.hessian != "limited-memory"]
        names = [option for option, _ in needed]
        shared = (nlp.structure, o.compiled, tuple(names))
        found = COMPILED.find(shared) if nlp.structure else None
        if found is None:
            found = self._functions(nlp, settings, key, needed)
            if nlp.structure and found[1]:
                found = COMPILED.keep(shared, found)
        functions, complete = list(found[0]), found[1]
        if o.hessian == "modified":
            with CASADI_LOCK:
                functions[-1] = ModifiedHessian(f"nlp_hess_modified_{key}", functions[-1])
        # f and g compiled as well (IPOPT calls them at every trial point): CasADi cannot
        # differentiate a compiled oracle, and with every derivative given it has no need
        # to, but for the multipliers of p (lam_p), which no one here reads
        compiled = dict(zip(names, functions[1:], strict=True))
        with CASADI_LOCK:
            return ca.nlpsol(f"ipopt_{key}", "ipopt", functions[0],
                             {**settings, **compiled, "no_nlp_grad": True,
                              "calc_lam_p": False}), complete

    def _functions(self, nlp: NLP, settings: dict, key: int, needed: list[tuple[str, str]]
                   ) -> tuple[list[ca.Function], bool]:
        """f and g, then the ``needed`` derivatives, compiled (or loaded from the disk cache)
        as the options say, and whether they all are."""
        with CASADI_LOCK:
            # CasADi's own derivatives (of an NLP without its own) one direction per sweep:
            # four directions through the whole graph made 9 MB of Hessian code, minutes of gcc
            oracle = ca.Function("nlp", [nlp.z, nlp.p], [nlp.f, nlp.g], ["x", "p"],
                                 ["f", "g"], {"max_num_dir": 1})
            # the problem's own exact derivatives where it has them (cheaper than CasADi's
            # differentiation of f and g), else CasADi's
            own = nlp.derivatives or {}
            if any(option not in own for option, _ in needed):
                casadis = ca.nlpsol(f"ipopt_{key}", "ipopt", oracle, settings)
            derivatives = [own[option] if option in own else casadis.get_function(name)
                           for option, name in needed]
        names = [option for option, _ in needed]
        parts = nlp.hessian_parts if "hess_lag" in names and "hess_lag" in own else None
        functions = [oracle, *derivatives]
        if not self.options.compiled:
            return functions, True
        return _compiled(functions, "hess_lag" in names, parts)

    def solve(self, problem: Problem, *, x0: np.ndarray | None = None,
              seed: int | None = None) -> Result:
        """Minimise ``problem`` from x0 (default: the problem's default guess), then from
        ``multistart − 1`` random points; returns the best start by Deb's rules."""
        start = time.perf_counter()
        seed = opt.seed(seed)
        if x0 is not None:
            x0 = problem.check_point(x0, "x0")
        nlp, solver = self.nlpsol(problem)
        if x0 is None:
            x0 = problem.default_guess()
        if x0 is None:  # a problem without a guess of its own: the centre of the box
            x0 = (problem.lower + problem.upper) / 2
        starts = [problem.check_point(x0, "x0")]
        rng = np.random.default_rng(seed)
        # near the first start: from uniform points over the box, IPOPT was still far from
        # feasible after 80 iterations of dual_arm_reach, and had run into its 1000-iteration cap
        offsets = rng.uniform(-1.0, 1.0, size=(self.options.multistart - 1, problem.n_var))
        half = self.options.spread * (problem.upper - problem.lower) / 2
        starts += list(np.clip(starts[0] + offsets * half, problem.lower, problem.upper))
        runs = [self._run(problem, nlp, solver, x) for x in starts]
        i = best_index([r["f"] for r in runs], [r["violation"] for r in runs])
        best = runs[i]
        feasible = best["violation"] == 0
        nfev = sum(r["nfev"] for r in runs)
        return Result(
            x=best["x"], f=best["f"], violation=best["violation"], feasible=feasible,
            success=judge(problem, best["x"], feasible, best["status"] in SUCCEEDED),
            status=best["status"],
            message=f"IPOPT: {best['status']} after {best['iterations']} iterations"
            + ("" if feasible else f"; infeasible (violation {best['violation']:.3g})"),
            nit=sum(r["iterations"] for r in runs), nfev=nfev,
            wall_time=time.perf_counter() - start, seed=seed, solver=self.name,
            history={"f": best["trace_f"], "inf_pr": best["trace_inf_pr"]},
            info={"starts": [{k: r[k] for k in ("status", "iterations", "f", "violation",
                                                 "time", "function_time", "derivative_time")}
                             for r in runs],
                  "best_start": i})

    def _run(self, problem: Problem, nlp, solver, x0: np.ndarray) -> dict:
        tf = problem.execution_time(x0)
        z0 = np.clip(nlp.to_z(x0, tf), nlp.lbz, nlp.ubz)
        t = time.perf_counter()
        # solves take turns: IPOPT's MUMPS segfaults when two threads solve at once, and
        # stats() reads the last call's memory
        with CASADI_LOCK, parallel_derivatives.threads(nlp.threads):
            sol = solver(x0=z0, p=nlp.p_value, lbx=nlp.lbz, ubx=nlp.ubz, lbg=-np.inf, ubg=0.0)
            stats = solver.stats()
        trace = stats.get("iterations", {})
        x = np.clip(nlp.from_z(np.array(sol["x"]).ravel()), problem.lower, problem.upper)
        F, G = problem.evaluate(x)
        v = float(violation(G, tol=self.options.feasibility_tol)[0])
        calls = sum(int(stats.get(f"n_call_{k}", 0)) for k in (*FUNCTIONS, *DERIVATIVE_NAMES))
        return {"x": x, "f": float(F[0]), "violation": v, "status": stats["return_status"],
                "iterations": int(stats.get("iter_count", 0)), "nfev": calls,
                "time": time.perf_counter() - t,
                "function_time": sum(stats.get(f"t_wall_{k}", 0.0) for k in FUNCTIONS),
                "derivative_time": sum(stats.get(f"t_wall_{k}", 0.0) for k in DERIVATIVE_NAMES),
                "trace_f": np.asarray(trace.get("obj", []), dtype=float),
                "trace_inf_pr": np.asarray(trace.get("inf_pr", []), dtype=float)}


def _compiled(functions: list[ca.Function], hessian: bool,
              parts: HessianParts | None = None) -> tuple[list[ca.Function], bool]:
    """The NLP's Functions (f and g, the gradient, the Jacobian, ...) compiled at
    :data:`DERIVATIVE_FLAGS`; with ``hessian`` the last is the Hessian, the larger part of the
    code, which builds at :data:`HESSIAN_FLAGS` beside the others' library (the kernels they
    share are compiled twice, for a shorter wait on a new robot): in a library per term when
    its ``parts`` are known (its lifted values then build in the Jacobian's library, and
    Tᵀ∇²L̃T at :data:`DERIVATIVE_FLAGS`). Also whether every library built and
    loaded (a failed one leaves its Functions on the VM, with a warning)."""
    def complete(groups: list[list[ca.Function]]) -> bool:
        return all(fn.is_a("External") for group in groups for fn in group)

    if not hessian:
        built = compile_functions(functions, DERIVATIVE_FLAGS)
        return built, complete([built])
    if parts is None:
        last, first = compile_side_by_side([(functions[-1:], HESSIAN_FLAGS),
                                            (functions[:-1], DERIVATIVE_FLAGS)])
        return first + last, complete([first, last])
    # the longest builds first: ω_b's curvature, then the rest; Tᵀ∇²L̃T at the Jacobian's
    # flags, at which it runs a twelfth faster (the kernels' curvature gains nothing)
    k = len(parts.curvatures)
    built = compile_side_by_side(
        [*[([c], HESSIAN_FLAGS) for c in parts.curvatures],
         ([*functions[:-1], parts.lifted], DERIVATIVE_FLAGS), ([parts.along], DERIVATIVE_FLAGS)])
    first, (along,) = built[k], built[k + 1]
    with CASADI_LOCK:
        derived = parallel_derivatives.derivatives(parts, first[1], first[2], first[-1], along,
                                                   [c for (c,) in built[:k]])
    return [first[0], *derived], complete(built)


def check_ipopt_options(options: dict) -> None:
    """Ask IPOPT itself whether it accepts ``options`` (names, types, ranges) by building a
    one-variable nlpsol with them; a ValueError with IPOPT's explanation if not."""
    x = ca.MX.sym("x")
    settings = {"ipopt": {"sb": "yes", "print_level": 0, **options}, "print_time": False}
    printed = io.StringIO()  # IPOPT explains a rejected option on CasADi's (Python's) stdout
    try:
        with contextlib.redirect_stdout(printed):
            ca.nlpsol("ipopt_options_check", "ipopt", {"x": x, "f": x**2}, settings)
    except RuntimeError as error:
        reason = str(error).strip().splitlines()[-1].split(": ", 1)[-1]
        explanation = [line.strip() for line in printed.getvalue().splitlines()
                       if line.startswith("Setting:")]
        raise ValueError(f"option ipopt_options {options!r}: IPOPT rejects it: "
                         + "; ".join([reason, *explanation])) from None
