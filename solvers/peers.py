"""Peer optimisers behind the same ``solve(problem, *, x0, seed) -> Result`` as ours
(:class:`solvers.base.Solver`), for comparisons.

pyswarms' GlobalBestPSO on a static penalty F + penalty·V, pymoo's PSO (constraints passed as
inequality constraints), scipy's differential_evolution (a vectorised NonlinearConstraint),
CMA-ES with its augmented-Lagrangian constraint handling and pygmo's ant colony ``gaco``.
Each gets a budget of problem evaluations (``max_evaluations``). pyswarms, pymoo, cma and pygmo
are the optional extra ``pip install -e ".[peers]"``; constructing a solver whose library is
missing raises an ImportError that says so. The result's ``success`` is the problem's verdict on
the point (:func:`solvers.result.judge`), as the peers report no status of their own;
``violation`` and ``maxcv`` are raw. ``x0`` (a point or rows) are the first members of the
initial population, the rest drawn uniformly over the box with the seed (CMA-ES: its first row
is the first mean); without it each library draws its population its own way.
"""

from __future__ import annotations

import importlib.util
import time
from dataclasses import dataclass, fields

import numpy as np

from problems.problem import Problem
from solvers.feasibility import violation
from solvers.result import Result, judge
from trajopt import checks as opt


def _require(module: str, solver: str) -> None:
    """Check that ``module`` is installed without importing it (pyswarms sets up logging to
    ./report.log on import)."""
    if importlib.util.find_spec(module) is None:
        raise ImportError(f"solver {solver} needs the optional package {module!r}: "
                          f"pip install -e \".[peers]\"")


@dataclass(frozen=True)
class PeerOptions:
    """The options of every peer: an evaluation budget, and what is reported feasible."""

    max_evaluations: int = 12_000
    feasibility_tol: float = 1e-6

    def __post_init__(self) -> None:
        opt.integer("max_evaluations", self.max_evaluations, 100)
        opt.number("feasibility_tol", self.feasibility_tol, strict=False)


@dataclass(frozen=True)
class PyswarmsOptions(PeerOptions):
    """pyswarms' options: a peer's, and the weight of its static penalty on V."""

    penalty: float = 1e6

    def __post_init__(self) -> None:
        super().__post_init__()
        opt.number("penalty", self.penalty)


