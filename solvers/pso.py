"""Constrained particle swarm optimisation (model §5) and the additions that make it competitive.

The velocity/position update is a pure function of arrays (:func:`pso_step`); "which point is
better" is :mod:`solvers.feasibility` (Deb's rules, at an ε-level); every problem call goes
through :class:`~solvers.evaluation.Evaluations` (counted, budgeted, archived);
:class:`ConstrainedPSO` holds the loop: batched evaluation of the whole swarm, personal and global
bests, the success-rate inertia weight of Nickabadi et al. (2011), stagnation handling, and —
beyond the paper, each switchable for the ablation — an ε-level schedule, Gauss–Newton repair of
infeasible particles, an SQP local search from the best point, and restarts.

``ConstrainedPSO.paper()`` (or ``preset="paper"``) is model §5 exactly, without the additions.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np
from threadpoolctl import threadpool_limits

from problems.problem import Problem
from solvers.evaluation import BudgetExhausted, Evaluations
from solvers.feasibility import best_index, better, worst_index
from solvers.local import polish, repair
from solvers.result import UNFINISHED, Result, judge
from trajopt import checks as opt


@dataclass(frozen=True)
class PSOOptions:
    """The options of :class:`ConstrainedPSO`, checked when made (errors name the option and
    the value); docs/solvers.md has their reference, :class:`ConstrainedPSO` their meaning.
    ``PSOOptions.of(**given)`` applies the preset and the budget rule."""

    preset: str = "default"
    swarm_size: int = 40
    max_iterations: int | None = None
    max_evaluations: int | None = None
    max_time: float | None = None
    c1: float = 1.49445
    c2: float = 1.49445
    w_min: float = 0.4
    w_max: float = 0.9
    v_max: float = 0.2
    constraint_handling: str = "feasibility"
    penalty_factor: float = 1e6
    stagnation_window: int = 20
    reseed_share: float = 0.2
    mutation: bool = True
    adaptive_mutation: bool = True
    mutation_scale: float = 0.1
    boundary: str = "clamp"
    target: float | None = None
    stall_window: int | None = None
    feasibility_tol: float = 1e-6
    improvement_tol: float = 1e-8
    epsilon_control: float = 0.2
    epsilon_exponent: float = 5.0
    repair: bool = True
    repair_probability: float = 0.05
    repair_steps: int = 3
    local_search: bool = True
    local_iterations: int = 100
    local_period: float = 0.2
    restarts: bool = True
    initial_guess: bool = True
    exact_jacobian: bool = False
    constraint_scale: float | np.ndarray | None = None
    initial_swarm: np.ndarray | None = None
    callback: Callable | None = None
    progress: bool = False
    keep_swarm: bool = False

    @classmethod
    def of(cls, **given) -> PSOOptions:
        """The options of ``given`` over the preset's over the defaults; without any budget,
        :data:`DEFAULT_ITERATIONS` iterations."""
        preset = given.get("preset", "default")
        opt.choice("preset", preset, tuple(PRESETS))
        merged = opt.merge("ConstrainedPSO", DEFAULTS, {**PRESETS[preset], **given})
        if all(merged[k] is None for k in BUDGETS):
            merged["max_iterations"] = DEFAULT_ITERATIONS
        return cls(**merged)

    def __post_init__(self) -> None:
        opt.choice("preset", self.preset, tuple(PRESETS))
        opt.integer("swarm_size", self.swarm_size, 2)
        opt.integer("max_iterations", self.max_iterations, 1, optional=True)
        opt.integer("max_evaluations", self.max_evaluations, 1, optional=True)
        if self.max_evaluations is not None and self.max_evaluations < self.swarm_size:
            raise ValueError(f"option max_evaluations ({self.max_evaluations}) is below one "
                             f"swarm evaluation (swarm_size {self.swarm_size})")
        opt.number("max_time", self.max_time, optional=True)
        for name in ("c1", "c2", "penalty_factor", "mutation_scale", "improvement_tol"):
            opt.number(name, getattr(self, name), strict=False)
        opt.number("w_min", self.w_min, strict=False)
        opt.number("w_max", self.w_max, strict=False)
        if self.w_min > self.w_max:
            raise ValueError(f"option w_min ({self.w_min!r}) must not exceed w_max "
                             f"({self.w_max!r})")
        opt.number("v_max", self.v_max, maximum=1.0)
        opt.choice("constraint_handling", self.constraint_handling, ("feasibility", "penalty"))
        opt.choice("boundary", self.boundary, ("clamp", "reflect"))
        opt.integer("stagnation_window", self.stagnation_window, 1)
        opt.number("reseed_share", self.reseed_share, strict=False, maximum=1.0)
        opt.number("target", self.target, minimum=-np.inf, optional=True)
        opt.integer("stall_window", self.stall_window, 1, optional=True)
        opt.number("feasibility_tol", self.feasibility_tol, strict=False)
        opt.number("epsilon_control", self.epsilon_control, strict=False, maximum=1.0)
        opt.number("epsilon_exponent", self.epsilon_exponent, strict=False)
        opt.number("repair_probability", self.repair_probability, strict=False, maximum=1.0)
        opt.integer("repair_steps", self.repair_steps, 1)
        opt.integer("local_iterations", self.local_iterations, 1)
        opt.number("local_period", self.local_period, strict=False, maximum=1.0)
        for name in ("mutation", "adaptive_mutation", "repair", "local_search", "restarts",
                     "initial_guess", "exact_jacobian", "progress", "keep_swarm"):
            opt.boolean(name, getattr(self, name))
        if self.constraint_scale is not None:  # its length is checked against the problem
            try:
                scale = np.asarray(self.constraint_scale, dtype=float)
            except (TypeError, ValueError):
                scale = np.array(np.nan)
            if scale.ndim > 1 or not np.all(np.isfinite(scale) & (scale > 0)):
                raise ValueError(f"option constraint_scale must be a positive finite number or "
                                 f"1-D array, got {self.constraint_scale!r}")
        if self.callback is not None and not callable(self.callback):
            raise ValueError(f"option callback must be callable, got {self.callback!r}")


DEFAULTS = {f.name: f.default for f in fields(PSOOptions)}
"""Every option's default, by name."""

