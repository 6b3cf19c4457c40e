"""Faults and bad input: every case gives a clear error before work, or recovers by itself,
and nothing finished is lost."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# a tiny function compiled through the cache: f(x) = sin(x0) x1 + x0²
KERNEL = textwrap.dedent("""
    import warnings
    import casadi as ca
    from trajopt.codegen import compile_function
    x = ca.SX.sym("x", 2)
    fn = ca.Function("reliability_probe", [x], [ca.sin(x[0]) * x[1] + x[0] ** 2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = compile_function(fn)
    print(float(out([0.5, 2.0])), out.is_a("External"), "|".join(str(w.message) for w in caught))
""")
EXPECTED = 0.479425538604203 * 2.0 + 0.25


def _probe(cache: Path) -> subprocess.CompletedProcess:
    """Compile and call the tiny kernel in a fresh interpreter with its own cache."""
    env = {**os.environ, "TRAJOPT_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", KERNEL], capture_output=True, text=True,
                          env=env, timeout=120)


def _check(done: subprocess.CompletedProcess, external: bool) -> str:
    assert done.returncode == 0, done.stderr
    value, is_external, warned = (done.stdout.strip().split(" ", 2) + [""])[:3]
    assert float(value) == pytest.approx(EXPECTED, rel=1e-12)
    assert is_external == str(external)
    return warned


def _library(cache: Path) -> Path:
    (lib,) = (cache / "codegen").glob("reliability_probe_*.so")
    return lib


# -- 1. the compiled-kernel cache ---------------------------------------------------------------


@pytest.mark.parametrize("damage", ["truncate", "empty", "foreign"])
def test_damaged_cached_library_is_rebuilt(tmp_path, damage):
    _check(_probe(tmp_path), external=True)
    lib = _library(tmp_path)
    good = lib.read_bytes()
    if damage == "truncate":
        lib.write_bytes(good[:5000])
    elif damage == "empty":
        lib.write_bytes(b"")
    else:  # another library under this kernel's name
        lib.write_bytes(_libm())
    _check(_probe(tmp_path), external=True)
    assert _library(tmp_path).stat().st_size == len(good)
    assert not list((tmp_path / "codegen").glob("*.tmp"))


def _libm() -> bytes:
    import ctypes.util

    name = ctypes.util.find_library("m")
    for folder in ("/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/lib64", "/usr/lib"):
        path = Path(folder) / (name or "libm.so.6")
        if path.is_file():
            return path.resolve().read_bytes()
    pytest.skip("no libm to stand in for a foreign library")


def test_library_without_record_is_checked_and_adopted(tmp_path):
    _check(_probe(tmp_path), external=True)
    lib = _library(tmp_path)
    record = lib.with_suffix(".sha256")
    record.unlink()  # as built before records were kept
    _check(_probe(tmp_path), external=True)
    assert record.read_text().split()[0] == str(lib.stat().st_size)
    record.unlink()
    lib.write_bytes(lib.read_bytes()[:-100])  # cut short and no record
    _check(_probe(tmp_path), external=True)
    assert record.is_file()


@pytest.mark.parametrize("kind", ["read-only", "not a directory"])
def test_unwritable_cache_falls_back_to_the_virtual_machine(tmp_path, kind):
    if kind == "read-only":
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only directories")
        (tmp_path / "codegen").mkdir()
        (tmp_path / "codegen").chmod(0o555)
        cache = tmp_path
    else:
        cache = tmp_path / "file"
        cache.write_text("")
    try:
        warned = _check(_probe(cache), external=False)
    finally:
        if kind == "read-only":
            (tmp_path / "codegen").chmod(0o755)
    assert "virtual machine" in warned
