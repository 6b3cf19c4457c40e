"""The analysis of a solution x: its motion, clearances, torques, metrics and model §4 success,
computed once for the tables, the figures and the replays.

Success, in every table: e_p ≤ 5 mm and e_o ≤ 0.5° on every arm (and ≤ 1 mm/s velocity error for
a moving goal), and every physical constraint — clearances, the Bézier limit conditions and, for a
reactionless task, Φ_f ≤ Φ_f,max — met to 1e-6. It is judged from the errors themselves, never
from a formulation's cost, so the penalty and the constrained formulations are judged alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from problems.options import DEG
from trajopt.trajectory import Trajectory

SUCCESS = {"position": 5e-3, "orientation": 0.5 * DEG, "velocity": 1e-3, "violation": 1e-6}


@dataclass(frozen=True)
class Analysis:
    """What a solution x gives.

    Attributes:
        metrics: the table's columns (SI units, rad) and ``success``; see
            :meth:`problems.scenario.ScenarioProblem.metrics`.
        trajectory: the motion on the rollout samples, ``d_min`` per sample (None when only the
            metrics were asked for).
        clearances: (n_pairs, K) clearance of every checked pair at every sample, m; None without
            checks or without the trajectory.
        torques: (K, n_joints) joint torques along the trajectory by free-floating inverse
            dynamics, N·m; None without the trajectory.
    """

    metrics: dict
    trajectory: Trajectory | None = None
    clearances: np.ndarray | None = None
    torques: np.ndarray | None = None


def task_metrics(term_names: list[str], arms: list[str], objective: str, F: float,
                 G: np.ndarray, T: np.ndarray) -> dict:
    """The metrics that one evaluation (F, G, terms T) of x gives, before success."""
    out = {name: float(v) for name, v in zip(term_names, T, strict=True)}
    out["objective"] = out[objective]
    out["F"] = float(F)
    out["violation"] = float(max(0.0, G.max(initial=0.0)))
    out["feasible"] = out["violation"] <= SUCCESS["violation"]
    for key in ("e_p", "e_o", "e_v"):
        values = [out[f"{key}_{a}"] for a in arms if f"{key}_{a}" in out]
        if values:
            out[key] = max(values)
    out.setdefault("d_min", float("nan"))
    return out


def succeeded(m: dict, physical: np.ndarray, phi_f_max: float | None) -> bool:
    """model §4 success of metrics ``m`` with the physical constraint rows ``physical`` (G ≤ 0:
    clearances and limit conditions); ``phi_f_max`` (rad) for a reactionless task, else None."""
    ok = m["e_p"] <= SUCCESS["position"]
    ok &= m.get("e_o", 0.0) <= SUCCESS["orientation"]
    ok &= m.get("e_v", 0.0) <= SUCCESS["velocity"]
    ok &= physical.max(initial=0.0) <= SUCCESS["violation"]
    if phi_f_max is not None:
        ok &= m["phi_f"] / phi_f_max - 1 <= SUCCESS["violation"]
    return bool(ok)
