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


def test_this_test_process_runs_the_pinned_kernels():
    """conftest imports trajopt before numpy: the tests compute what `trajopt run` computes."""
    state = blas.state()
    assert state["pinned"], state


def test_numpy_imported_first_with_other_kernels_is_warned_about():
    if not {"avx2", "fma"} <= cpu.features():
        pytest.skip("needs AVX2 and FMA")
    code = "import numpy, warnings; warnings.simplefilter('always'); import trajopt"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "OPENBLAS_CORETYPE": "Sandybridge"}, timeout=120)
    assert done.returncode == 0 and "numpy was imported before trajopt" in done.stderr
