"""Constrained particle swarm optimisation with an adaptive inertia weight (SPEC §5).

The velocity/position update is a pure function of arrays (:func:`pso_step`); "which point is
better" is :mod:`solvers.feasibility` (Deb's rules, at an ε-level); :class:`ConstrainedPSO`
holds the loop:
batched evaluation of the whole swarm, personal and global bests, the success-rate inertia weight
of Nickabadi et al. (2011), stagnation handling, budgets and termination.
"""

from __future__ import annotations

import time

import numpy as np

from problems.problem import Problem
from solvers import options as opt
from solvers.feasibility import best_index, better, violation, worst_index
from solvers.result import Result, judge

DEFAULTS = {
    "swarm_size": 40,
    "max_iterations": 300,
    "max_evaluations": None,
    "max_time": None,
    "c1": 1.49445,
    "c2": 1.49445,
    "w_min": 0.4,
    "w_max": 0.9,
    "v_max": 0.2,
    "constraint_handling": "feasibility",
    "penalty_factor": 1e6,
    "stagnation_window": 20,
    "reseed_share": 0.2,
    "mutation": True,
    "mutation_scale": 0.1,
    "boundary": "clamp",
    "target": None,
    "stall_window": None,
    "feasibility_tol": 1e-6,
    "epsilon_control": 0.5,
    "epsilon_exponent": 5.0,
    "constraint_scale": None,
    "initial_swarm": None,
    "callback": None,
    "progress": False,
    "keep_swarm": False,
}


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


