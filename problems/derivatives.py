"""The NLP's exact derivatives by the chain rule through its costly kernels (model §6).

CasADi differentiates an NLP as one graph: its Lagrangian Hessian is a forward sweep over the
adjoint sweep per decision variable, and every sweep runs every kernel again, so the ω_b kernel
at the sN Gauss nodes and the clearance kernel at the check times are differentiated once per
variable. Here these kernels are *lifted*: the cost and the rows are first built with a symbol ℓ
in place of each mapped kernel's output (f̃(z, ℓ), g̃(z, ℓ)), the kernel's inputs u(z) being
linear in z (Bézier samples). With ℓ = κ(u(z)), D = ∂ℓ/∂z = blockdiag(∂κ/∂u) ∂u/∂z and
U = ∂u/∂z:

* ∇f = ∂f̃/∂z + Dᵀ ∂f̃/∂ℓ, and ∂g/∂z = ∂g̃/∂z + ∂g̃/∂ℓ D, taken as the Jacobian in δ of
  g̃(z + δ, ℓ + D δ) (one forward sweep per variable, where ∂g̃/∂ℓ would take one per entry of
  ℓ);
* ∇²L = Tᵀ ∇²L̃ T + Uᵀ blockdiag(∇²_u (a_cᵀ κ(u_c))) U, with L̃ = λ_f f̃ + λ_gᵀ g̃,
  T = [I; D] and a_c = ∂L̃/∂ℓ_c at each column c (sample) of the kernel's map (T leaves out
  the ℓ that L̃ is linear in, the clearances: they have no part in ∇²L̃).

Each kernel's Jacobian and weighted Hessian are SX expressions of its few inputs (28 for ω_b,
n for the clearances), and the rest of the graph (the attitude steps, the end poses, the hull
rows) is what CasADi still differentiates along the z directions. The result is the same
derivative, summed in another order: equal to rounding (tests compare both).

The Hessian may be taken of other terms than f and g, with the same rows: a scenario's is that
of its cheaper attitude rollout (:meth:`~trajopt.rollout.Rollout.approximate_attitude`). IPOPT's
steps then follow a Hessian that differs slightly from that of f and g, while its stopping test
(∇f, ∂g, g) is exact: any point where it stops is a KKT point of f and g to its tolerance, though
its path, and so which local optimum it reaches, follow the approximation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca

ONE = {"helper_options": {"max_num_dir": 1}}
"""Options of the graph-level gradients: one direction per sweep (an adjoint sweep has one)."""
DIRECTIONS = 4
"""Directions per sweep of the graph-level Jacobian of g and Hessian of L̃, and of the Functions
they call: a sweep per direction evaluates the graph's values (and the Hessian's adjoints) again
for each of its directions, a sweep of four shares them. The kernels that the graphs call take
one direction per call (:data:`trajopt.kinematics.ONE_DIRECTION`), so that only the graphs'
code, not the kernels', grows with the directions."""
SEVERAL = {"helper_options": {"max_num_dir": DIRECTIONS}}
"""Options of the graph-level Jacobians: :data:`DIRECTIONS` per sweep."""

Derivatives = tuple[ca.Function, ca.Function, int]
"""A kernel's (u → (κ, ∂κ/∂u), (u, a) → ∇²_u aᵀκ(u), size of u), u its stacked inputs."""


@dataclass
class Lifted:
    """One lifted map: ``kernel`` over ``n`` columns, its inputs ``args`` (MX of z and p), the
    symbol ``out`` standing for its single output (m × n), and the kernel's
    :data:`Derivatives` if it has its own (None: :func:`kernel_derivatives`)."""

    kernel: ca.Function
    n: int
    args: tuple[ca.MX, ...]
    out: ca.MX
    derivatives: Derivatives | None = None


