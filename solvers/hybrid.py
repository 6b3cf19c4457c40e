"""PSO, then IPOPT from the swarm's best point (model §6): global search, exact polish."""

from __future__ import annotations

import time

import numpy as np

from problems.problem import Problem
from solvers.feasibility import better
from solvers.ipopt import Ipopt
from solvers.pso import BUDGETS, ConstrainedPSO
from solvers.result import UNFINISHED, Result, judge
from trajopt import checks as opt

SWARM_BUDGET = {"max_evaluations": 4_500}
"""The swarm stage's budget when ``pso`` gives none, sized for the time to a successful plan:
a few swarm iterations and a local search from the swarm's best bring it near the basin
(often not yet onto the feasible set), and the IPOPT polish does the rest. The paper's 12,000
evaluations (40 particles × 300 iterations) leave the polish about as much to do and take
longer in all; a much smaller budget leaves it more (docs/solvers.md). A comparison at the
paper's budget passes ``pso={"max_evaluations": 12_000}``, as
``experiments/configs/paper.toml`` does; a harder task may want a longer search."""
POLISH = {"hessian": "exact", "ipopt_options": {"perturb_dec_fact": 0.1}}
"""The IPOPT stage's defaults where they differ from :class:`Ipopt`'s (a user's
``ipopt_options`` join these, a user's value wins).

The exact Hessian with IPOPT's inertia correction: the swarm's points on ``dual_arm_reach`` lie
in its valley of optima (Φ_int ≈ 0), along which the modified Hessian's steps run on and off the
task rows: twice the iterations there, where on the other bundled tasks the modified one takes
fewer (docs/solvers.md).

The correction let down by a decade per iteration (``perturb_dec_fact`` 0.1, IPOPT's default
1/3): the swarm's best point is no smooth guess, the exact Hessian there is far from convex,
and IPOPT's first correction is large (δ_w = 1e4 on ``dual_arm_capture``); let down by a third,
it kept the steps short for the first 17 iterations there (7 by a decade). :class:`Ipopt`
keeps IPOPT's default: its own default Hessian, the modified one, is positive definite and
needs no correction, and the paper's IPOPT baseline (the exact Hessian) keeps IPOPT's
options."""


class Hybrid:
    """ConstrainedPSO, then IPOPT from the swarm's best point.

    ``Hybrid(pso={...}, ipopt={...}).solve(problem, x0=None, seed=None)``.

    Runs :class:`ConstrainedPSO` with the ``pso`` options (with no budget among them, 4,500
    evaluations: :data:`SWARM_BUDGET`), then :class:`Ipopt` with the ``ipopt``
    options (over :data:`POLISH`) from the swarm's best point, and keeps the polished point
    only if it is strictly better by Deb's rules (like scipy's ``polish``). Both stages are in
    ``info``. Its ``success`` is that of the point it returns (the problem's criteria): an
    IPOPT stage that stops at its iteration cap with a better point is a normal end of the
    hybrid.
    """

    name = "hybrid"

    def __init__(self, pso: dict | None = None, ipopt: dict | None = None) -> None:
        for field, value in (("pso", pso), ("ipopt", ipopt)):
            if value is not None and not isinstance(value, dict):
                raise ValueError(f"option {field} must be a dict of options, got {value!r}")
        given = pso or {}
        self.pso = ConstrainedPSO(**given)  # the caller's options, with their own errors
        if not any(given.get(budget) is not None for budget in BUDGETS):
            try:  # with those valid, only the default budget can be at fault
                self.pso = ConstrainedPSO(**{**given, **SWARM_BUDGET})
            except ValueError as error:
                raise ValueError(f"{error}: the Hybrid's default swarm budget; give pso a "
                                 f"budget of its own") from None
        polish = ipopt or {}
        extra = polish.get("ipopt_options")
        if extra is None or isinstance(extra, dict):  # the caller's join the polish's own
            polish = {**polish, "ipopt_options": {**POLISH["ipopt_options"], **(extra or {})}}
        self.ipopt = Ipopt(**{**POLISH, **polish})  # another type: Ipopt's own error

    def solve(self, problem: Problem, *, x0: np.ndarray | None = None,
              seed: int | None = None) -> Result:
        """Swarm with ``seed`` (``x0``, a point or rows, among its first particles), then IPOPT
        from its best point."""
        start = time.perf_counter()
        seed = opt.seed(seed)
        self.ipopt.prepare(problem)  # a problem IPOPT cannot take fails before the swarm
        swarm = self.pso.solve(problem, x0=x0, seed=seed)
        polish = self.ipopt.solve(problem, x0=swarm.x)
        kept = polish if bool(better(polish.f, polish.violation, swarm.f, swarm.violation)) \
            else swarm
        stage = "ipopt" if kept is polish else "pso"
        return Result(
            x=kept.x, f=kept.f, violation=kept.violation, feasible=kept.feasible,
            success=judge(problem, kept.x, kept.feasible, swarm.status not in UNFINISHED),
            status=f"{swarm.status}+{polish.status}",
            message=f"PSO: {swarm.message}; {polish.message}; kept the {stage} point",
            nit=swarm.nit + polish.nit, nfev=swarm.nfev + polish.nfev,
            wall_time=time.perf_counter() - start, seed=seed, solver=self.name,
            history=swarm.history,
            info={"kept": stage, "pso": swarm, "ipopt": polish})
