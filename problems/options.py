"""Scenario options: documented defaults, validated before anything is built."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Options:
    """Options of every scenario (SI units, radians).

    Attributes:
        base: ``"floating"`` or ``"fixed"`` (base held at the origin).
        formulation: ``"constrained"`` (physical objective; task errors as constraints under the
            tolerances) or ``"penalty"`` (one cost Γ = objective / objective_scale +
            penalty_weight · Σ (error / tolerance)²; only limits and collisions as constraints).
        degree: Bézier degree n ≥ 5.
        steps: RK4 steps N of the attitude rollout.
        tf_mode: ``"rule"`` (shortest t_f within the limits), ``"fixed"`` or ``"variable"``.
        tf: execution time of the ``"fixed"`` mode, s.
        t_min: floor of the ``"rule"`` mode, s.
        tf_bounds: bounds of t_f in the ``"variable"`` mode (and of the NLP's t_f), s.
        position_tol: end-effector position tolerance of the task constraints, m.
        orientation_tol: end-effector orientation tolerance, rad.
        velocity_tol: end-effector linear-velocity tolerance (capture), m/s.
        phi_f_max: bound on the final attitude disturbance Φ_f (reactionless), rad.
        d_safe: required capsule clearance, m.
        check_times: number of evenly spaced collision-check times (t = 0 and t_f included).
        penalty_weight: weight of the squared normalised task errors in the penalty cost.
        objective_scale: divisor of the objective in the penalty cost (default (1°)² for
            Φ_int, 100 s for t_f) and in the constrained NLP's cost (default (1°)², 1 s).
        threads: threads of batched evaluation (default: the number of CPUs).
        compiled: evaluate through generated C code (True) or CasADi's virtual machine.
    """

    base: str = "floating"
    formulation: str = "constrained"
    degree: int = 7
    steps: int = 50
    tf_mode: str = "rule"
    tf: float | None = None
    t_min: float = 1.0
    tf_bounds: tuple[float, float] = (1.0, 600.0)
    position_tol: float = 2.5e-3
    orientation_tol: float = 0.25 * DEG
    velocity_tol: float = 0.5e-3
    phi_f_max: float = 0.1 * DEG
    d_safe: float = 0.05
    check_times: int = 21
    penalty_weight: float = 100.0
    objective_scale: float | None = None
    threads: int | None = None
    compiled: bool = True


CHOICES = {"base": ("floating", "fixed"), "formulation": ("constrained", "penalty"),
           "tf_mode": ("rule", "fixed", "variable")}
INTEGERS = {"degree": 5, "steps": 1, "check_times": 2}  # name -> minimum
POSITIVE = ("t_min", "position_tol", "orientation_tol", "velocity_tol", "phi_f_max",
            "penalty_weight")
NAMES = tuple(f.name for f in fields(Options))


def make_options(defaults: dict, user: dict) -> Options:
    """Options from scenario defaults and user values; errors name the option and the value."""
    unknown = sorted(set(user) - set(NAMES))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown}; valid options: {list(NAMES)}")
    opts = replace(Options(), **{**defaults, **user})
    for name, valid in CHOICES.items():
        if getattr(opts, name) not in valid:
            raise ValueError(f"option {name} must be one of {list(valid)}, "
                             f"got {getattr(opts, name)!r}")
    for name, minimum in INTEGERS.items():
        value = getattr(opts, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ValueError(f"option {name} must be an integer >= {minimum}, got {value!r}")
    for name in POSITIVE:
        _positive(name, getattr(opts, name))
    _positive("d_safe", opts.d_safe, allow_zero=True)
    if opts.objective_scale is not None:
        _positive("objective_scale", opts.objective_scale)
    if opts.tf is not None:
        _positive("tf", opts.tf)
    if opts.tf_mode == "fixed" and opts.tf is None:
        raise ValueError("option tf is required when tf_mode is 'fixed'")
    lo, hi = _pair("tf_bounds", opts.tf_bounds)
    if not 0 < lo < hi:
        raise ValueError(f"option tf_bounds must satisfy 0 < lower < upper, got {opts.tf_bounds!r}")
    if opts.threads is not None and (isinstance(opts.threads, bool)
                                     or not isinstance(opts.threads, int) or opts.threads < 1):
        raise ValueError(f"option threads must be an integer >= 1, got {opts.threads!r}")
    if not isinstance(opts.compiled, bool):
        raise ValueError(f"option compiled must be True or False, got {opts.compiled!r}")
    return replace(opts, tf_bounds=(lo, hi))


def _positive(name: str, value, allow_zero: bool = False) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"option {name} must be a {kind} finite number, got {value!r}")


def _pair(name: str, value) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"option {name} must be a (lower, upper) pair, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"option {name} must be finite, got {value!r}")
    return lo, hi