class _Peer:
    """Common part: options, evaluation counting and the result."""

    name = "peer"
    OPTIONS: type[PeerOptions] = PeerOptions

    def __init__(self, **options) -> None:
        defaults = {f.name: f.default for f in fields(self.OPTIONS)}
        self.options = self.OPTIONS(**opt.merge(type(self).__name__, defaults, options))

    def solve(self, problem: Problem, *, x0: np.ndarray | None = None,
              seed: int | None = None) -> Result:
        """Minimise ``problem`` within ``max_evaluations`` problem evaluations."""
        start = time.perf_counter()
        seed = opt.seed(seed)
        if x0 is not None:
            x0 = problem.check_batch(x0, "x0", in_box=True)
        count = [0]

        def evaluate(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            count[0] += len(X)
            return problem.evaluate(X)

        x = np.clip(self._minimise(problem, evaluate, x0, seed), problem.lower, problem.upper)
        F, G = problem.evaluate(x[None, :])
        v = float(violation(G)[0])
        feasible = v <= self.options.feasibility_tol
        return Result(x=x, f=float(F[0]), violation=v, feasible=feasible,
                      success=judge(problem, x, feasible, True),
                      maxcv=float(max(0.0, G.max())) if G.size else 0.0,
                      status="max_evaluations", message=f"{self.name}: {count[0]} evaluations",
                      nit=0, nfev=count[0], wall_time=time.perf_counter() - start, seed=seed,
                      solver=self.name)

    def _minimise(self, problem: Problem, evaluate, x0: np.ndarray | None,
                  seed: int | None) -> np.ndarray:
        raise NotImplementedError


def _population(problem: Problem, x0: np.ndarray, size: int, seed: int | None) -> np.ndarray:
    """``size`` starting points: the rows of x0 (at most ``size``), then uniform draws over the
    box."""
    if len(x0) > size:
        raise ValueError(f"x0 has {len(x0)} rows, more than the population's {size}")
    rng = np.random.default_rng(seed)
    rest = rng.uniform(problem.lower, problem.upper, size=(size - len(x0), problem.n_var))
    return np.vstack([x0, rest])


class PyswarmsPSO(_Peer):
    """pyswarms' GlobalBestPSO (40 particles, c1 = c2 = 1.49445, w = 0.7) on F + penalty·V."""

    name = "pyswarms"
    OPTIONS = PyswarmsOptions

    def __init__(self, **options) -> None:
        super().__init__(**options)
        _require("pyswarms", "pyswarms")

    def _minimise(self, problem, evaluate, x0, seed):
        import pyswarms

        np.random.seed(seed)  # noqa: NPY002 (pyswarms draws from the global generator)

        def cost(X):
            F, G = evaluate(X)
            return F + self.options.penalty * violation(G)

        swarm = pyswarms.single.GlobalBestPSO(
            n_particles=40, dimensions=problem.n_var, bounds=(problem.lower, problem.upper),
            options={"c1": 1.49445, "c2": 1.49445, "w": 0.7},
            init_pos=None if x0 is None else _population(problem, x0, 40, seed))
        _, x = swarm.optimize(cost, iters=self.options.max_evaluations // 40 - 1,
                              verbose=False)
        return np.asarray(x, dtype=float)


class PymooPSO(_Peer):
    """pymoo's PSO (population 40) with the constraints as inequality constraints."""

    name = "pymoo_pso"

    def __init__(self, **options) -> None:
        super().__init__(**options)
        _require("pymoo", "pymoo_pso")

    def _minimise(self, problem, evaluate, x0, seed):
        from pymoo.algorithms.soo.nonconvex.pso import PSO
        from pymoo.core.problem import Problem as MooProblem
        from pymoo.optimize import minimize

        class Wrapped(MooProblem):
            def __init__(self):
                super().__init__(n_var=problem.n_var, n_obj=1, n_ieq_constr=problem.n_con,
                                 xl=problem.lower, xu=problem.upper)

            def _evaluate(self, X, out, *args, **kwargs):
                out["F"], out["G"] = evaluate(X)

        pso = PSO(pop_size=40) if x0 is None else \
            PSO(pop_size=40, sampling=_population(problem, x0, 40, seed))
        res = minimize(Wrapped(), pso, ("n_evals", self.options.max_evaluations),
                       seed=seed, verbose=False)
        x = res.X if res.X is not None else res.pop.get("X")[0]
        return np.atleast_2d(x)[0]


class DifferentialEvolution(_Peer):
    """scipy's differential_evolution (population 15·n, no polish) with a NonlinearConstraint.

    scipy asks for G and then F of the same points: each row is evaluated once (memoised).
    """

    name = "scipy_de"

    def _minimise(self, problem, evaluate, x0, seed):
        from scipy.optimize import NonlinearConstraint, differential_evolution

        memo: dict = {}

        def both(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            X = np.atleast_2d(X.T)
            todo = [x for x in X if x.tobytes() not in memo]
            if todo:
                F, G = evaluate(np.array(todo))
                memo.update({x.tobytes(): (f, g) for x, f, g in zip(todo, F, G, strict=True)})
            return (np.array([memo[x.tobytes()][0] for x in X]),
                    np.array([memo[x.tobytes()][1] for x in X]))

        popsize = 15
        generations = max(self.options.max_evaluations // (popsize * problem.n_var) - 1, 1)
        res = differential_evolution(
            lambda X: both(X)[0], list(zip(problem.lower, problem.upper, strict=True)),
            seed=seed, constraints=NonlinearConstraint(lambda X: both(X)[1].T, -np.inf, 0.0),
            vectorized=True, maxiter=generations, popsize=popsize, polish=False,
            updating="deferred", tol=0,
            init="latinhypercube" if x0 is None
            else _population(problem, x0, popsize * problem.n_var, seed))
        return res.x


class CMAES(_Peer):
    """CMA-ES (``cma``) on the box scaled to [0, 1]ⁿ, σ₀ = 0.3, its constraints through
    ``cma.ConstrainedFitnessAL`` (an augmented Lagrangian), restarted with a doubled population
    (IPOP) until the budget is used; each population is evaluated in one batched call. Returns
    the best feasible point it evaluated, else the last favourite point."""

    name = "cma_es"

    def __init__(self, **options) -> None:
        super().__init__(**options)
        _require("cma", "cma_es")

    def _minimise(self, problem, evaluate, x0, seed):
        import warnings

        import cma

        lower, width = problem.lower, problem.upper - problem.lower
        memo: dict = {}

        def point(u) -> np.ndarray:
            return lower + np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * width

        def values(u):
            return memo[np.asarray(u).tobytes()]

        budget, used, popsize = self.options.max_evaluations, 0, None
        best, best_f = None, np.inf
        fallback = np.full(problem.n_var, 0.5) if x0 is None else (x0[0] - lower) / width
        rng = np.random.default_rng(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # cma's optional moarchiving
            while True:
                cfun = cma.ConstrainedFitnessAL(lambda u: float(values(u)[0]),
                                                lambda u: list(values(u)[1]),
                                                logging=False)  # no outcmaes/ files
                opts = {"bounds": [0.0, 1.0], "seed": int(rng.integers(1, 2**31)),
                        "verbose": -9, "tolstagnation": 0}
                if popsize is not None:
                    opts["popsize"] = popsize
                start = fallback if best is None else rng.random(problem.n_var)
                es = cma.CMAEvolutionStrategy(start, 0.3, opts)
                if used + es.popsize > budget:
                    break
                while not es.stop() and used + es.popsize <= budget:
                    U = es.ask()
                    F, G = evaluate(np.array([point(u) for u in U]))
                    memo.update({np.asarray(u).tobytes(): (f, g)
                                 for u, f, g in zip(U, F, G, strict=True)})
                    used += len(U)
                    es.tell(U, [cfun(u) for u in U])
                    cfun.update(es)
                    memo.clear()
                feasible = cfun.best_feas
                if feasible.x is not None and feasible.f < best_f:
                    best, best_f = np.array(feasible.x), feasible.f
                fallback = es.result.xfavorite
                popsize = 2 * es.popsize
        return point(best if best is not None else fallback)


class PygmoGACO(_Peer):
    """pygmo's extended ant colony optimiser ``gaco`` (population and kernel 40), pygmo's own
    global algorithm for inequality constraints; 40 evaluations per generation."""

    name = "pygmo_gaco"

    def __init__(self, **options) -> None:
        super().__init__(**options)
        _require("pygmo", "pygmo_gaco")

    def _minimise(self, problem, evaluate, x0, seed):
        import pygmo

        class Wrapped:
            def fitness(self, x):
                F, G = evaluate(np.asarray(x, dtype=float)[None, :])
                return [F[0], *G[0]]

            def get_bounds(self):
                return list(problem.lower), list(problem.upper)

            def get_nic(self):
                return problem.n_con

        size = 40
        generations = max((self.options.max_evaluations - size) // size, 1)
        seed = 0 if seed is None else int(seed)
        wrapped = pygmo.problem(Wrapped())
        population = pygmo.population(wrapped, 0 if x0 is not None else size, seed=seed)
        for x in () if x0 is None else _population(problem, x0, size, seed):
            population.push_back(x)  # evaluated once each, as the drawn ones are
        algorithm = pygmo.algorithm(pygmo.gaco(gen=generations, ker=size, seed=seed))
        return np.asarray(algorithm.evolve(population).champion_x, dtype=float)
