"""Scenario options, in three groups, each checked once where it is defined.

* :class:`TaskOptions` — what counts as done: base mode, formulation, tolerances, clearance;
* :class:`TranscriptionOptions` — how the motion is transcribed: Bézier degree, rollout steps,
  t_f mode, collision-check times;
* :class:`ExecutionOptions` — how it is computed: threads, compiled code or CasADi's VM.

:class:`Options` holds one of each and reads their fields as its own (``options.steps``);
:func:`make_options` builds it from a flat mapping, as ``problems.get(name, **options)`` takes it.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields

from trajopt import checks

DEG = math.pi / 180.0


@dataclass(frozen=True)
class TaskOptions:
    """What the task asks (SI units, radians).

    Attributes:
        base: ``"floating"`` or ``"fixed"`` (base held at the origin).
        formulation: ``"constrained"`` (physical objective; task errors as constraints under the
            tolerances) or ``"penalty"`` (one cost Γ = objective / objective_scale +
            penalty_weight · Σ (error / tolerance)²; only limits and collisions as constraints).
        position_tol: end-effector position tolerance of the task constraints, m.
        orientation_tol: end-effector orientation tolerance, rad.
        velocity_tol: end-effector linear-velocity tolerance (capture), m/s.
        phi_f_max: bound on the final attitude disturbance Φ_f (reactionless), rad.
        d_safe: required capsule clearance, m.
        penalty_weight: weight of the squared normalised task errors in the penalty cost.
        objective_scale: divisor of the objective in the penalty cost (default (1°)² for
            Φ_int, 100 s for t_f) and in the constrained NLP's cost (default (1°)², 1 s).
    """

    base: str = "floating"
    formulation: str = "constrained"
    position_tol: float = 2.5e-3
    orientation_tol: float = 0.25 * DEG
    velocity_tol: float = 0.5e-3
    phi_f_max: float = 0.1 * DEG
    d_safe: float = 0.05
    penalty_weight: float = 100.0
    objective_scale: float | None = None

    def __post_init__(self) -> None:
        checks.choice("base", self.base, ("floating", "fixed"))
        checks.choice("formulation", self.formulation, ("constrained", "penalty"))
        for name in ("position_tol", "orientation_tol", "velocity_tol", "phi_f_max",
                     "penalty_weight"):
            checks.number(name, getattr(self, name))
        checks.number("d_safe", self.d_safe, strict=False)
        if self.objective_scale is not None:
            checks.number("objective_scale", self.objective_scale)


@dataclass(frozen=True)
class TranscriptionOptions:
    """How the motion is transcribed (model §3).

    Attributes:
        degree: Bézier degree n ≥ 5.
        steps: integrator steps N of the attitude rollout (:mod:`trajopt.rollout`: 9
            evaluations of ω_b each, a 6th-order Magnus step between consecutive ones). The
            default 8 keeps the final attitude within 1e-8 rad of a converged reference on
            joint paths drawn uniformly from the box, which reverse several times (at worst
            5.2e-9 rad on 1,000 such points).
        tf_mode: ``"rule"`` (shortest t_f within the limits), ``"fixed"`` or ``"variable"``.
        tf: execution time of the ``"fixed"`` mode, s.
        t_min: floor of the ``"rule"`` mode, s.
        tf_bounds: bounds of t_f in the ``"variable"`` mode (and of the NLP's t_f), s.
        check_times: number of evenly spaced collision-check times (t = 0 and t_f included).
    """

    degree: int = 7
    steps: int = 8
    tf_mode: str = "rule"
    tf: float | None = None
    t_min: float = 1.0
    tf_bounds: tuple[float, float] = (1.0, 600.0)
    check_times: int = 21

    def __post_init__(self) -> None:
        checks.integer("degree", self.degree, 5, maximum=30)
        checks.integer("steps", self.steps, 1, maximum=2000)
        checks.integer("check_times", self.check_times, 2, maximum=1000)
        checks.choice("tf_mode", self.tf_mode, ("rule", "fixed", "variable"))
        checks.number("t_min", self.t_min)
        if self.tf is not None:
            checks.number("tf", self.tf)
        if self.tf_mode == "fixed" and self.tf is None:
            raise ValueError("option tf is required when tf_mode is 'fixed'")
        if self.tf_mode != "fixed" and self.tf is not None:
            raise ValueError(f"option tf is used only when tf_mode is 'fixed', got "
                             f"tf={self.tf!r} with tf_mode={self.tf_mode!r}")
        lo, hi = checks.pair("tf_bounds", self.tf_bounds)
        if not 0 < lo < hi:
            raise ValueError(f"option tf_bounds must satisfy 0 < lower < upper, got "
                             f"{self.tf_bounds!r}")
        object.__setattr__(self, "tf_bounds", (lo, hi))


@dataclass(frozen=True)
class ExecutionOptions:
    """How the problem is computed.

    Attributes:
        threads: threads of batched evaluation, and of an IPOPT solve's Hessian (two
            from 2) (default: the number of CPUs).
        compiled: evaluate through generated C code (True) or CasADi's virtual machine.
    """

    threads: int | None = None
    compiled: bool = True

    def __post_init__(self) -> None:
        if self.threads is not None:
            checks.integer("threads", self.threads, 1)
        if not isinstance(self.compiled, bool):
            raise ValueError(f"option compiled must be True or False, got {self.compiled!r}")


GROUPS = {"task": TaskOptions, "transcription": TranscriptionOptions,
          "execution": ExecutionOptions}
NAMES = tuple(f.name for group in GROUPS.values() for f in fields(group))


@dataclass(frozen=True)
class Options:
    """Every option of a scenario problem: the three groups, whose fields read as its own
    (``options.degree`` is ``options.transcription.degree``). See each group for the fields."""

    task: TaskOptions = field(default_factory=TaskOptions)
    transcription: TranscriptionOptions = field(default_factory=TranscriptionOptions)
    execution: ExecutionOptions = field(default_factory=ExecutionOptions)

    def __getattr__(self, name: str):
        if name in NAMES:
            for group in GROUPS:
                part = self.__dict__.get(group)
                if part is not None and name in part.__dataclass_fields__:
                    return getattr(part, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


def make_options(defaults: dict, user: dict) -> Options:
    """Options from scenario defaults and user values; errors name the option and the value."""
    unknown = sorted(set(user) - set(NAMES))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown}; valid options: {list(NAMES)}")
    merged = {**defaults, **user}
    for name, value in merged.items():  # numpy integers (np.int64(20)) count as integers
        if isinstance(value, numbers.Integral) and not isinstance(value, bool | int):
            merged[name] = int(value)
    return Options(**{group: cls(**{f.name: merged[f.name] for f in fields(cls)
                                    if f.name in merged})
                      for group, cls in GROUPS.items()})