class ConstrainedPSO:
    """Constrained PSO: Deb's rules at an ε-level, adaptive inertia, gbest mutation.

    ``ConstrainedPSO(**options).solve(problem, seed=...)``.

    Options (defaults in brackets):
        swarm_size [40]; max_iterations [300]; max_evaluations [None]; max_time [None] (s);
        c1, c2 [1.49445]; w_min [0.4], w_max [0.9]; v_max [0.2] (share of the box width);
        constraint_handling [``"feasibility"``: Deb's rules at an ε-level; ``"penalty"``:
        F + penalty_factor·V]; penalty_factor [1e6]; epsilon_control [0.5] (ε starts at the
        20th-percentile violation of the initial swarm and decays to 0 over this share of the
        iteration budget; 0 gives plain Deb's rules throughout); epsilon_exponent [5]
        (ε(t) = ε₀(1 − t/T_c)^exponent); mutation [True] (every iteration the worst particle
        becomes gbest plus a Gaussian step: σ² times the pbests' covariance, plus a floor of
        (mutation_scale [0.1] · σ · 1e-3 · width)², σ set by the 1/5 success rule);
        stagnation_window [20] (after this many iterations without a better gbest, a share
        reseed_share [0.2] of the particles is re-seeded uniformly, keeping their pbests);
        boundary [``"clamp"`` or ``"reflect"``]; target [None] (stop once a feasible
        f ≤ target); stall_window [None] (stop after this many iterations without a better
        gbest); feasibility_tol [1e-6]
        (V at or below it counts as feasible); constraint_scale [None] (per-constraint
        divisors s_i of the violation); initial_swarm [None] (rows of starting points, the rest
        drawn uniformly); callback [None] (called with an intermediate Result after every
        iteration; returning True stops the run); progress [False] (a tqdm bar); keep_swarm
        [False] (store every particle's f and V per iteration in the history).
    """

    name = "pso"

    def __init__(self, **options) -> None:
        o = opt.merge("ConstrainedPSO", DEFAULTS, options)
        opt.integer("swarm_size", o["swarm_size"], 2)
        opt.integer("max_iterations", o["max_iterations"], 1)
        opt.integer("max_evaluations", o["max_evaluations"], 1, optional=True)
        if o["max_evaluations"] is not None and isinstance(o["swarm_size"], int) \
                and o["max_evaluations"] < o["swarm_size"]:
            raise ValueError(f"option max_evaluations ({o['max_evaluations']!r}) must be at "
                             f"least swarm_size ({o['swarm_size']!r}): the first swarm alone "
                             "needs that many evaluations")
        opt.number("max_time", o["max_time"], optional=True)
        for name in ("c1", "c2", "penalty_factor", "mutation_scale"):
            opt.number(name, o[name], strict=False)
        opt.number("w_min", o["w_min"], strict=False)
        opt.number("w_max", o["w_max"], strict=False)
        if o["w_min"] > o["w_max"]:
            raise ValueError(f"option w_min ({o['w_min']!r}) must not exceed w_max "
                             f"({o['w_max']!r})")
        opt.number("v_max", o["v_max"], maximum=1.0)
        opt.choice("constraint_handling", o["constraint_handling"], ("feasibility", "penalty"))
        opt.choice("boundary", o["boundary"], ("clamp", "reflect"))
        opt.integer("stagnation_window", o["stagnation_window"], 1)
        opt.number("reseed_share", o["reseed_share"], strict=False, maximum=1.0)
        opt.number("target", o["target"], minimum=-np.inf, optional=True)
        opt.integer("stall_window", o["stall_window"], 1, optional=True)
        opt.number("feasibility_tol", o["feasibility_tol"], strict=False)
        opt.number("epsilon_control", o["epsilon_control"], strict=False, maximum=1.0)
        opt.number("epsilon_exponent", o["epsilon_exponent"], strict=False)
        for name in ("mutation", "progress", "keep_swarm"):
            opt.boolean(name, o[name])
        if o["constraint_scale"] is not None:
            try:
                scale = np.asarray(o["constraint_scale"], dtype=float)
            except (TypeError, ValueError):
                scale = np.array(np.nan)
            if scale.ndim > 1 or not np.all(np.isfinite(scale) & (scale > 0)):
                raise ValueError(f"option constraint_scale must be a positive finite number or "
                                 f"1-D array, got {o['constraint_scale']!r}")
        if o["callback"] is not None and not callable(o["callback"]):
            raise ValueError(f"option callback must be callable, got {o['callback']!r}")
        self.options = o

    def solve(self, problem: Problem, seed: int | None = None) -> Result:
        """Minimise ``problem`` from a swarm drawn with ``np.random.default_rng(seed)``."""
        o = self.options
        seed = opt.seed(seed)
        lower, upper = problem.lower, problem.upper
        n, size = problem.n_var, o["swarm_size"]
        scale = self._scale(problem)
        x0 = self._initial_swarm(problem)
        rng = np.random.default_rng(seed)
        start = time.perf_counter()
        v_max = o["v_max"] * (upper - lower)
        x = rng.uniform(lower, upper, size=(size, n))
        if x0 is not None:
            x[: len(x0)] = x0
        v = rng.uniform(-1.0, 1.0, size=(size, n)) * 0.1 * v_max

        def evaluate(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Objective and violation as compared: non-finite values rank last; in the
            penalty mode every point is compared by F + penalty_factor·V alone."""
            F, V = self._measure(problem, points, scale)
            if o["constraint_handling"] == "penalty":
                return F + o["penalty_factor"] * V, np.zeros_like(V)
            return F, V

        f, viol = evaluate(x)
        nfev = size
        p_x, p_f, p_v = x.copy(), f.copy(), viol.copy()
        best = Archive(x, f, viol)
        eps0 = float(np.quantile(viol, 0.2)) if o["epsilon_control"] > 0 else 0.0
        horizon = o["epsilon_control"] * self._iteration_budget()
        eps = eps0
        g = best_index(p_f, p_v, eps)
        g_f, g_v = p_f[g], p_v[g]
        w, sigma = o["w_max"], 1.0  # sigma: scale of the gbest mutation (1/5 success rule)
        history: dict[str, list] = {k: [] for k in ("f", "violation", "w", "success_rate",
                                                     "epsilon", "nfev")}
        if o["keep_swarm"]:
            history.update(swarm_f=[], swarm_violation=[])
        since_better, nit, status = 0, 0, "max_iterations"
        bar = self._progress_bar()
        try:
            while True:
                if o["max_evaluations"] is not None and nfev + size > o["max_evaluations"]:
                    status = "max_evaluations"
                    break
                if o["max_time"] is not None and time.perf_counter() - start >= o["max_time"]:
                    status = "max_time"
                    break
                if nit >= o["max_iterations"]:
                    break
                r1, r2 = rng.random((size, n)), rng.random((size, n))
                x, v = pso_step(x, v, p_x, p_x[g], w, o["c1"], o["c2"], r1, r2, v_max)
                x, v = keep_in_box(x, v, lower, upper, o["boundary"])
                f, viol = evaluate(x)
                nfev += size
                nit += 1
                best.offer(x, f, viol)
                eps = epsilon_level(eps0, nit, horizon, o["epsilon_exponent"])
                improved = better(f, viol, p_f, p_v, eps)
                p_x[improved], p_f[improved], p_v[improved] = x[improved], f[improved], \
                    viol[improved]
                rate = float(improved.mean())
                w = inertia_weight(rate, o["w_min"], o["w_max"])
                g = best_index(p_f, p_v, eps)
                if better(p_f[g], p_v[g], g_f, g_v, eps):
                    since_better = 0
                else:
                    since_better += 1
                g_f, g_v = p_f[g], p_v[g]
                if o["mutation"]:
                    reseed = since_better > 0 and since_better % o["stagnation_window"] == 0
                    changed, x, v = self._stagnation(rng, x, v, f, viol, p_x, p_x[g].copy(),
                                                     sigma, lower, upper, reseed, eps)
                    f_new, v_new = evaluate(x[changed])
                    nfev += len(changed)
                    best.offer(x[changed], f_new, v_new)
                    f[changed], viol[changed] = f_new, v_new
                    gain = better(f_new, v_new, p_f[changed], p_v[changed], eps)
                    idx = changed[gain]
                    p_x[idx], p_f[idx], p_v[idx] = x[idx], f_new[gain], v_new[gain]
                    won = bool(better(f_new[0], v_new[0], g_f, g_v, eps))
                    sigma = float(np.clip(sigma * (2.0 if won else 0.85), 1e-8, 10.0))
                    g = best_index(p_f, p_v, eps)
                    g_f, g_v = p_f[g], p_v[g]
                for key, value in (("f", best.f), ("violation", best.v), ("w", w),
                                   ("success_rate", rate), ("epsilon", eps), ("nfev", nfev)):
                    history[key].append(value)
                if o["keep_swarm"]:
                    history["swarm_f"].append(f.copy())
                    history["swarm_violation"].append(viol.copy())
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(f=f"{best.f:.6g}", V=f"{best.v:.2g}")
                if o["target"] is not None and best.v == 0 and best.f <= o["target"]:
                    status = "target"
                    break
                if o["stall_window"] is not None and since_better >= o["stall_window"]:
                    status = "stall"
                    break
                if o["callback"] is not None and o["callback"](self._result(
                        best, "running", nit, nfev, start, seed, history)):
                    status = "callback"
                    break
        except KeyboardInterrupt:
            status = "interrupted"
        finally:
            if bar is not None:
                bar.close()
        if o["constraint_handling"] == "penalty":  # report the true F and V of the best point
            best.f, best.v = (float(a[0]) for a in self._measure(problem, best.x[None, :],
                                                                   scale))
            nfev += 1
        result = self._result(best, status, nit, nfev, start, seed, history)
        result.success = judge(problem, result.x, result.feasible, status != "interrupted")
        return result

    def _measure(self, problem: Problem, points: np.ndarray,
                 scale: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """F and V of points; non-finite values become inf (they rank last)."""
        F, G = problem.evaluate(points)
        V = violation(G, scale, self.options["feasibility_tol"])
        bad = ~np.isfinite(F) | ~np.isfinite(V)
        return np.where(bad, np.inf, F), np.where(bad, np.inf, V)

    def _iteration_budget(self) -> int:
        """Iterations the budgets allow (iterations and evaluations; time is not known)."""
        o = self.options
        total = o["max_iterations"]
        if o["max_evaluations"] is not None:
            total = min(total, o["max_evaluations"] // o["swarm_size"])
        return max(int(total), 1)

    def _stagnation(self, rng, x, v, f, viol, p_x, g_x, sigma, lower, upper, reseed, eps):
        """Every iteration the worst particle becomes a Gaussian mutation of gbest (after
        Nickabadi et al.'s AIWPSO); when gbest has stagnated for a window, a share of the others
        is re-seeded uniformly too (pbests kept).

        The mutation's covariance is σ² times that of the pbests (they gather along the feasible
        set around gbest, so steps follow its shape) plus (mutation_scale · σ · 1e-3 · width)²
        on the diagonal so it never collapses. Returns the changed indices (the mutant first).
        """
        o = self.options
        x, v = x.copy(), v.copy()
        worst = worst_index(f, viol, eps)
        width = upper - lower
        floor = (o["mutation_scale"] * 1e-3 * width) ** 2
        cov = np.atleast_2d(np.cov(p_x, rowvar=False)) + np.diag(floor)
        step = np.linalg.cholesky(cov) @ rng.normal(size=g_x.size)
        x[worst] = np.clip(g_x + sigma * step, lower, upper)
        v[worst] = 0.0
        changed = [worst]
        if reseed:
            others = np.delete(np.arange(len(x)), worst)
            count = int(round(o["reseed_share"] * len(others)))
            chosen = rng.choice(others, size=count, replace=False)
            x[chosen] = rng.uniform(lower, upper, size=(count, x.shape[1]))
            v[chosen] = 0.0
            changed += list(chosen)
        return np.array(changed), x, v

    def _scale(self, problem: Problem) -> np.ndarray | None:
        s = self.options["constraint_scale"]
        if s is None:
            return None
        s = np.asarray(s, dtype=float)
        if s.size not in (1, problem.n_con):
            raise ValueError(f"option constraint_scale must have 1 or n_con = {problem.n_con} "
                             f"entries for {problem.name}, got {s.size}")
        return np.broadcast_to(s.ravel(), (problem.n_con,))

    def _initial_swarm(self, problem: Problem) -> np.ndarray | None:
        x0 = self.options["initial_swarm"]
        if x0 is None:
            return None
        x0 = problem.check_batch(x0, "initial_swarm")
        if len(x0) > self.options["swarm_size"]:
            raise ValueError(f"option initial_swarm has {len(x0)} rows, more than swarm_size "
                             f"{self.options['swarm_size']}")
        if np.any(x0 < problem.lower) or np.any(x0 > problem.upper):
            raise ValueError("option initial_swarm has points outside the problem's box")
        return x0

    def _progress_bar(self):
        if not self.options["progress"]:
            return None
        from tqdm.auto import tqdm

        total = self.options["max_iterations"]
        if self.options["max_evaluations"] is not None:
            total = min(total, self.options["max_evaluations"] // self.options["swarm_size"])
        return tqdm(total=total, desc=self.name, unit="it", leave=False)

    def _result(self, best: Archive, status: str, nit: int, nfev: int, start: float, seed,
                history: dict) -> Result:
        feasible = bool(best.v == 0)
        messages = {"max_iterations": "iteration budget used", "max_evaluations":
                    "evaluation budget used", "max_time": "time budget used",
                    "target": "target reached", "stall": "no improvement over the stall window",
                    "callback": "stopped by the callback", "interrupted": "interrupted",
                    "running": "running"}
        message = messages[status] + ("" if feasible else f"; best point infeasible "
                                      f"(violation {best.v:.3g})")
        return Result(x=best.x.copy(), f=float(best.f), violation=float(best.v),
                      feasible=feasible,
                      success=feasible and status not in ("interrupted", "running"),
                      status=status, message=message, nit=nit, nfev=nfev,
                      wall_time=time.perf_counter() - start, seed=seed, solver=self.name,
                      history={k: np.array(h) for k, h in history.items()})


class Archive:
    """The best point evaluated so far under Deb's rules (ε = 0): what a run returns."""

    def __init__(self, x: np.ndarray, f: np.ndarray, v: np.ndarray) -> None:
        i = best_index(f, v)
        self.x, self.f, self.v = x[i].copy(), float(f[i]), float(v[i])

    def offer(self, x: np.ndarray, f: np.ndarray, v: np.ndarray) -> None:
        """Keep the best of a batch if it beats the archived point."""
        i = best_index(f, v)
        if better(f[i], v[i], self.f, self.v):
            self.x, self.f, self.v = x[i].copy(), float(f[i]), float(v[i])


def epsilon_level(eps0: float, t: int, horizon: float, exponent: float) -> float:
    """ε(t) = ε₀ (1 − t/T_c)^cp before T_c, 0 after (Takahama and Sakai's ε-level control)."""
    if t >= horizon or eps0 == 0.0:
        return 0.0
    return eps0 * (1.0 - t / horizon) ** exponent
