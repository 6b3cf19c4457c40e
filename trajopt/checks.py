"""Checks of options, one home for problems and solvers: errors name the option and the value,
before any work."""

from __future__ import annotations

import math
import numbers


def merge(solver: str, defaults: dict, given: dict) -> dict:
    """``defaults`` updated by ``given``; unknown names raise a ValueError listing valid ones."""
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"unknown {solver} option(s) {unknown}; valid options: "
                         f"{sorted(defaults)}")
    return {**defaults, **given}


def integer(name: str, value, minimum: int, optional: bool = False,
            maximum: int | None = None) -> None:
    """``value`` is an int ≥ ``minimum`` (and ≤ ``maximum``; or None when ``optional``)."""
    if optional and value is None:
        return
    ok = not isinstance(value, bool) and isinstance(value, int) and value >= minimum
    if not ok or (maximum is not None and value > maximum):
        span = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise ValueError(f"option {name} must be an integer {span}, got {value!r}")


def number(name: str, value, minimum: float = 0.0, strict: bool = True,
           optional: bool = False, maximum: float = math.inf) -> None:
    """``value`` is a finite real above (or at, when not ``strict``) ``minimum``."""
    if optional and value is None:
        return
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < minimum or (strict and value == minimum) or value > maximum:
        bound = f"> {minimum}" if strict else f">= {minimum}"
        upper = f" and <= {maximum}" if math.isfinite(maximum) else ""
        raise ValueError(f"option {name} must be a finite number {bound}{upper}, got {value!r}")


def boolean(name: str, value) -> None:
    """``value`` is True or False (not a string such as ``"False"``, which would count as
    true)."""
    if not isinstance(value, bool):
        raise ValueError(f"option {name} must be True or False, got {value!r}")


def seed(value) -> int | None:
    """A solve's seed: None or an integer >= 0 (numpy integers too), as an int."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise ValueError(f"seed must be None or an integer >= 0, got {value!r}")
    return int(value)


def choice(name: str, value, valid: tuple[str, ...]) -> None:
    """``value`` is one of ``valid``."""
    if value not in valid:
        raise ValueError(f"option {name} must be one of {list(valid)}, got {value!r}")


def pair(name: str, value) -> tuple[float, float]:
    """``value`` as a finite (lower, upper) pair of floats."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"option {name} must be a (lower, upper) pair, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"option {name} must be finite, got {value!r}")
    return lo, hi
