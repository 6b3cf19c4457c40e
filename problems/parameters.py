"""The numbers of a task as one parameter vector of the compiled code.

A scenario's expressions depend on two things: their structure (the robot, the kinds of goal and
objective, reactionless or not, which capsules are checked, the transcription options) and the
numbers of the task — θ₀, the goals, the tolerances, d_safe, t_min or the fixed t_f, the cost's
scales. The numbers enter every compiled function (evaluate, its Jacobian, IPOPT's derivatives)
as an input p, so the generated C, and with it the cached library, depends on the structure
alone: a new goal on a built robot compiles nothing. (The capsule radius and the base box belong
with the robot's geometry: they are constants of the code.)

:func:`task_numbers` names the numbers of a statement; :class:`Parameters` lays them out in p.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from problems.options import DEG, Options
from problems.statement import Scenario
from trajopt.kinematics import FreeFloatingModel

OBJECTIVE_SCALES = {"phi_int": DEG**2, "tf": 100.0}  # of the penalty cost
NLP_OBJECTIVE_SCALES = {"phi_int": DEG**2, "tf": 1.0}  # of the constrained NLP's cost


def task_numbers(scenario: Scenario, model: FreeFloatingModel,
                 options: Options) -> dict[str, np.ndarray]:
    """Every number of the task that the compiled code takes as input, by name (float vectors;
    SI units, rad). Which names appear depends on the structure only.

    ``theta0`` (rad); the goal's numbers (:meth:`~problems.tasks.StaticTargets.numbers` and
    the like); ``position_tol_sq`` (m²), ``orientation_scale`` (8 sin²(tol_o/2): the squared
    Frobenius distance at the tolerance), ``velocity_tol_sq`` ((m/s)², moving goals),
    ``phi_f_max`` (rad, reactionless), ``d_safe`` (m, with collision checks), ``tf`` (s, fixed
    time mode), ``t_min`` (s, rule mode), ``objective_scale`` and ``penalty_weight`` (penalty
    cost) or ``nlp_scale`` (the constrained NLP's divisor of its cost)."""
    o, sc = options, scenario
    out = {"theta0": sc.theta0, **sc.task.numbers(model),
           "position_tol_sq": o.position_tol**2}
    if sc.orientation:
        out["orientation_scale"] = 8 * math.sin(o.orientation_tol / 2) ** 2
    if sc.task.moving:
        out["velocity_tol_sq"] = o.velocity_tol**2
    if sc.reactionless:
        out["phi_f_max"] = o.phi_f_max
    if sc.capsule_links:
        out["d_safe"] = o.d_safe
    if o.tf_mode == "fixed":
        out["tf"] = o.tf
    if o.tf_mode == "rule":
        out["t_min"] = o.t_min
    if o.formulation == "penalty":
        out["objective_scale"] = o.objective_scale or OBJECTIVE_SCALES[sc.objective]
        out["penalty_weight"] = o.penalty_weight
    else:
        out["nlp_scale"] = o.objective_scale or NLP_OBJECTIVE_SCALES[sc.objective]
    return {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in out.items()}


class Parameters:
    """The layout of named numbers in one parameter vector p.

    Args:
        numbers: name → float vector, in the order of p (as :func:`task_numbers` gives them).

    Attributes:
        numbers: the numbers by name.
        values: p, the numbers end to end.
        symbol: an MX column of p's size.
        symbols: name → the slice of :attr:`symbol` that holds it.
    """

    def __init__(self, numbers: dict[str, np.ndarray]) -> None:
        self.numbers = dict(numbers)
        self.values = np.concatenate([np.ravel(v) for v in numbers.values()]) \
            if numbers else np.zeros(0)
        self.symbol = ca.MX.sym("p", self.values.size)
        self.symbols: dict[str, ca.MX] = {}
        at = 0
        for name, value in numbers.items():
            self.symbols[name] = self.symbol[at:at + np.size(value)]
            at += np.size(value)
