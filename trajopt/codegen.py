"""Compile CasADi Functions to C shared libraries, cached on disk by a hash of the source.

The cache lives in ``$TRAJOPT_CACHE`` or the user cache directory (``platformdirs``), never in the
repository. A library is keyed by the SHA-256 of the generated C code, the compiler command, the
CasADi version and the processor, so any change in what generated it makes a new one. Without a C
compiler the Function is returned as it is and runs on CasADi's virtual machine.

Flags: ``-ffinite-math-only``, which lets gcc inline ``fmin``/``fmax``; no ``-march=native``,
whose fused multiply-adds round differently from one processor to the next (the evaluator of
``dual_arm_reach`` then differs in the last bits, for 1 % more evaluations per second). The
kernels never form NaN or inf (every division is guarded, and problems reject non-finite input),
and the tests check the compiled code against the VM.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import platformdirs

FAST_FLAGS = ("-O2", "-ffinite-math-only", "-fno-signed-zeros")
PORTABLE_FLAGS = ("-O2",)
LARGE_FLAGS = ("-O1",)  # for megabytes of derivative code: -O2 takes minutes longer to build


def cache_dir() -> Path:
    """Directory of the compiled libraries (created on demand)."""
    root = os.environ.get("TRAJOPT_CACHE") or platformdirs.user_cache_dir("trajopt")
    path = Path(root) / "codegen"
    path.mkdir(parents=True, exist_ok=True)
    return path


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else gcc, else cc; None when there is none."""
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def processor() -> str:
    """A description of this processor for cache keys (model name and feature flags)."""
    lines = []
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                if line.startswith(("model name", "flags")) and line not in lines:
                    lines.append(line)
                if len(lines) == 2:
                    break
    except OSError:
        pass
    return platform.machine() + "".join(lines)


def _build(compiler: str, flags: tuple[str, ...], source: Path, lib: Path) -> str | None:
    """Compile ``source`` into ``lib`` atomically; None on success, else the compiler's error."""
    partial = lib.with_suffix(f".{os.getpid()}.tmp")
    cmd = [compiler, *flags, "-fPIC", "-shared", str(source), "-o", str(partial), "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        partial.unlink(missing_ok=True)
        return result.stderr[-2000:]
    os.replace(partial, lib)
    return None


def compile_function(fn: ca.Function, flags: tuple[str, ...] = FAST_FLAGS) -> ca.Function:
    """``fn`` as a compiled external Function, or ``fn`` itself when no compiler is found.

    Compilation happens once per distinct source; later calls load the cached library. If the
    build fails with ``flags`` it is retried with the portable ``-O2``, then left to the VM.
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
        for attempt in (flags, PORTABLE_FLAGS):
            key = hashlib.sha256("\n".join([code, compiler, *attempt, ca.__version__,
                                            processor()]).encode()).hexdigest()[:20]
            lib = cache_dir() / f"{name}_{key}.so"
            error = None if lib.exists() else _build(compiler, attempt, source, lib)
            if error is None:
                return ca.external(name, str(lib))
    warnings.warn(f"compiling {name} failed, using the virtual machine: {error}",
                  RuntimeWarning, stacklevel=2)
    return fn
