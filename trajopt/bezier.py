"""Bézier joint trajectories (model §3): basis, boundary conditions, decision vector, limits.

Time is normalised, τ = t / t_f ∈ [0, 1]. Joint j follows θ_j(τ) = Σ_k C(n,k)(1−τ)^{n−k} τ^k P_{j,k}
with control points P (n_joints × (n+1), rad). The decision vector x holds, joint after joint, the
free control points of that joint (P₃ … P_{n−3}, the free terminal points, then θ_f = P_n) and, in
the ``"variable"`` time mode, t_f (s) as its last entry. ``control_points`` is an affine map of x,
so it works on numbers (a batch of rows) and on CasADi symbols alike.

The numbers of a task — θ₀, the fixed t_f, the rule's floor t_min — are :class:`CurveNumbers`;
the symbolic methods take them as CasADi symbols too, so that compiled code does not depend on
them (by default they are the family's own floats).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import casadi as ca
import numpy as np

from trajopt import libm

END_MODES = ("rest", "velocity", "free")
TF_MODES = ("rule", "fixed", "variable")
MIN_DEGREE = 5


@dataclass(frozen=True)
class CurveNumbers:
    """The numbers of a family that vary from task to task: floats, or CasADi symbols in
    expressions.

    Attributes:
        theta0: initial joint angles θ₀, rad (n_joints).
        tf: the execution time of the ``"fixed"`` mode, s (None in other modes).
        t_min: floor of the ``"rule"`` mode, s.
    """

    theta0: np.ndarray | ca.MX
    tf: float | ca.MX | None
    t_min: float | ca.MX


def bernstein(degree: int, tau: np.ndarray) -> np.ndarray:
    """Bernstein basis b_{k,n}(τ) as a ((degree+1) × len(τ)) matrix (its powers by the C
    library's ``pow``, the same bits on every processor: :mod:`trajopt.libm`)."""
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    k = np.arange(degree + 1)[:, None]
    coeff = np.array([comb(degree, i) for i in range(degree + 1)], dtype=float)[:, None]
    return coeff * libm.power(1.0 - tau, degree - k) * libm.power(tau, k)


def derivative_basis(degree: int, tau: np.ndarray, order: int) -> np.ndarray:
    """Matrix D with d^order θ/dτ^order = P @ D; shape ((degree+1) × len(τ)).

    From d/dτ Σ P_k b_{k,n} = Σ n ΔP_k b_{k,n−1}, applied ``order`` times.
    """
    return difference_matrix(degree, order) @ bernstein(degree - order, tau)


def difference_matrix(degree: int, order: int) -> np.ndarray:
    """Matrix Δ with (P @ Δ)[:, k] = n(n−1)…(n−order+1) Δ^order P_k; shape (n+1) × (n+1−order)."""
    out = np.eye(degree + 1)
    for m in range(order):
        size = degree + 1 - m
        d = np.zeros((size, size - 1))
        d[np.arange(size - 1), np.arange(size - 1)] = -(degree - m)
        d[np.arange(1, size), np.arange(size - 1)] = degree - m
        out = out @ d
    return out


class BezierJoints:
    """The joint-space Bézier family of one problem.

    Args:
        theta0: initial joint angles θ₀, rad, shape (n_joints,).
        lower, upper: joint range, rad.
        vel_limit, acc_limit: |θ̇| and |θ̈| bounds, rad/s and rad/s².
        degree: Bézier degree n ≥ 5 (default 7).
        end: ``"rest"`` (θ̇ = θ̈ = 0 at t_f), ``"velocity"`` (P_{n−1} free, zero terminal
            acceleration: the final velocity is n(P_n − P_{n−1})/t_f) or ``"free"`` (P_{n−2} and
            P_{n−1} free).
        tf_mode: ``"rule"`` (shortest t_f that meets the velocity and acceleration conditions,
            floored at ``t_min``), ``"fixed"`` (t_f = ``tf``) or ``"variable"`` (t_f is the last
            decision variable, bounded by ``tf_bounds``).
        tf: the execution time of the ``"fixed"`` mode, s.
        t_min: floor of the ``"rule"`` mode, s.
        tf_bounds: (lower, upper) bounds of t_f in the ``"variable"`` mode, s.
    """

    def __init__(
        self,
        theta0: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        vel_limit: np.ndarray,
        acc_limit: np.ndarray,
        degree: int = 7,
        end: str = "rest",
        tf_mode: str = "rule",
        tf: float | None = None,
        t_min: float = 1.0,
        tf_bounds: tuple[float, float] = (1.0, 600.0),
    ) -> None:
        if isinstance(degree, bool) or not isinstance(degree, int | np.integer) \
                or degree < MIN_DEGREE:
            raise ValueError(f"degree must be an integer >= {MIN_DEGREE}, got {degree!r}")
        if end not in END_MODES:
            raise ValueError(f"unknown end mode {end!r}; valid: {list(END_MODES)}")
        if tf_mode not in TF_MODES:
            raise ValueError(f"unknown tf_mode {tf_mode!r}; valid: {list(TF_MODES)}")
        self.theta0 = _vector("theta0", theta0)
        n_j = self.theta0.size
        self.lower = _vector("lower", lower, n_j)
        self.upper = _vector("upper", upper, n_j)
        self.vel_limit = _vector("vel_limit", vel_limit, n_j, positive=True)
        self.acc_limit = _vector("acc_limit", acc_limit, n_j, positive=True)
        if np.any(self.theta0 < self.lower) or np.any(self.theta0 > self.upper):
            raise ValueError(f"theta0 is outside the joint range: {self.theta0!r}")
        if tf_mode == "fixed" and not (tf is not None and np.isfinite(tf) and tf > 0):
            raise ValueError(f"tf must be positive and finite in the 'fixed' mode, got {tf!r}")
        if not (np.isfinite(t_min) and t_min > 0):
            raise ValueError(f"t_min must be positive and finite, got {t_min!r}")
        lo, hi = tf_bounds
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
            raise ValueError(f"tf_bounds must satisfy 0 < lower < upper, got {tf_bounds!r}")
        self.degree, self.end, self.tf_mode = int(degree), end, tf_mode
        self.tf, self.t_min, self.tf_bounds = tf, float(t_min), (float(lo), float(hi))
        self.numbers = CurveNumbers(self.theta0, tf, self.t_min)
        self.n_joints = n_j
        self._build_maps()

    # -- decision vector ----------------------------------------------------------------------

    def _free_indices(self) -> list[int]:
        n = self.degree
        first_end = {"rest": n, "velocity": n - 1, "free": n - 2}[self.end]
        return list(range(3, n - 2)) + list(range(first_end, n + 1))

    def _build_maps(self) -> None:
        n, n_j = self.degree, self.n_joints
        free = self._free_indices()
        self.n_free = len(free)
        self.n_var = n_j * self.n_free + (self.tf_mode == "variable")
        # P (row-major, joint j point k at j*(n+1)+k) = M x + c, c = C θ₀ (copies of θ₀)
        m = np.zeros((n_j * (n + 1), self.n_var))
        start = np.zeros((n_j * (n + 1), n_j))
        for j in range(n_j):
            row = j * (n + 1)
            col = {k: j * self.n_free + i for i, k in enumerate(free)}
            for k in range(n + 1):
                if k in col:
                    m[row + k, col[k]] = 1.0
                elif k <= 2:
                    start[row + k, j] = 1.0
            if self.end == "rest":
                m[row + n - 2] = m[row + n - 1] = m[row + n]
            elif self.end == "velocity":
                m[row + n - 2] = 2 * m[row + n - 1] - m[row + n]
        self._m, self._start = m, start
        self._c = start @ self.theta0
        self._derived = [j * (n + 1) + k for j in range(n_j) for k in range(3, n + 1)
                         if k not in free]
        self._hull = self._hull_rows()
        self._lower_x = np.concatenate([np.repeat(self.lower, self.n_free),
                                        [self.tf_bounds[0]] * (self.tf_mode == "variable")])
        self._upper_x = np.concatenate([np.repeat(self.upper, self.n_free),
                                        [self.tf_bounds[1]] * (self.tf_mode == "variable")])

    def _hull_rows(self) -> list[tuple[np.ndarray, object, int]]:
        """The hull conditions as groups (A, b, p): rows (A x + b(θ₀))/t_f^p − 1 ≤ 0, with
        b a function of θ₀ (numbers or a CasADi symbol)."""
        n, n_j, m, start = self.degree, self.n_joints, self._m, self._start
        groups = []
        if self._derived:  # range of the control points that are not entries of x
            span = np.repeat(self.upper - self.lower, n + 1)[self._derived]
            lo = np.repeat(self.lower, n + 1)[self._derived]
            hi = np.repeat(self.upper, n + 1)[self._derived]
            on = start[self._derived]

            def ranges(theta0, on=on, lo=lo, hi=hi, span=span):
                b = _product(on, theta0)
                return _stack([(b - lo) / span, (hi - b) / span])

            a = m[self._derived] / span[:, None]
            groups.append((np.vstack([a, -a]), ranges, 0))
        for order, limit in ((1, self.vel_limit), (2, self.acc_limit)):
            op = np.kron(np.eye(n_j), difference_matrix(n, order).T)
            keep = np.flatnonzero(np.abs(op @ m).sum(axis=1) > 0)
            lim = np.repeat(limit, n + 1 - order)[keep]
            a, on = op[keep] @ m / lim[:, None], op[keep] @ start

            def rates(theta0, on=on, lim=lim):
                b = _product(on, theta0) / lim
                return _stack([b, -b])

            groups.append((np.vstack([a, -a]), rates, order))
        return groups

    @property
    def lower_bounds(self) -> np.ndarray:
        """Box lower bound of x: the joint range for every control point (and t_f bounds)."""
        return self._lower_x.copy()

    @property
    def upper_bounds(self) -> np.ndarray:
        """Box upper bound of x."""
        return self._upper_x.copy()

    def control_points(self, x, numbers: CurveNumbers | None = None):
        """Control points of x.

        For a numpy batch X (m × n_var) returns P of shape (m, n_joints, n+1); for a 1-D numpy x
        (n_joints, n+1); for a CasADi column x an (n_joints × (n+1)) CasADi matrix, from θ₀ of
        ``numbers`` (default :attr:`numbers`).
        """
        if isinstance(x, ca.SX | ca.MX | ca.DM):
            theta0 = (numbers or self.numbers).theta0
            c = ca.DM(self._c) if isinstance(theta0, np.ndarray) else _product(self._start,
                                                                               theta0)
            flat = ca.mtimes(ca.sparsify(ca.DM(self._m)), x) + c
            return ca.reshape(flat, self.degree + 1, self.n_joints).T
        x = np.asarray(x, dtype=float)
        flat = x @ self._m.T + self._c
        return flat.reshape(x.shape[:-1] + (self.n_joints, self.degree + 1))

    def _sample_rows(self, tau: np.ndarray, order: int) -> np.ndarray:
        """L (len(τ) × n_joints × n_var) with dᵒʳᵈᵉʳθ_j/dτᵒʳᵈᵉʳ(τ_t) = L[t, j] @ x + θ₀'s part:
        the dense basis composed with the affine map x → P (3 terms instead of 8 per joint and
        time for rest-to-rest curves of degree 7)."""
        m = self._m.reshape(self.n_joints, self.degree + 1, -1)  # P[j, k] = m[j, k] @ x + c
        basis = derivative_basis(self.degree, np.asarray(tau, dtype=float), order)
        return np.einsum("kt,jkv->tjv", basis, m)

    def sample_kernel(self, *samples: tuple[np.ndarray, int]) -> ca.Function:
        """(x, offset) → for each (τ, order) of ``samples`` dᵒʳᵈᵉʳθ/dτᵒʳᵈᵉʳ at the normalised
        times τ (n_joints × len(τ)), as one kernel; ``offset`` is θ₀'s part of them,
        :meth:`sample_offsets` (a number of the task, not an expression: derivatives then
        never visit it).

        Each sample of a joint sums over that joint's variables only (:meth:`_sample_rows`).
        The kernel is one sparse matrix product (MX): its C is a loop over a table of
        coefficients, where scalar (SX) code would be thousands of statements, more than half
        of a dual-arm evaluator's C. :meth:`sample_loops` is the same sums for code that is not
        differentiated.
        """
        x = ca.MX.sym("x", self.n_var)
        offset = ca.MX.sym("offset", sum(self.n_joints * len(tau) for tau, _ in samples))
        out, at = [], 0
        for tau, order in samples:
            lin = self._sample_rows(tau, order)
            size = lin.shape[0] * lin.shape[1]
            out.append(ca.reshape(ca.mtimes(ca.sparsify(ca.DM(lin.reshape(size, self.n_var))), x)
                                  + offset[at:at + size], self.n_joints, lin.shape[0]))
            at += size
        return ca.Function("bezier_samples", [x, offset], out)

    def sample_loops(self, *samples: tuple[np.ndarray, int]) -> ca.Function:
        """:meth:`sample_kernel` as C loops over the times and the joints, for code generation
        only (a ``Function.jit`` body: no derivatives, no VM): every joint's samples take the
        same coefficients of its own variables, so each run of times with the same nonzero
        terms is one loop over a table, which gcc vectorises over the joints. The sums are
        those of the sparse product, term for term in the same order (its exact zeros left
        out), so the values are its bits; CasADi's sparse loop (index loads per product) and
        the same sums as scalar statements ran slower, and the statements took gcc seconds.
        """
        n_j, n_s = self.n_joints, self.n_free
        lines = ["int t, j, s;", f"casadi_real xs[{n_s}][{n_j}];",
                 f"for (j = 0; j < {n_j}; ++j) for (s = 0; s < {n_s}; ++s) "
                 f"xs[s][j] = i0[j * {n_s} + s];"]
        outs, at = [], 0
        for b, (tau, order) in enumerate(samples):
            lin = self._sample_rows(tau, order)
            n_t = lin.shape[0]
            runs: list[list] = []  # [first time, last time + 1, the slots with a term]
            for t in range(n_t):
                first = np.flatnonzero(lin[t, 0])  # joint 0's variables are x[0:n_free]
                slots = tuple(int(v) for v in first)
                for j in range(n_j):  # x holds joint after joint the same free points
                    if not (np.array_equal(np.flatnonzero(lin[t, j]), first + j * n_s)
                            and np.array_equal(lin[t, j, first + j * n_s], lin[t, 0, first])):
                        raise RuntimeError(f"joint {j} at sample {t} has terms of its own")
                if runs and runs[-1][2] == slots:
                    runs[-1][1] = t + 1
                else:
                    runs.append([t, t + 1, slots])
            for r, (t0, t1, slots) in enumerate(runs):
                terms = []
                for q, v in enumerate(slots):
                    values = ", ".join(repr(float(lin[t, 0, v])) for t in range(t0, t1))
                    lines.append(f"static const casadi_real a{b}_{r}_{q}[{t1 - t0}] = "
                                 f"{{{values}}};")
                    terms.append(f"a{b}_{r}_{q}[t - {t0}] * xs[{v}][j]")
                lines.append(f"for (t = {t0}; t < {t1}; ++t) for (j = 0; j < {n_j}; ++j) "
                             f"o{b}[t * {n_j} + j] = "
                             + " + ".join([*terms, f"i1[{at} + t * {n_j} + j]"]) + ";")
            outs.append(ca.Sparsity.dense(n_j, n_t))
            at += n_j * n_t
        return ca.Function.jit("bezier_samples_loops", "\n".join(lines), ["i0", "i1"],
                               [f"o{b}" for b in range(len(samples))],
                               [ca.Sparsity.dense(self.n_var, 1), ca.Sparsity.dense(at, 1)],
                               outs, {"jit": False})

    def sample_offsets(self, *samples: tuple[np.ndarray, int],
                       theta0: np.ndarray | None = None) -> np.ndarray:
        """The ``offset`` input of :meth:`sample_kernel` for θ₀ (default :attr:`theta0`):
        Σ_k b_k(τ) c_k over the control points c that are copies of θ₀, for each sample."""
        theta0 = self.theta0 if theta0 is None else _vector("theta0", theta0, self.n_joints)
        c = (self._start @ theta0).reshape(self.n_joints, self.degree + 1)
        return np.concatenate([
            np.einsum("kt,jk->tj", derivative_basis(self.degree, np.asarray(tau, dtype=float),
                                                    order), c).reshape(-1)
            for tau, order in samples])

    def decision_vector(self, control_points: np.ndarray, tf: float | None = None) -> np.ndarray:
        """The x whose control points are ``control_points`` (left inverse of the affine map)."""
        p = np.asarray(control_points, dtype=float).reshape(-1)
        x = np.linalg.lstsq(self._m[:, : self.n_joints * self.n_free],
                            p - self._c, rcond=None)[0]
        if self.tf_mode == "variable":
            if tf is None:
                raise ValueError("tf is required in the 'variable' time mode")
            x = np.append(x, tf)
        return x

    def straight_line(self, theta_f: np.ndarray, tf: float | None = None) -> np.ndarray:
        """x of the rest-to-rest curve whose free points lie on the line from θ₀ to θ_f."""
        n = self.degree
        theta_f = _vector("theta_f", theta_f, self.n_joints)
        s = np.clip((np.arange(n + 1) - 2) / (n - 4), 0.0, 1.0)
        p = self.theta0[:, None] + (theta_f - self.theta0)[:, None] * s[None, :]
        return self.decision_vector(p, tf)

    # -- execution time and limits -----------------------------------------------------------

    def tf_rule(self, control_points, numbers: CurveNumbers | None = None):
        """Shortest t_f (s) meeting the convex-hull velocity and acceleration conditions.

        Numpy ``control_points`` of shape (..., n_joints, n+1) give shape (...); a CasADi
        (n_joints × (n+1)) matrix gives a (non-smooth) expression, floored at t_min of
        ``numbers`` (default :attr:`numbers`).
        """
        if isinstance(control_points, ca.SX | ca.MX):
            p = control_points
            vel = ca.fabs(ca.mtimes(p, ca.DM(difference_matrix(self.degree, 1))))
            acc = ca.fabs(ca.mtimes(p, ca.DM(difference_matrix(self.degree, 2))))
            need = ca.fmax(ca.mmax(vel / ca.repmat(ca.DM(self.vel_limit), 1, vel.shape[1])),
                           ca.sqrt(ca.mmax(acc / ca.repmat(ca.DM(self.acc_limit), 1,
                                                           acc.shape[1]))))
            return ca.fmax(need, (numbers or self.numbers).t_min)
        p = np.asarray(control_points, dtype=float)
        vel = np.abs(p @ difference_matrix(self.degree, 1)) / self.vel_limit[:, None]
        acc = np.sqrt(np.abs(p @ difference_matrix(self.degree, 2)) / self.acc_limit[:, None])
        need = np.maximum(vel.max(axis=(-1, -2)), acc.max(axis=(-1, -2)))
        return np.maximum(need, self.t_min)

    def execution_time(self, x, numbers: CurveNumbers | None = None):
        """t_f (s) of x by the time mode: a float per row for numpy, an expression for CasADi
        (in the ``"rule"`` mode a non-smooth one: an NLP should treat t_f as a variable) from
        ``numbers`` (default :attr:`numbers`)."""
        symbolic = isinstance(x, ca.SX | ca.MX)
        if self.tf_mode == "variable":
            return x[-1] if symbolic else np.asarray(x)[..., -1]
        if self.tf_mode == "fixed":
            return (numbers or self.numbers).tf if symbolic \
                else np.full(np.asarray(x).shape[:-1], float(self.tf))
        return self.tf_rule(self.control_points(x, numbers), numbers)

    def hull_conditions(self, x, tf=None, numbers: CurveNumbers | None = None):
        """Convex-hull sufficient conditions of the limits, feasible where ≤ 0 (dimensionless).

        Rows: range of the derived control points (``(P − ub)/span`` and ``(lb − P)/span``; the free
        ones are box bounds of x), ``±nΔP/(t_f θ̇_max) − 1`` and ``±n(n−1)Δ²P/(t_f² θ̈_max) − 1``,
        leaving out rows that are zero for every x. In the ``"rule"`` mode the velocity and
        acceleration rows hold by construction. Numpy batch (m × n_var) → (m × n_rows).
        ``tf`` overrides the execution time of the mode (an NLP treats t_f as a variable);
        symbolic rows take θ₀ and t_f from ``numbers`` (default :attr:`numbers`).
        """
        symbolic = isinstance(x, ca.SX | ca.MX)
        tf = self.execution_time(x, numbers) if tf is None else tf
        theta0 = (numbers or self.numbers).theta0 if symbolic else self.theta0
        rows = []
        for a, offset, power in self._hull:
            b = offset(theta0)
            if symbolic:
                b = ca.DM(b) if isinstance(b, np.ndarray) else b
                rows.append((ca.mtimes(ca.sparsify(ca.DM(a)), x) + b) / tf**power - 1)
            else:
                lin = np.asarray(x, dtype=float) @ a.T + b
                rows.append(lin / np.asarray(tf, dtype=float)[..., None] ** power - 1)
        return ca.vertcat(*rows) if symbolic else np.concatenate(rows, axis=-1)

    # -- sampling -----------------------------------------------------------------------------

    def sample(self, control_points: np.ndarray, tf: float, tau: np.ndarray):
        """θ (rad), θ̇ (rad/s), θ̈ (rad/s²) at normalised times τ, each (len(τ), n_joints)."""
        p = np.asarray(control_points, dtype=float)
        return tuple((p @ derivative_basis(self.degree, tau, order)).T / tf**order
                     for order in range(3))

    def motion(self, control_points: np.ndarray, tf: float):
        """θ(t) as a function of time t ∈ [0, tf] (s): t ↦ (θ, θ̇, θ̈), each (n_joints,)."""
        def at(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return tuple(a[0] for a in self.sample(control_points, tf, np.array([t / tf])))

        return at


def _product(matrix: np.ndarray, v):
    """matrix @ v for a numpy vector or a CasADi column (a sparse product: rows of one entry
    give that entry's exact product)."""
    if isinstance(v, np.ndarray):
        return matrix @ v
    return ca.mtimes(ca.sparsify(ca.DM(matrix)), v)


def _stack(parts: list):
    """Vertical concatenation of numpy vectors or CasADi columns."""
    if all(isinstance(p, np.ndarray) for p in parts):
        return np.concatenate(parts)
    return ca.vertcat(*parts)


def _vector(field: str, value, size: int | None = None, positive: bool = False) -> np.ndarray:
    """A finite float vector, broadcast to ``size``; ValueError naming ``field`` otherwise."""
    arr = np.asarray(value, dtype=float)
    if size is not None:
        if arr.ndim > 1 or (arr.ndim == 1 and arr.size not in (1, size)):
            raise ValueError(f"{field} must have {size} entries, got shape {arr.shape}")
        arr = np.broadcast_to(arr.ravel() if arr.ndim else arr, (size,)).copy()
    elif arr.ndim != 1:
        raise ValueError(f"{field} must be a 1-D vector, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{field} must be finite, got {arr!r}")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{field} must be positive, got {arr!r}")
    return arr
