"""Planning problems: the scenarios of model §4, your own robot and task (:func:`define`), and
problems from plain Python functions.

>>> import problems
>>> p = problems.get("dual_arm_reach")
>>> F, G = p.evaluate(p.lower[None, :])
"""

from __future__ import annotations

import trajopt  # noqa: F401 (first: it fixes the BLAS kernels before numpy loads)

# isort: split
from problems.catalog import SCENARIOS
from problems.define import define
from problems.problem import NLP, FunctionProblem, Problem, from_functions
from problems.scenario import ScenarioProblem
from problems.target import Box, Target
from problems.tasks import Pose

__all__ = ["NLP", "Box", "FunctionProblem", "Pose", "Problem", "ScenarioProblem", "Target",
           "define", "from_functions", "get", "names"]


def names() -> list[str]:
    """Names of the scenarios."""
    return list(SCENARIOS)


def get(name: str, **options) -> ScenarioProblem:
    """The scenario ``name`` as a problem; ``options`` as in :class:`problems.options.Options`
    (e.g. ``base="fixed"``, ``formulation="penalty"``, ``degree=8``, ``steps=100``)."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; valid scenarios: {names()}")
    return ScenarioProblem(SCENARIOS[name], **options)
