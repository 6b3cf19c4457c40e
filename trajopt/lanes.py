"""A mapped SX kernel as C that evaluates several of its map's iterations at once (SIMD lanes).

``kernel.map(n)`` in generated C calls the kernel's scalar code n times. :func:`lane_map`
returns a Function with the same inputs and outputs whose generated C runs the kernel's
instruction list on GCC vector types (``vector_size``) over blocks of ``width`` iterations, so
one vector instruction does the work of ``width`` scalar ones (the ω_b kernel at the rollout's
sN Gauss nodes and the clearances at the check times are ≈ 5/6 of ``evaluate``).

The width is that of one vector register (:func:`lane_width`: 8 doubles with AVX-512, 4 with
AVX2, 2 with SSE2). A wider vector than the registers is split by gcc into several registers
per value, and the kernels' long instruction lists then spill most of their values to the
stack: eight lanes on AVX2 ran no faster than the scalar code.

Every operation is the scalar one lane by lane, in the same order, with IEEE rounding (no
reassociation, no fused multiply-add: build with ``-ffp-contract=off``), except sin and cos: the
C library has no vector form that gives its own bits, and calling it lane by lane leaves the
kernel as slow as before (they are 2/3 of the ω_b kernel's time). They are computed by a
polynomial instead — Cody–Waite reduction by π/2 in three parts (exact products for
|x| < 2²⁰ π/2 ≈ 1.6e6) and the minimax kernels of FreeBSD's ``k_sin.c``/``k_cos.c`` — within
1 ulp of glibc's on the 3,213 arguments up to 1e5 of the tests (the kernels see joint angles;
sin(−0) is +0). Built with ``-ffp-contract=off`` the bits are the same on every processor and
at every width, which the C library's processor-dependent variants do not promise.

With eight lanes the block loop's trip count is hidden from gcc (an empty ``asm`` that may
change it). Knowing it, gcc fully unrolls the lane loops of the blocks it can prove full and
builds their eight-wide vectors from scalar loads and inserts, which ran slower than the loops'
indexed loads (the same operations, so the same bits); with four lanes it did not help.

The result is for code generation only: it has no derivatives and cannot be evaluated by
CasADi's virtual machine (a ``Function.jit`` body with ``jit`` off). :func:`lane_map` returns
None for a kernel with an operation it does not translate; callers then keep ``kernel.map(n)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from trajopt import cpu

Mapper = Callable[[ca.Function, int], ca.Function]  # (kernel, n) → its map over n columns

_PRELUDE = Path(__file__).with_name("lanes.h").read_text()
"""The lane types and operations (C in ``lanes.h``), at the top of every lane body."""

WIDTHS = {"sse2": 2, "avx2": 4, "avx512": 8}
"""Doubles per vector register, by :data:`trajopt.cpu.SIMD` width."""


def lane_width() -> int:
    """Lanes per vector for the width the generated code is built for
    (:func:`trajopt.cpu.simd`, which ``$TRAJOPT_SIMD`` caps)."""
    return WIDTHS[cpu.simd()]


_BINARY = {ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}",
           ca.OP_DIV: "{0} / {1}", ca.OP_FMIN: "TL_FMIN({0}, {1})",
           ca.OP_FMAX: "TL_FMAX({0}, {1})", ca.OP_LT: "TL_BOOL({0} < {1})",
           ca.OP_LE: "TL_BOOL({0} <= {1})", ca.OP_EQ: "TL_BOOL({0} == {1})",
           ca.OP_NE: "TL_BOOL({0} != {1})",
           ca.OP_AND: "TL_BOOL(({0} != 0) & ({1} != 0))",
           ca.OP_OR: "TL_BOOL(({0} != 0) | ({1} != 0))",
           ca.OP_IF_ELSE_ZERO: "(tl_vd)(({0} != 0) & (tl_vi){1})"}
_UNARY = {ca.OP_ASSIGN: "{0}", ca.OP_NEG: "-{0}", ca.OP_SQ: "{0} * {0}", ca.OP_TWICE: "{0} + {0}",
          ca.OP_INV: "1.0 / {0}", ca.OP_SQRT: "TL_SQRT({0})", ca.OP_FABS: "TL_FABS({0})",
          ca.OP_NOT: "TL_BOOL({0} == 0)"}


def lane_body(kernel: ca.Function, n: int, width: int) -> str | None:
    """The C body of ``kernel.map(n)`` on ``width`` lanes (inputs ``i<k>``, outputs ``o<k>``,
    each the kernel's nonzeros for iteration 0, then 1, ...); None if the kernel is not an SX
    Function or has an operation without a lane form."""
    if width not in WIDTHS.values():
        raise ValueError(f"width must be one of {sorted(WIDTHS.values())}, got {width!r}")
    if not kernel.is_a("SXFunction") or n < 1:
        return None
    n_in = [kernel.nnz_in(i) for i in range(kernel.n_in())]
    n_out = [kernel.nnz_out(i) for i in range(kernel.n_out())]
    lines = []
    for k in range(kernel.n_instructions()):
        op, args = kernel.instruction_id(k), kernel.instruction_input(k)
        out = kernel.instruction_output(k)
        if op == ca.OP_CONST:
            value = float(kernel.instruction_constant(k))
            if not math.isfinite(value):
                return None
            lines.append(f"w{out[0]} = z + {value!r};")
        elif op == ca.OP_INPUT:
            lines.append(f"for (l = 0; l < {width}; ++l) w{out[0]}[l] = i{args[0]}[at[l] * "
                         f"{n_in[args[0]]} + {args[1]}];")
        elif op == ca.OP_OUTPUT:
            lines.append(f"for (l = 0; l < left; ++l) o{out[0]}[(k + l) * {n_out[out[0]]} + "
                         f"{out[1]}] = w{args[0]}[l];")
        elif op in (ca.OP_SIN, ca.OP_COS):
            s, c = ("w" + str(out[0]), "t") if op == ca.OP_SIN else ("t", "w" + str(out[0]))
            lines.append(f"TL_SINCOS(w{args[0]}, {s}, {c});")
        elif op in _BINARY and len(args) == 2:
            lines.append(f"w{out[0]} = {_BINARY[op].format(*[f'w{a}' for a in args])};")
        elif op in _UNARY and len(args) == 1:
            lines.append(f"w{out[0]} = {_UNARY[op].format(f'w{args[0]}')};")
        else:
            return None
    work = ", ".join(f"w{i}" for i in range(kernel.sz_w()))
    return "\n".join([
        f"#undef TL_WIDTH\n#define TL_WIDTH {width}",
        _PRELUDE,
        f"tl_vd z = {{0}}, t, {work};",
        f"int k, l, left, at[{width}], count = {n};",
        "(void) t;",
        *(['__asm__("" : "+r"(count)); /* see trajopt.lanes: keeps the lane loops rolled */']
          if width == WIDTHS["avx512"] else []),
        f"for (k = 0; k < count; k += {width}) {{",
        f"left = count - k < {width} ? count - k : {width};",
        f"for (l = 0; l < {width}; ++l) at[l] = k + (l < left ? l : left - 1);",
        *lines,
        "}"])


def lane_map(kernel: ca.Function, n: int, width: int | None = None) -> ca.Function | None:
    """A Function equal to ``kernel.map(n)`` whose generated C evaluates ``width`` iterations
    at once (default :func:`lane_width`; see the module docstring); None when
    :func:`lane_body` has no lane form."""
    width = lane_width() if width is None else width
    body = lane_body(kernel, n, width)
    if body is None:
        return None
    mapped = kernel.map(n)
    return ca.Function.jit(f"lanes{width}x{n}_{kernel.name()}", body,
                           [f"i{i}" for i in range(kernel.n_in())],
                           [f"o{i}" for i in range(kernel.n_out())],
                           [mapped.sparsity_in(i) for i in range(kernel.n_in())],
                           [mapped.sparsity_out(i) for i in range(kernel.n_out())],
                           {"jit": False})


def plain_map(kernel: ca.Function, n: int) -> ca.Function:
    """``kernel.map(n)``: the Mapper of graphs that are evaluated or differentiated."""
    return kernel.map(n)


def lane_map_or_map(kernel: ca.Function, n: int) -> ca.Function:
    """:func:`lane_map` where it applies, else ``kernel.map(n)``: the Mapper of graphs that are
    only compiled."""
    return lane_map(kernel, n) or kernel.map(n)