class Lift:
    """A :data:`~trajopt.lanes.Mapper` that maps the given kernels by symbols (recorded in
    :attr:`lifted`) and every other kernel by ``kernel.map(n)``.

    Args:
        kernels: (kernel, its own :data:`Derivatives` or None) pairs.
    """

    def __init__(self, kernels: Sequence[tuple[ca.Function, Derivatives | None]]) -> None:
        self.kernels = list(kernels)
        self.lifted: list[Lifted] = []

    def __call__(self, kernel: ca.Function, n: int) -> Callable[..., ca.MX]:
        own = [d for k, d in self.kernels if k is kernel]
        if not own or kernel.n_out() != 1:
            return kernel.map(n)

        def call(*args: ca.MX) -> ca.MX:
            out = ca.MX.sym(f"lifted_{kernel.name()}_{len(self.lifted)}",
                            kernel.size1_out(0), n)
            self.lifted.append(Lifted(kernel, n, tuple(args), out, own[0]))
            return out

        return call


def kernel_derivatives(kernel: ca.Function) -> Derivatives:
    """A kernel's :data:`Derivatives` as SX Functions of its stacked inputs."""
    inputs = [ca.SX.sym(kernel.name_in(i), kernel.sparsity_in(i)) for i in range(kernel.n_in())]
    u = ca.vertcat(*[ca.vec(i) for i in inputs])
    value = kernel(*inputs)
    value = ca.vec(value if isinstance(value, ca.SX) else value[0])
    a = ca.SX.sym("a", value.numel())
    jac = ca.Function(f"{kernel.name()}_jac", [u], [value, ca.jacobian(value, u)])
    hess = ca.Function(f"{kernel.name()}_hess", [u, a],
                       [ca.hessian(ca.dot(a, value), u)[0]])
    return jac, hess, int(u.numel())


def blocks(mapped: ca.MX, n: int) -> ca.MX:
    """The n horizontally stacked blocks of ``mapped`` as a block diagonal."""
    width = mapped.shape[1] // n
    return ca.diagcat(*[mapped[:, c * width:(c + 1) * width] for c in range(n)])


