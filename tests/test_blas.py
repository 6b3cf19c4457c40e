"""trajopt.blas: OpenBLAS's kernels and threads are fixed before numpy loads them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from trajopt import blas, cpu

STATE = "import problems, numpy, scipy.linalg, json; from trajopt import blas; " \
        "print(json.dumps(blas.state()))"


def state_in_a_fresh_process(**env: str) -> dict:
    done = subprocess.run([sys.executable, "-c", STATE], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.skipif(not {"avx2", "fma"} <= cpu.features(), reason="needs AVX2 and FMA")
def test_another_processors_choice_is_replaced_by_the_pinned_kernels():
    state = state_in_a_fresh_process(OPENBLAS_CORETYPE="Sandybridge")
    assert state["OPENBLAS_CORETYPE"] == blas.CORETYPE and state["pinned"]
    assert state["replaced"] == {"OPENBLAS_CORETYPE": "Sandybridge"}
    assert state["libraries"], "numpy and scipy load an OpenBLAS"
    assert {lib["architecture"] for lib in state["libraries"]} == {blas.CORETYPE}
    assert {lib["threads"] for lib in state["libraries"]} == {1}


@pytest.mark.skipif(not {"avx2", "fma"} <= cpu.features(), reason="needs AVX2 and FMA")
def test_native_leaves_openblas_its_own_choice():
    state = state_in_a_fresh_process(OPENBLAS_CORETYPE="Sandybridge", TRAJOPT_BLAS="native")
    assert state["OPENBLAS_CORETYPE"] == "Sandybridge" and state["replaced"] == {}
    assert {lib["architecture"] for lib in state["libraries"]} == {"Sandybridge"}