PRESETS = {
    "default": {},
    "paper": {"adaptive_mutation": False, "improvement_tol": 0.0, "epsilon_control": 0.0,
              "repair": False, "local_search": False, "restarts": False,
              "initial_guess": False},
}
"""Option sets that ``preset`` selects before the options given: ``"paper"`` is model §5 as the
paper states it (Deb's rules throughout; on stagnation the worst particle becomes a Gaussian
mutation of gbest, σ = mutation_scale · width, and a share is re-seeded)."""

VIOLATION_GAIN = 1e-3
"""An infeasible gbest that lowers its violation by less than this share is not progress."""

DEFAULT_ITERATIONS = 300
"""Iterations of a run given no budget at all (model §5's T)."""

BUDGETS = ("max_iterations", "max_evaluations", "max_time")
"""The budget options: only those given apply."""


def pso_step(x: np.ndarray, v: np.ndarray, pbest: np.ndarray, gbest: np.ndarray, w: float,
             c1: float, c2: float, r1: np.ndarray, r2: np.ndarray,
             v_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One velocity and position update, per dimension:

    v ← clip(w v + c₁ r₁ (pbest − x) + c₂ r₂ (gbest − x), −v_max, v_max), x ← x + v.
    """
    v = w * v + c1 * r1 * (pbest - x) + c2 * r2 * (gbest - x)
    v = np.clip(v, -v_max, v_max)
    return x + v, v


def keep_in_box(x: np.ndarray, v: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Put particles that left the box back on it.

    ``"clamp"``: onto the violated bound, with that velocity component set to zero.
    ``"reflect"``: mirrored into the box, with that velocity component reversed.
    """
    out = (x < lower) | (x > upper)
    if mode == "reflect":
        x = np.where(x < lower, 2 * lower - x, np.where(x > upper, 2 * upper - x, x))
        v = np.where(out, -v, v)
    x = np.clip(x, lower, upper)
    if mode == "clamp":
        v = np.where(out, 0.0, v)
    return x, v


def inertia_weight(success_rate: float, w_min: float, w_max: float) -> float:
    """w = w_min + (w_max − w_min) P_s, P_s the share of particles whose pbest improved."""
    return w_min + (w_max - w_min) * success_rate


def epsilon_level(eps0: float, progress: float, control: float, exponent: float) -> float:
    """ε = ε₀ (1 − p/T_c)^cp while the budget share used p is below T_c, 0 after (Takahama and
    Sakai's ε-level control)."""
    if progress >= control or eps0 == 0.0:
        return 0.0
    return eps0 * (1.0 - progress / control) ** exponent


class ConstrainedPSO:
    """Constrained PSO: Deb's rules at an ε-level, adaptive inertia, gbest mutation, and
    derivative-based repair and local search.

    ``ConstrainedPSO(**options).solve(problem, x0=None, seed=None)``;
    ``ConstrainedPSO.paper()`` for model §5's method alone.

    Options (defaults in brackets):
        preset [``"default"``; ``"paper"``: see :data:`PRESETS`; the options given override it].
        Budgets: max_iterations, max_evaluations, max_time (s) [None]; only those given apply,
        and without any the run has 300 iterations. An evaluation budget is used to within one
        swarm evaluation and charges derivatives too (see
        :class:`~solvers.evaluation.Evaluations`); it may not be below swarm_size.
        swarm_size [40]; c1, c2 [1.49445]; w_min [0.4], w_max [0.9]; v_max [0.2] (share of the
        box width); boundary [``"clamp"`` or ``"reflect"``].
        constraint_handling [``"feasibility"``: Deb's rules at an ε-level; ``"penalty"``:
        particles compare by F + penalty_factor·V]; penalty_factor [1e6]; constraint_scale
        [None] (per-constraint divisors s_i of G). Either way the returned point is the best
        evaluated point by Deb's rules on the raw V: never an infeasible point when a feasible
        one was evaluated. feasibility_tol [1e-6] decides only what is *reported* feasible.
        epsilon_control [0.2] (ε starts at the 20th-percentile violation of the initial swarm
        and decays to 0 over this share of the budget; 0: plain Deb's rules throughout);
        epsilon_exponent [5].
        mutation [True]: adaptive_mutation [True] makes the worst particle, every iteration,
        gbest plus a Gaussian step (σ² times the pbests' covariance plus a floor of
        (mutation_scale [0.1]·σ·1e-3·width)², σ by the 1/5 success rule); False (the paper)
        does it only on stagnation, with σ = mutation_scale · width.
        stagnation_window [20]: gbest not better (by more than improvement_tol [1e-8] ·
        max(1, |f|)) for this many iterations is stagnation; then the local search runs from the
        best point if it has not yet; if that brings nothing and restarts [True], the whole
        swarm is drawn anew (the archive is kept); otherwise a share reseed_share [0.2] of the
        particles is re-seeded uniformly, keeping their pbests.
        repair [True]: each infeasible particle, with probability repair_probability [0.05]
        per iteration, takes up to repair_steps [3] Gauss–Newton steps Δx = −J⁺ΔC on its
        violated constraints. local_search [True]: SLSQP, at most local_iterations [100]
        iterations (with more constraint rows than :data:`~solvers.local.SCREENED_ROWS`, on
        those near activity at its start and one aggregate of the others), then Gauss–Newton
        repair of its last iterate (an infeasible start is repaired first; if nothing it
        found is feasible, SLSQP once more on the constraints alone,
        :func:`~solvers.local.polish`); it runs on stagnation and,
        every local_period [0.2] share of the budget, from gbest if gbest was not its start
        already (0: on stagnation only; a slowly improving swarm may never stagnate).
        Both use forward differences, or the problem's exact Jacobian if it has one and
        exact_jacobian [False]; every evaluation is charged. (Differences are the default:
        on the scenarios they do as well at the same charge and need no Jacobian kernel
        compiled; ``results/scenario_swarm_summary.md``.)
        initial_guess [True]: a problem's ``default_guess()``, if it has one, joins the initial
        swarm. initial_swarm [None] (rows of starting points; after ``solve``'s x0, before the
        guess, the rest drawn uniformly).
        target [None] (stop once a feasible f ≤ target); stall_window [None] (stop after this
        many iterations without a better gbest); callback [None] (called with an intermediate
        Result after every iteration; returning True stops the run); progress [False] (a tqdm
        bar); keep_swarm [False] (store every particle's f and V per iteration).
    """

    name = "pso"

    def __init__(self, **options) -> None:
        self.options = PSOOptions.of(**options)
        if self.options.preset != "default":
            self.name = f"pso-{self.options.preset}"

    @classmethod
    def paper(cls, **options) -> ConstrainedPSO:
        """model §5's method as the paper states it (``preset="paper"``), with ``options``."""
        return cls(**{**options, "preset": "paper"})

    def solve(self, problem: Problem, *, x0: np.ndarray | None = None,
              seed: int | None = None) -> Result:
        """Minimise ``problem`` from a swarm drawn with ``np.random.default_rng(seed)``; ``x0``
        (a point, or rows of points, in the box; at most ``swarm_size``) are its first
        particles.

        The repair's least squares and SLSQP run on one BLAS thread: a multi-threaded BLAS
        rounds differently with its thread count, and the swarm amplifies that into another
        run (same seed, other result on a machine or a Dask worker with other thread counts)."""
        with threadpool_limits(limits=1, user_api="blas"):
            run = _Run(self, problem, x0, opt.seed(seed))
            return run.result(run.loop())


class _Run:
    """The state of one solve: swarm, bests, counters, history."""

    def __init__(self, pso: ConstrainedPSO, problem: Problem, x0: np.ndarray | None,
                 seed: int | None) -> None:
        self.o = o = pso.options
        self.pso, self.problem, self.seed = pso, problem, seed
        self.lower, self.upper = problem.lower, problem.upper
        self.size, self.n = o.swarm_size, problem.n_var
        scale = _scale(o.constraint_scale, problem)
        starts = [rows for rows in (_initial_swarm(x0, problem, "x0"),
                                    _initial_swarm(o.initial_swarm, problem,
                                                   "option initial_swarm")) if rows is not None]
        if starts and sum(map(len, starts)) > self.size:
            raise ValueError(f"x0 and option initial_swarm have {sum(map(len, starts))} rows, "
                             f"more than swarm_size {self.size}")
        guess = problem.default_guess() if o.initial_guess else None
        if guess is not None:
            starts.append(np.clip(guess, self.lower, self.upper)[None, :])
        self.x0 = np.vstack(starts)[: self.size] if starts else None
        self.rng = np.random.default_rng(seed)
        self.start = time.perf_counter()
        self.ev = Evaluations(problem, scale, o.max_evaluations, o.max_time, self.start,
                              o.exact_jacobian)
        self.v_max = o.v_max * (self.upper - self.lower)
        self.nit, self.eps, self.w, self.rate, self.sigma = 0, 0.0, o.w_max, 0.0, 1.0
        self.since_better, self.polished = 0, None
        self.next_local = o.local_period
        keys = ("f", "violation", "w", "success_rate", "epsilon", "nfev", "njev")
        self.history: dict[str, list] = {k: [] for k in keys}
        if o.keep_swarm:
            self.history.update(swarm_f=[], swarm_violation=[])

    # -- evaluation as compared -------------------------------------------------------------

    def evaluate(self, X: np.ndarray, charge: bool = True) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
        """F, V, G as the swarm compares them (penalty mode: F + penalty·V with V = 0)."""
        F, V, G = self.ev.evaluate(X, charge)
        return self.compared(F, V), (V if self.o.constraint_handling == "feasibility"
                                     else np.zeros_like(V)), G

    def compared(self, F: np.ndarray, V: np.ndarray) -> np.ndarray:
        if self.o.constraint_handling == "penalty":
            return F + self.o.penalty_factor * V
        return F

    def progress(self) -> float:
        """Share of the tightest budget used."""
        o, shares = self.o, []
        if o.max_iterations is not None:
            shares.append(self.nit / o.max_iterations)
        if o.max_evaluations is not None:
            shares.append(self.ev.cost / o.max_evaluations)
        if o.max_time is not None:
            shares.append(self.ev.elapsed() / o.max_time)
        return max(shares)

    # -- the swarm ---------------------------------------------------------------------------

    def draw(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        x = self.rng.uniform(self.lower, self.upper, size=(count, self.n))
        v = self.rng.uniform(-1.0, 1.0, size=(count, self.n)) * 0.1 * self.v_max
        return x, v

    def start_swarm(self, first: bool) -> None:
        self.x, self.v = self.draw(self.size)
        if first and self.x0 is not None:
            self.x[: len(self.x0)] = self.x0
        self.f, self.viol, self.G = self.evaluate(self.x, charge=not first)
        self.p_x, self.p_f, self.p_v = self.x.copy(), self.f.copy(), self.viol.copy()
        if first:
            self.eps0 = (float(np.quantile(self.viol[np.isfinite(self.viol)], 0.2))
                         if self.o.epsilon_control > 0 and np.isfinite(self.viol).any()
                         else 0.0)
            self.eps = self.eps0
        self.g = best_index(self.p_f, self.p_v, self.eps)
        self.g_f, self.g_v = self.p_f[self.g], self.p_v[self.g]
        self.sigma, self.since_better = 1.0, 0

    def loop(self) -> str:
        o = self.o
        bar = self._progress_bar()
        try:
            self.start_swarm(first=True)
            while True:
                if self.ev.remaining() < self.size:
                    return "max_evaluations"
                if o.max_time is not None and self.ev.elapsed() >= o.max_time:
                    return "max_time"
                if o.max_iterations is not None and self.nit >= o.max_iterations:
                    return "max_iterations"
                self.iterate()
                self.record()
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(f=f"{self.ev.archive.f:.6g}", V=f"{self.ev.archive.v:.2g}")
                a = self.ev.archive
                if o.target is not None and a.v == 0 and a.f <= o.target:
                    return "target"
                if o.stall_window is not None and self.since_better >= o.stall_window:
                    return "stall"
                if o.callback is not None and o.callback(self.result("running")):
                    return "callback"
        except BudgetExhausted as stop:
            return stop.status
        except KeyboardInterrupt:
            return "interrupted"
        finally:
            if bar is not None:
                bar.close()

    def iterate(self) -> None:
        """One iteration: move, evaluate, repair, update the bests, mutate, handle stagnation."""
        o, rng = self.o, self.rng
        r1, r2 = rng.random((self.size, self.n)), rng.random((self.size, self.n))
        x, v = pso_step(self.x, self.v, self.p_x, self.p_x[self.g], self.w, o.c1, o.c2,
                        r1, r2, self.v_max)
        self.x, self.v = keep_in_box(x, v, self.lower, self.upper, o.boundary)
        self.f, self.viol, self.G = self.evaluate(self.x)
        self.nit += 1
        if o.repair and o.constraint_handling == "feasibility":
            chosen = np.flatnonzero((self.viol > 0) & (rng.random(self.size)
                                                        < o.repair_probability))
            if chosen.size:
                X, F, V, G = repair(self.ev, self.x[chosen], self.f[chosen], self.viol[chosen],
                                    self.G[chosen], o.repair_steps, self.lower, self.upper)
                self.x[chosen], self.f[chosen], self.viol[chosen], self.G[chosen] = X, F, V, G
        self.eps = epsilon_level(self.eps0, self.progress(), o.epsilon_control,
                                 o.epsilon_exponent)
        improved = better(self.f, self.viol, self.p_f, self.p_v, self.eps)
        self.p_x[improved], self.p_f[improved], self.p_v[improved] = \
            self.x[improved], self.f[improved], self.viol[improved]
        self.rate = float(improved.mean())
        self.w = inertia_weight(self.rate, o.w_min, o.w_max)
        self.update_gbest()
        if o.mutation and o.adaptive_mutation:
            self.mutate(adaptive=True)
        if self.since_better > 0 and self.since_better % o.stagnation_window == 0:
            self.stagnation()
        elif o.local_search and o.local_period > 0 and self.progress() >= self.next_local:
            self.next_local = self.progress() + o.local_period
            self.exploit()

    def update_gbest(self) -> None:
        """gbest among the pbests; stagnation counts iterations without a gbest better by more
        than improvement_tol · max(1, |f|) (feasible at ε) or with a violation lower by less
        than a share VIOLATION_GAIN (infeasible)."""
        g = best_index(self.p_f, self.p_v, self.eps)
        f, v = self.p_f[g], self.p_v[g]
        tol = self.o.improvement_tol * max(1.0, abs(self.g_f)) if np.isfinite(self.g_f) \
            else 0.0
        infeasible = self.g_v > self.eps
        if better(f, v, self.g_f, self.g_v, self.eps) and (
                infeasible and v < (1 - VIOLATION_GAIN) * self.g_v
                or not infeasible and f < self.g_f - tol
                or infeasible and v <= self.eps):
            self.since_better = 0
        else:
            self.since_better += 1
        self.g, self.g_f, self.g_v = g, f, v

    def replace(self, idx: np.ndarray, x: np.ndarray) -> None:
        """Particles idx move to x (velocity 0), evaluated; their pbests improve if beaten."""
        self.x[idx], self.v[idx] = x, 0.0
        f, viol, G = self.evaluate(x)
        self.f[idx], self.viol[idx], self.G[idx] = f, viol, G
        gain = better(f, viol, self.p_f[idx], self.p_v[idx], self.eps)
        j = idx[gain]
        self.p_x[j], self.p_f[j], self.p_v[j] = x[gain], f[gain], viol[gain]

    def mutate(self, adaptive: bool) -> None:
        """The worst particle becomes a Gaussian mutation of gbest (after Nickabadi et al.'s
        AIWPSO). Adaptive: the covariance is σ² times that of the pbests (they gather along the
        feasible set around gbest, so steps follow its shape) plus (mutation_scale·σ·1e-3·width)²
        on the diagonal; σ follows the 1/5 success rule. Otherwise σ = mutation_scale · width."""
        o, rng = self.o, self.rng
        width = self.upper - self.lower
        worst = worst_index(self.f, self.viol, self.eps)
        g_x = self.p_x[self.g].copy()
        if adaptive:
            floor = (o.mutation_scale * 1e-3 * width) ** 2
            cov = np.atleast_2d(np.cov(self.p_x, rowvar=False)) + np.diag(floor)
            step = self.sigma * (np.linalg.cholesky(cov) @ rng.normal(size=self.n))
        else:
            step = o.mutation_scale * width * rng.normal(size=self.n)
        self.replace(np.array([worst]), np.clip(g_x + step, self.lower, self.upper)[None, :])
        if adaptive:
            won = bool(better(self.f[worst], self.viol[worst], self.g_f, self.g_v, self.eps))
            self.sigma = float(np.clip(self.sigma * (2.0 if won else 0.85), 1e-8, 10.0))
        self.g = best_index(self.p_f, self.p_v, self.eps)
        self.g_f, self.g_v = self.p_f[self.g], self.p_v[self.g]

    def exploit(self) -> bool:
        """Local search from gbest (once per starting point); if it beats gbest, it joins the
        swarm in place of the worst particle. True if it did."""
        o = self.o
        g_x = self.p_x[self.g]
        if self.polished is not None and np.array_equal(self.polished, g_x):
            return False
        found = polish(self.ev, g_x.copy(), self.lower, self.upper, o.local_iterations)
        self.polished = g_x.copy()
        f = self.compared(np.array([found.f]), np.array([found.v]))[0]
        v = found.v if o.constraint_handling == "feasibility" else 0.0
        if found.x is None or not better(f, v, self.g_f, self.g_v, self.eps):
            return False
        worst = worst_index(self.f, self.viol, self.eps)
        self.replace(np.array([worst]), found.x[None, :])
        self.g = best_index(self.p_f, self.p_v, self.eps)
        self.g_f, self.g_v = self.p_f[self.g], self.p_v[self.g]
        self.since_better = 0  # the next local search may go on from what this one found
        return True

    def stagnation(self) -> None:
        """Local search from gbest (:meth:`exploit`); if that brings nothing, a restart;
        without either, the paper's rule: mutate the worst, re-seed a share."""
        o = self.o
        if o.local_search and self.exploit():
            return
        if o.restarts:
            self.start_swarm(first=False)
            self.polished = None
            return
        if o.mutation and not o.adaptive_mutation:
            self.mutate(adaptive=False)
        worst = worst_index(self.f, self.viol, self.eps)
        others = np.delete(np.arange(self.size), worst)
        count = int(round(o.reseed_share * len(others)))
        if count:
            chosen = self.rng.choice(others, size=count, replace=False)
            self.replace(chosen, self.rng.uniform(self.lower, self.upper, (count, self.n)))
            self.g = best_index(self.p_f, self.p_v, self.eps)
            self.g_f, self.g_v = self.p_f[self.g], self.p_v[self.g]

    # -- reporting ---------------------------------------------------------------------------

    def record(self) -> None:
        a, h = self.ev.archive, self.history
        for key, value in (("f", a.f), ("violation", a.v), ("w", self.w),
                           ("success_rate", self.rate), ("epsilon", self.eps),
                           ("nfev", self.ev.nfev), ("njev", self.ev.njev)):
            h[key].append(value)
        if self.o.keep_swarm:
            h["swarm_f"].append(self.f.copy())
            h["swarm_violation"].append(self.viol.copy())

    def _progress_bar(self):
        o = self.o
        if not o.progress:
            return None
        from tqdm.auto import tqdm

        totals = [t for t in (o.max_iterations, o.max_evaluations and
                              o.max_evaluations // self.size) if t]
        return tqdm(total=min(totals) if totals else None, desc=self.pso.name, unit="it",
                    leave=False)

    def result(self, status: str) -> Result:
        a, o = self.ev.archive, self.o
        feasible = bool(a.v <= o.feasibility_tol)
        messages = {"max_iterations": "iteration budget used", "max_evaluations":
                    "evaluation budget used", "max_time": "time budget used",
                    "target": "target reached", "stall": "no improvement over the stall window",
                    "callback": "stopped by the callback", "interrupted": "interrupted",
                    "running": "running"}
        message = messages[status] + ("" if a.v == 0 else f"; best point infeasible "
                                      f"(violation {a.v:.3g}, largest {a.maxcv:.3g})")
        return Result(x=a.x.copy(), f=float(a.f), violation=float(a.v), feasible=feasible,
                      success=judge(self.problem, a.x, feasible,
                                    status not in UNFINISHED),
                      status=status, message=message, nit=self.nit, nfev=self.ev.nfev,
                      wall_time=time.perf_counter() - self.start, seed=self.seed,
                      solver=self.pso.name,
                      history={k: np.array(h) for k, h in self.history.items()},
                      maxcv=a.maxcv, njev=self.ev.njev)


def _scale(s, problem: Problem) -> np.ndarray | None:
    if s is None:
        return None
    s = np.asarray(s, dtype=float)
    if s.ndim > 1 or (s.ndim == 1 and s.size not in (1, problem.n_con)):
        raise ValueError(f"option constraint_scale must have 1 or n_con = {problem.n_con} "
                         f"entries for {problem.name}, got {s.size}")
    s = np.broadcast_to(s.ravel() if s.ndim else s, (problem.n_con,))
    if not np.all(np.isfinite(s) & (s > 0)):
        raise ValueError(f"option constraint_scale must be positive and finite, got {s!r}")
    return s


def _initial_swarm(x0, problem: Problem, field: str) -> np.ndarray | None:
    """Starting points as rows, checked (shape, finite, in the box); None for none."""
    if x0 is None:
        return None
    return problem.check_batch(x0, field, in_box=True)
