"""SIMD-lane kernels (trajopt.lanes) against CasADi's own map and the C library's sin and cos."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import problems
from trajopt import lanes
from trajopt.codegen import compile_function, find_compiler
from trajopt.lanes import lane_map, lane_map_or_map

needs_compiler = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")


def compiled_pair(kernel: ca.Function, n: int,
                  width: int | None = None) -> tuple[ca.Function, ca.Function]:
    """kernel.map(n) compiled by CasADi's code, and the same map on ``width`` lanes (default
    this processor's) compiled."""
    args = [ca.MX.sym(f"a{i}", kernel.sparsity_in(i).size1(), n) for i in range(kernel.n_in())]
    lanes = lane_map(kernel, n, width)
    assert lanes is not None
    out = lanes(*args)
    out = list(out) if isinstance(out, (list, tuple)) else [out]
    wrapped = ca.Function(f"lanes_probe_{kernel.name()}_{n}_{width}", args, out)
    return compile_function(kernel.map(n)), compile_function(wrapped)


def outputs(fn: ca.Function, *inputs: np.ndarray) -> list[np.ndarray]:
    out = fn(*inputs)
    return [np.array(o) for o in (out if isinstance(out, (list, tuple)) else [out])]


def every_operation() -> ca.Function:
    """A kernel with every operation the lanes translate except sin and cos, branches
    included, with ties and zeros reachable."""
    x, y = ca.SX.sym("x", 4), ca.SX.sym("y", 3)
    a, b, c, d = x[0], x[1], x[2], x[3]
    clamp = ca.fmin(ca.fmax(a * b - c, -0.5), 0.5)
    root = ca.sqrt(ca.fabs(d) + y[0] ** 2)
    branch = ca.if_else(a < b, a / (b + 3.0), 2 * c - 1 / (d + 4.0))
    logic = ca.logic_and(a <= c, ca.logic_or(b == y[1], ca.logic_not(d != y[2])))
    cross = ca.cross(x[:3], y)
    return ca.Function("every_operation", [x, y],
                       [ca.vertcat(clamp, root, branch, logic, -a, a == b),
                        cross * clamp + ca.dot(y, y)])


WIDTHS = sorted(lanes.WIDTHS.values())


@needs_compiler
@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("n", [1, 8, 13])
def test_lanes_are_the_map_bit_for_bit_without_trigonometry(n, width, rng):
    kernel = every_operation()
    plain, lanes = compiled_pair(kernel, n, width)
    X = np.round(rng.uniform(-2, 2, (4, n)), 1)  # one decimal: ties for ==, <= and fmin
    Y = np.round(rng.uniform(-2, 2, (3, n)), 1)
    X[:, 0] = 0.0
    Y[1, 1 % n] = X[1, 1 % n]
    for got, want in zip(outputs(lanes, X, Y), outputs(plain, X, Y), strict=True):
        np.testing.assert_array_equal(got, want)


@needs_compiler
def test_lane_sin_and_cos_are_within_one_ulp_of_the_c_library(rng):
    x = ca.SX.sym("x")
    kernel = ca.Function("sincos", [x], [ca.vertcat(ca.sin(x), ca.cos(x))])
    special = [0.0, 1e-300, -5e-9, math.pi / 4, math.pi / 2, -math.pi / 2, math.pi, 2 * math.pi,
               3 * math.pi / 2, 1e3, -1e5, 7.0 * math.pi, 0.1]
    values = np.concatenate([rng.uniform(-20, 20, 3000), rng.uniform(-1e5, 1e5, 200), special])
    _, lanes = compiled_pair(kernel, len(values))
    got = outputs(lanes, values[None, :])[0].T  # rows: (sin, cos) of each value
    for (s, c), v in zip(got, values, strict=True):
        for have, want in ((s, math.sin(v)), (c, math.cos(v))):
            assert abs(have - want) <= np.spacing(abs(want)), (v, have, want)


@needs_compiler
def test_every_width_gives_the_same_bits_on_the_attitude_kernel(rng):
    """The ω_b kernel (sin and cos of the joint angles included) at 2, 4 and 8 lanes: a
    processor's width never moves a result."""
    kernel = problems.get("dual_arm_reach", compiled=False).transcription.model.base_omega
    n = 13
    inputs = [rng.uniform(-3, 3, (kernel.sparsity_in(i).size1(), n))
              for i in range(kernel.n_in())]
    got = [outputs(compiled_pair(kernel, n, width)[1], *inputs) for width in WIDTHS]
    plain = outputs(compiled_pair(kernel, n, WIDTHS[0])[0], *inputs)
    for other in got[1:]:
        for a, b in zip(other, got[0], strict=True):
            np.testing.assert_array_equal(a, b)
    for a, b in zip(got[0], plain, strict=True):  # and the kernel's values (sin within 1 ulp)
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)


def test_lane_width_follows_the_simd_cap(monkeypatch):
    monkeypatch.setattr(lanes.cpu, "features", lambda: {"avx2", "avx512f"})
    for cap, width in (("", 8), ("avx2", 4), ("sse2", 2)):
        monkeypatch.setenv("TRAJOPT_SIMD", cap)
        assert lanes.lane_width() == width
    with pytest.raises(ValueError, match="width must be one of"):
        lanes.lane_body(every_operation(), 3, 16)


def test_a_kernel_without_a_lane_form_keeps_casadis_map():
    x = ca.SX.sym("x", 2)
    kernel = ca.Function("with_exp", [x], [ca.exp(x[0]) * x[1]])
    assert lane_map(kernel, 5) is None
    assert lane_map(ca.Function("mx", [ca.MX.sym("y")], [ca.MX.sym("y") * 0]), 5) is None
    mapped = lane_map_or_map(kernel, 5)
    np.testing.assert_allclose(np.array(mapped(np.ones((2, 5)))), np.e * np.ones((1, 5)))


@pytest.mark.parametrize("name", problems.names())
def test_every_scenarios_kernels_have_a_lane_form(name):
    """Else evaluate silently keeps CasADi's slower map."""
    p = problems.get(name, compiled=False)
    assert lane_map(p.transcription.model.base_omega, 3) is not None
    assert p.transcription.clearance is None or lane_map(p.transcription.clearance, 3) is not None
    obstacles = p.transcription.obstacles
    assert obstacles is None or lane_map(obstacles.kernel, 3) is not None


@pytest.mark.parametrize("width", WIDTHS)
def test_lanes_header_builds_without_warnings_and_matches_libm(tmp_path, width):
    """trajopt/lanes.h with a driver of its own, -Wall -Wextra -Werror: sin and cos within
    1 ulp of libm, fmin, fmax, fabs and sqrt bit for bit (NaN operands included)."""
    compiler = find_compiler()
    if compiler is None:
        pytest.skip("no C compiler")
    package = Path(lanes.__file__).parent
    binary = tmp_path / "lanes_check"
    build = subprocess.run([compiler, "-O2", "-ffp-contract=off", "-Wall", "-Wextra",
                            "-Werror", f"-DTL_WIDTH={width}", f"-I{package}",
                            str(Path(__file__).with_name("c") / "lanes_check.c"), "-lm", "-o",
                            str(binary)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(binary)], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout == "0 lanes differ\n", run.stdout
