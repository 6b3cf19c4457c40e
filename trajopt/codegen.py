"""Compile CasADi Functions to C shared libraries, cached on disk by a hash of the source.

The cache lives in ``$TRAJOPT_CACHE`` or the user cache directory (``platformdirs``), never in the
repository. A library is keyed by the SHA-256 of the generated C code, the compiler command and the
CasADi version, so any change in what generated it makes a new one. Without a C compiler the
Function is returned as it is and runs on CasADi's virtual machine.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import platformdirs

CFLAGS = ("-O3", "-fPIC", "-shared")


def cache_dir() -> Path:
    """Directory of the compiled libraries (created on demand)."""
    root = os.environ.get("TRAJOPT_CACHE") or platformdirs.user_cache_dir("trajopt")
    path = Path(root) / "codegen"
    path.mkdir(parents=True, exist_ok=True)
    return path


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else gcc, else cc; None when there is none."""
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def compile_function(fn: ca.Function) -> ca.Function:
    """``fn`` as a compiled external Function, or ``fn`` itself when no compiler is found.

    Compilation happens once per distinct source; later calls load the cached library.
    """
    compiler = find_compiler()
    if compiler is None:
        warnings.warn("no C compiler found; CasADi functions run on the virtual machine "
                      "(slower)", RuntimeWarning, stacklevel=2)
        return fn
    name = fn.name()
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(fn)
        source = Path(gen.generate(tmp + os.sep))
        code = source.read_text()
        key = hashlib.sha256("\n".join([code, compiler, *CFLAGS, ca.__version__])
                             .encode()).hexdigest()[:20]
        lib = cache_dir() / f"{name}_{key}.so"
        if not lib.exists():
            partial = lib.with_suffix(f".{os.getpid()}.tmp")
            cmd = [compiler, *CFLAGS, str(source), "-o", str(partial), "-lm"]
            result = subprocess.run(cmd, capture_output=True, text=True)
            if result.returncode != 0:
                warnings.warn(f"compiling {name} failed, using the virtual machine: "
                              f"{result.stderr[-2000:]}", RuntimeWarning, stacklevel=2)
                return fn
            os.replace(partial, lib)
    return ca.external(name, str(lib))
