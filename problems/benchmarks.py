"""Constrained benchmark problems from the literature, with their published optima.

G01, G04, G06, G07, G08, G09 and G24 are from the CEC 2006 suite (Liang et al., "Problem
definitions and evaluation criteria for the CEC 2006 special session on constrained real-parameter
optimization", 2006); the tension/compression spring and the welded beam are the engineering
designs of Coello (2000), with the constraints divided by their limits. All are inequality
constrained, feasible where G ≤ 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from problems.problem import Problem, from_functions

Array = np.ndarray


@dataclass(frozen=True)
class Benchmark:
    """A benchmark: bounds, vectorised objective and constraints, and the best known f*."""

    name: str
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    objective: Callable[[Array], Array]
    constraints: Callable[[Array], Array]
    f_star: float

    def problem(self) -> Problem:
        """The benchmark as a :class:`~problems.problem.Problem`."""
        return from_functions(self.objective, self.constraints, self.lower, self.upper,
                              self.name)

    def solved(self, f: float, feasible: bool) -> bool:
        """Feasible and f − f* ≤ 1e-4 · max(1, |f*|)."""
        return bool(feasible and f - self.f_star <= 1e-4 * max(1.0, abs(self.f_star)))


def _cols(X: Array) -> list[Array]:
    return [X[:, i] for i in range(X.shape[1])]


def g01_f(X):
    x = X
    return 5 * x[:, :4].sum(1) - 5 * (x[:, :4] ** 2).sum(1) - x[:, 4:13].sum(1)


def g01_g(X):
    x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11, x12, _ = _cols(X)
    return np.column_stack([
        2 * x1 + 2 * x2 + x10 + x11 - 10, 2 * x1 + 2 * x3 + x10 + x12 - 10,
        2 * x2 + 2 * x3 + x11 + x12 - 10, -8 * x1 + x10, -8 * x2 + x11, -8 * x3 + x12,
        -2 * x4 - x5 + x10, -2 * x6 - x7 + x11, -2 * x8 - x9 + x12])


def g04_f(X):
    x1, _, x3, _, x5 = _cols(X)
    return 5.3578547 * x3**2 + 0.8356891 * x1 * x5 + 37.293239 * x1 - 40792.141


def g04_g(X):
    x1, x2, x3, x4, x5 = _cols(X)
    u = 85.334407 + 0.0056858 * x2 * x5 + 0.0006262 * x1 * x4 - 0.0022053 * x3 * x5
    v = 80.51249 + 0.0071317 * x2 * x5 + 0.0029955 * x1 * x2 + 0.0021813 * x3**2
    w = 9.300961 + 0.0047026 * x3 * x5 + 0.0012547 * x1 * x3 + 0.0019085 * x3 * x4
    return np.column_stack([u - 92, -u, v - 110, -v + 90, w - 25, -w + 20])


def g06_f(X):
    x1, x2 = _cols(X)
    return (x1 - 10) ** 3 + (x2 - 20) ** 3


def g06_g(X):
    x1, x2 = _cols(X)
    return np.column_stack([-(x1 - 5) ** 2 - (x2 - 5) ** 2 + 100,
                            (x1 - 6) ** 2 + (x2 - 5) ** 2 - 82.81])


def g07_f(X):
    x1, x2, x3, x4, x5, x6, x7, x8, x9, x10 = _cols(X)
    return (x1**2 + x2**2 + x1 * x2 - 14 * x1 - 16 * x2 + (x3 - 10) ** 2 + 4 * (x4 - 5) ** 2
            + (x5 - 3) ** 2 + 2 * (x6 - 1) ** 2 + 5 * x7**2 + 7 * (x8 - 11) ** 2
            + 2 * (x9 - 10) ** 2 + (x10 - 7) ** 2 + 45)


def g07_g(X):
    x1, x2, x3, x4, x5, x6, x7, x8, x9, x10 = _cols(X)
    return np.column_stack([
        -105 + 4 * x1 + 5 * x2 - 3 * x7 + 9 * x8, 10 * x1 - 8 * x2 - 17 * x7 + 2 * x8,
        -8 * x1 + 2 * x2 + 5 * x9 - 2 * x10 - 12,
        3 * (x1 - 2) ** 2 + 4 * (x2 - 3) ** 2 + 2 * x3**2 - 7 * x4 - 120,
        5 * x1**2 + 8 * x2 + (x3 - 6) ** 2 - 2 * x4 - 40,
        x1**2 + 2 * (x2 - 2) ** 2 - 2 * x1 * x2 + 14 * x5 - 6 * x6,
        0.5 * (x1 - 8) ** 2 + 2 * (x2 - 4) ** 2 + 3 * x5**2 - x6 - 30,
        -3 * x1 + 6 * x2 + 12 * (x9 - 8) ** 2 - 7 * x10])


def g08_f(X):
    x1, x2 = _cols(X)
    with np.errstate(divide="ignore", invalid="ignore"):
        return -np.sin(2 * np.pi * x1) ** 3 * np.sin(2 * np.pi * x2) / (x1**3 * (x1 + x2))


def g08_g(X):
    x1, x2 = _cols(X)
    return np.column_stack([x1**2 - x2 + 1, 1 - x1 + (x2 - 4) ** 2])


def g09_f(X):
    x1, x2, x3, x4, x5, x6, x7 = _cols(X)
    return ((x1 - 10) ** 2 + 5 * (x2 - 12) ** 2 + x3**4 + 3 * (x4 - 11) ** 2 + 10 * x5**6
            + 7 * x6**2 + x7**4 - 4 * x6 * x7 - 10 * x6 - 8 * x7)


def g09_g(X):
    x1, x2, x3, x4, x5, x6, x7 = _cols(X)
    return np.column_stack([
        -127 + 2 * x1**2 + 3 * x2**4 + x3 + 4 * x4**2 + 5 * x5,
        -282 + 7 * x1 + 3 * x2 + 10 * x3**2 + x4 - x5,
        -196 + 23 * x1 + x2**2 + 6 * x6**2 - 8 * x7,
        4 * x1**2 + x2**2 - 3 * x1 * x2 + 2 * x3**2 + 5 * x6 - 11 * x7])


def g24_f(X):
    return -X[:, 0] - X[:, 1]


def g24_g(X):
    x1, x2 = _cols(X)
    return np.column_stack([-2 * x1**4 + 8 * x1**3 - 8 * x1**2 + x2 - 2,
                            -4 * x1**4 + 32 * x1**3 - 88 * x1**2 + 96 * x1 + x2 - 36])


def spring_f(X):
    d, D, n = _cols(X)
    return (n + 2) * D * d**2


def spring_g(X):
    d, D, n = _cols(X)
    return np.column_stack([
        1 - D**3 * n / (71785 * d**4),
        (4 * D**2 - d * D) / (12566 * (D * d**3 - d**4)) + 1 / (5108 * d**2) - 1,
        1 - 140.45 * d / (D**2 * n), (d + D) / 1.5 - 1])


WB = {"P": 6000.0, "L": 14.0, "E": 30e6, "G": 12e6, "tau": 13600.0, "sigma": 30000.0,
      "delta": 0.25}


def welded_f(X):
    h, length, t, b = _cols(X)
    return 1.10471 * h**2 * length + 0.04811 * t * b * (14.0 + length)


def welded_g(X):
    h, length, t, b = _cols(X)
    P, L, E, G = WB["P"], WB["L"], WB["E"], WB["G"]
    tau1 = P / (np.sqrt(2) * h * length)
    M = P * (L + length / 2)
    R = np.sqrt(length**2 / 4 + ((h + t) / 2) ** 2)
    J = 2 * (np.sqrt(2) * h * length * (length**2 / 12 + ((h + t) / 2) ** 2))
    tau2 = M * R / J
    tau = np.sqrt(tau1**2 + 2 * tau1 * tau2 * length / (2 * R) + tau2**2)
    sigma = 6 * P * L / (b * t**2)
    delta = 4 * P * L**3 / (E * t**3 * b)
    pc = 4.013 * E * np.sqrt(t**2 * b**6 / 36) / L**2 * (1 - t / (2 * L) * np.sqrt(E / (4 * G)))
    return np.column_stack([
        tau / WB["tau"] - 1, sigma / WB["sigma"] - 1, h - b,
        (0.10471 * h**2 + 0.04811 * t * b * (14.0 + length)) / 5 - 1, (0.125 - h) / 0.125,
        delta / WB["delta"] - 1, 1 - pc / P])


BENCHMARKS: dict[str, Benchmark] = {b.name: b for b in (
    Benchmark("g01", (0.0,) * 13, (1.0,) * 9 + (100.0,) * 3 + (1.0,), g01_f, g01_g, -15.0),
    Benchmark("g04", (78.0, 33.0, 27.0, 27.0, 27.0), (102.0, 45.0, 45.0, 45.0, 45.0),
              g04_f, g04_g, -30665.538671783317),
    Benchmark("g06", (13.0, 0.0), (100.0, 100.0), g06_f, g06_g, -6961.81387558015),
    Benchmark("g07", (-10.0,) * 10, (10.0,) * 10, g07_f, g07_g, 24.30620906818),
    Benchmark("g08", (0.0, 0.0), (10.0, 10.0), g08_f, g08_g, -0.0958250414180359),
    Benchmark("g09", (-10.0,) * 7, (10.0,) * 7, g09_f, g09_g, 680.630057374402),
    Benchmark("g24", (0.0, 0.0), (3.0, 4.0), g24_f, g24_g, -5.50801327159536),
    Benchmark("spring", (0.05, 0.25, 2.0), (2.0, 1.3, 15.0), spring_f, spring_g,
              0.012665232788),
    Benchmark("welded_beam", (0.1, 0.1, 0.1, 0.1), (2.0, 10.0, 10.0, 2.0), welded_f, welded_g,
              1.724852309),
)}