def _by_column(jac: ca.Function, hess: ca.Function, n_u: int, big_u: ca.MX, n: int, u: ca.MX,
               adjoint: ca.MX | None) -> tuple[ca.MX, ca.MX, ca.MX | None]:
    """κ (m × n), D = ∂vec(ℓ)/∂z and Σ_c U_cᵀ ∇²_u(a_cᵀκ(u_c)) U_c (None without an
    ``adjoint``), column by column: U_c
    (the rows of U of column c) has a few entries per row, so each product is small (the
    block-diagonal products over all columns at once were as fast, in a fifth more code)."""
    rows = [big_u[c * n_u:(c + 1) * n_u, :] for c in range(n)]
    pattern = rows[0].sparsity()
    for r in rows[1:]:
        pattern = pattern + r.sparsity()  # the union: one input sparsity for every column
    u_c, a_c = ca.MX.sym("u", n_u), ca.MX.sym("a", jac.size1_out(0))
    block = ca.MX.sym("U", pattern)
    value, j = jac(u_c)
    column_jac = ca.Function("column_jac", [u_c, block], [value, ca.mtimes(j, block)])
    column_hess = ca.Function("column_hess", [u_c, a_c, block],
                              [ca.mtimes([block.T, hess(u_c, a_c), block])])
    stacked = ca.horzcat(*[ca.project(r, pattern) for r in rows])
    value, d = column_jac.map(n)(u, stacked)
    curvature = None if adjoint is None else column_hess.map(
        "column_hess_sum", "serial", n, [], [0])(u, adjoint, stacked)
    return value, ca.vertcat(*ca.horzsplit(d, d.shape[1] // n)), curvature


@dataclass
class LiftedTerms:
    """An NLP's lifted cost f̃(z, ℓ) and rows g̃(z, ℓ), and its :class:`Lifted` maps."""

    cost: ca.MX
    rows: ca.MX
    lifted: list[Lifted]


def _jacobians(z: ca.MX, terms: LiftedTerms, lam_f: ca.MX | None = None,
               lam_g: ca.MX | None = None) -> tuple[list, list, list, list[bool]] | None:
    """Per lifted map: κ's values, D and (with multipliers) its curvature term; and whether
    L̃ is curved in its ℓ. None when a kernel's inputs are not linear in z."""
    if not terms.lifted or any(a.shape[1] != item.n for item in terms.lifted
                               for a in item.args):
        return None
    symbols = [item.out for item in terms.lifted]
    adjoints: list[ca.MX | None] = [None] * len(symbols)
    curved = [True] * len(symbols)
    if lam_f is not None:
        lagrangian = lam_f * terms.cost + ca.dot(lam_g, terms.rows)
        adjoints = [ca.gradient(lagrangian, s, ONE) for s in symbols]  # ∂L̃/∂ℓ
        # an ℓ that L̃ is linear in (the clearance rows) has no part in ∇²L̃: left out of T
        curved = [ca.depends_on(a, ca.vertcat(z, *map(ca.vec, symbols))) for a in adjoints]
    values, jacobians, curvatures = [], [], []
    for item, adjoint in zip(terms.lifted, adjoints, strict=True):
        jac, hess, n_u = item.derivatives or kernel_derivatives(item.kernel)
        u = ca.vertcat(*item.args)  # column c: the kernel's inputs at sample c
        big_u = ca.jacobian(ca.vec(u), z)  # U, constant for inputs linear in z
        if u.shape[0] != n_u or ca.depends_on(big_u, z):
            return None
        value, d, h = _by_column(jac, hess, n_u, big_u, item.n, u, adjoint)
        values.append(value)
        jacobians.append(d)
        curvatures.append(h)
    return values, jacobians, curvatures, curved


def derivatives(z: ca.MX, p: ca.MX, first: LiftedTerms, curvature: LiftedTerms | None = None
                ) -> tuple[dict[str, ca.Function], HessianParts] | None:
    """``grad_f``, ``jac_g`` and ``hess_lag`` Functions with the signatures of IPOPT's nlpsol
    (``(x, p) → (f, ∇f)``, ``(x, p) → (g, ∂g/∂x)``, ``(x, p, lam_f, lam_g) → triu ∇²L``) for
    the NLP f(z) = f̃(z, κ(u(z))), g likewise, of the ``first`` terms, the Hessian that of the
    ``curvature`` terms (default: the same; rows in the same order), and its
    :class:`HessianParts`; None when nothing is lifted or a kernel's inputs are not linear in
    z (then CasADi's own derivatives apply)."""
    curvature = curvature or first
    n_z, n_g = z.numel(), first.rows.numel()
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
    gradient = _jacobians(z, first)
    second = _jacobians(z, curvature, lam_f, lam_g)
    if gradient is None or second is None or curvature.rows.numel() != n_g:
        return None
    delta = ca.MX.sym("delta", n_z)

    def shifted(terms: LiftedTerms, ds: list[ca.MX], curved: list[bool]) -> list[ca.MX]:
        """ℓ + D δ for the ℓ in ``curved``, ℓ for the others."""
        return [item.out + ca.reshape(ca.mtimes(d, delta), item.out.shape) if bent else item.out
                for item, d, bent in zip(terms.lifted, ds, curved, strict=True)]

    # ∂g/∂z as the Jacobian in δ of g̃(z + δ, ℓ + D δ): n_z forward sweeps, where ∂g̃/∂ℓ
    # would take one per entry of ℓ (or per row)
    values, jacobians, _, _ = gradient
    symbols = [item.out for item in first.lifted]
    ds = [ca.MX.sym(f"D{i}", d.sparsity()) for i, d in enumerate(jacobians)]
    grad = ca.gradient(first.cost, z, ONE)
    for s, d in zip(symbols, ds, strict=True):
        grad += ca.mtimes(d.T, ca.vec(ca.gradient(first.cost, s, ONE)))
    rows = ca.Function("rows", [z, p, *symbols], [first.rows], {"max_num_dir": DIRECTIONS})
    jac_g = ca.jacobian(rows(z + delta, p, *shifted(first, ds, [True] * len(ds))), delta, SEVERAL)
    jac_g = ca.substitute(jac_g, delta, ca.DM.zeros(n_z))
    # the lifted symbols and D replaced by their values
    outer, inner = [z, p, *symbols, *ds], [z, p, *values, *jacobians]
    f_grad = ca.Function("lifted_grad", outer, [first.cost, grad])(*inner)
    g_jac = ca.Function("lifted_jac", outer, [first.rows, jac_g])(*inner)
    # Tᵀ ∇²L̃ T: the Hessian in δ of L̃(z + δ, ℓ + D δ) at δ = 0
    values, jacobians, curvatures, curved = second
    symbols = [item.out for item in curvature.lifted]
    ds = [ca.MX.sym(f"D{i}", d.sparsity()) for i, d in enumerate(jacobians)]
    lagrangian = lam_f * curvature.cost + ca.dot(lam_g, curvature.rows)
    moved = ca.Function("lagrangian", [z, p, lam_f, lam_g, *symbols], [lagrangian],
                        {"max_num_dir": DIRECTIONS})(z + delta, p, lam_f, lam_g,
                                            *shifted(curvature, ds, curved))
    along = ca.jacobian(ca.gradient(moved, delta, ONE), delta, SEVERAL)
    along = ca.substitute(along, delta, ca.DM.zeros(n_z))
    # the Hessian in Functions for libraries that gcc builds side by side: the lifted values
    # and D (of the Hessian's own terms), Tᵀ ∇²L̃ T, and each kernel's curvature
    kernels = tuple(ca.Function(f"nlp_hess_curvature_{item.kernel.name()}",
                                [z, p, *symbols, lam_f, lam_g], [h])
                    for item, h in zip(curvature.lifted, curvatures, strict=True))
    parts = HessianParts(ca.Function("nlp_hess_lifted", [z, p], [*values, *jacobians]),
                         ca.Function("nlp_hess_along", [z, p, *symbols, *ds, lam_f, lam_g],
                                     [along]),
                         kernels, (z, p, lam_f, lam_g), len(symbols))
    return {
        "grad_f": ca.Function("nlp_grad_f", [z, p], f_grad, ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [z, p], g_jac, ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": parts.assembled(),
    }, parts


@dataclass(frozen=True)
class HessianParts:
    """IPOPT's Lagrangian Hessian in Functions that can be compiled apart: ``lifted``
    ((z, p) → the lifted values ℓ and D), ``along`` (Tᵀ ∇²L̃ T, of z, p, ℓ, D, λ_f, λ_g) and
    ``curvatures`` (per lifted kernel, Σ_c U_cᵀ ∇²_u(a_cᵀκ) U_c, of z, p, ℓ, λ_f, λ_g);
    :meth:`assembled` sums them in the order of one graph (the same bits)."""

    lifted: ca.Function
    along: ca.Function
    curvatures: tuple[ca.Function, ...]
    symbols: tuple[ca.MX, ...]
    n_lifted: int
    model: ca.Function | None = None
    """(x, p) → (f, g) of the terms whose exact Hessian this is (None: the NLP's own)."""

    def assembled(self, lifted: ca.Function | None = None, along: ca.Function | None = None,
                  curvatures: Sequence[ca.Function] | None = None) -> ca.Function:
        """``nlp_hess_l`` (x, p, lam_f, lam_g) → triu ∇²L, from these Functions or from
        the given (compiled) ones."""
        z, p, lam_f, lam_g = self.symbols
        out = (lifted or self.lifted)(z, p)
        values = out[:self.n_lifted]
        curvature = ca.MX.zeros(z.numel(), z.numel())
        for kernel in curvatures or self.curvatures:
            curvature += kernel(z, p, *values, lam_f, lam_g)
        hess = (along or self.along)(z, p, *out, lam_f, lam_g) + curvature
        return ca.Function("nlp_hess_l", [z, p, lam_f, lam_g], [ca.triu(hess)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
