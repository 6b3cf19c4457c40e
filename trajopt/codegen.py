"""Compile CasADi Functions to C shared libraries, cached on disk by a hash of the source.

The cache lives in ``$TRAJOPT_CACHE`` or the user cache directory (``platformdirs``), never in the
repository. A library is keyed by the SHA-256 of the generated C code, the compiler command, the
CasADi version and the processor, so any change in what generated it makes a new one. Without a C
compiler the Function is returned as it is and runs on CasADi's virtual machine.

Each library has a record beside it (``<library>.sha256``: size and SHA-256, written at build
time); a library is loaded only when it matches its record, and is rebuilt otherwise, so a file
cut short, overwritten or foreign is never loaded. A cache that cannot be written, or a build that
fails, leaves the Function on the virtual machine with a warning.

Flags: ``-O3``, which vectorises the loops between kernels (the same bits as ``-O2``), with
gcc's combiner limited to pairs of instructions (its search over three and four took over a third
of gcc's time on the long straight-line kernels and gave no faster code; the same bits);
``-ffinite-math-only``, which lets gcc inline ``fmin``/``fmax``; ``-fno-math-errno``, which lets
it inline ``sqrt`` in vector code; ``-fno-semantic-interposition -fno-plt``: CasADi's helpers
(``casadi_sq``, ``casadi_fmax``, ...) are global functions of the library, which ``-fPIC`` code
otherwise calls through the PLT and never inlines (the same bits, and a quarter faster on
``dual_arm_reach.evaluate``); ``-ffp-contract=off`` with the widest
vector registers the processor has (``-mavx512f`` or ``-mavx2``, for :mod:`trajopt.lanes`): no
fused multiply-adds, so the results are bit for bit those of plain SSE2 code on any x86-64
processor (``-march=native`` would fuse them, and they round differently). The kernels never form
NaN or inf (every division is guarded, and problems reject non-finite input), and the tests check
the compiled code against the VM.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
import weakref
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TypeVar

import casadi as ca
import platformdirs

from trajopt import cpu, files


def vector_flags() -> tuple[str, ...]:
    """``-mavx512f`` or ``-mavx2`` for the vector width of :func:`trajopt.cpu.simd`, else
    nothing (SSE2)."""
    return {"avx512": ("-mavx512f",), "avx2": ("-mavx2",), "sse2": ()}[cpu.simd()]


FAST_FLAGS = ("-O3", "--param=max-combine-insns=2", "-ffinite-math-only", "-fno-signed-zeros",
              "-fno-math-errno", "-fno-semantic-interposition", "-fno-plt", "-ffp-contract=off",
              *vector_flags())
PORTABLE_FLAGS = ("-O2", "-ffp-contract=off")  # fused multiply-adds are gcc's default on aarch64
DERIVATIVE_FLAGS = ("-O1", "-ffp-contract=off")
"""Megabytes of derivative code: -O1 builds in a fraction of -O2's time, and with CasADi's
helpers raised to -O3 (:func:`optimised_helpers`) it runs as fast as -O2."""
HESSIAN_FLAGS = ("-Og", "-ffp-contract=off")
"""IPOPT's Hessian terms, the largest code and the longest builds for a new robot: -Og builds
in 4/5 of -O1's time, for calls a tenth slower."""
HELPER_LEVEL = "O3"
"""Optimisation level of CasADi's runtime helpers in builds at -Og or -O1."""
_HELPER = re.compile(r"^(?:void|casadi_real|casadi_int|int) casadi_\w+\(", re.MULTILINE)

CASADI_LOCK = threading.RLock()
"""Held in this process while CasADi builds, generates code from or loads a Function, and while
IPOPT runs: CasADi's symbolic objects (reference counted, with caches) are not safe to build from
two threads at once. Evaluating built Functions needs no lock, nor does gcc. Never wait for
another thread's build while holding it."""

T = TypeVar("T")
_LIBRARIES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Function → library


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
    return platform.machine() + "".join(cpu.cpuinfo().values())


def _record(lib: Path) -> Path:
    """The library's record: its size and SHA-256, written at build time."""
    return lib.with_suffix(".sha256")


def _fingerprint(path: Path) -> str:
    """``"<size> <sha256>"`` of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return f"{path.stat().st_size} {digest.hexdigest()}"


def _elf_complete(lib: Path) -> bool:
    """Whether ``lib`` is a 64-bit ELF file that ends where its section headers do (a linked
    library's last part), i.e. is not cut short."""
    try:
        with open(lib, "rb") as f:
            head = f.read(64)
        size = lib.stat().st_size
    except OSError:
        return False
    if len(head) < 64 or head[:4] != b"\x7fELF" or head[4] != 2:
        return False
    order = "little" if head[5] == 1 else "big"
    shoff = int.from_bytes(head[0x28:0x30], order)
    entsize, count = (int.from_bytes(head[i:i + 2], order) for i in (0x3A, 0x3C))
    return shoff > 0 and shoff + entsize * count == size


def _intact(lib: Path) -> bool:
    """Whether ``lib`` is the library that was built: its size and checksum match its record.

    A library without a record (built before records were kept) is checked for completeness as
    an ELF file and, if complete, given a record now.
    """
    if not lib.is_file():
        return False
    record = _record(lib)
    try:
        if record.is_file():
            return record.read_text().strip() == _fingerprint(lib)
        if not _elf_complete(lib):
            return False
        files.atomic_text(record, _fingerprint(lib) + "\n")
    except OSError:
        return _elf_complete(lib)  # a read-only cache: trust a complete ELF file
    return True


def _remove_stale(directory: Path) -> None:
    """Delete temporary files of builds whose process no longer exists."""
    for path in directory.glob("*.tmp"):
        try:
            pid = int(path.name.split(".")[-2])
            os.kill(pid, 0)
        except ProcessLookupError:
            files.unlink(path)
        except (ValueError, IndexError, PermissionError, OSError):
            continue


BUILT: list[str] = []
"""File names of the libraries this process has compiled (not loaded from the cache), in order:
what a task cost in builds."""


def _discard(lib: Path) -> None:
    for path in (lib, _record(lib)):
        files.unlink(path)


def _build(compiler: str, flags: tuple[str, ...], source: Path, lib: Path) -> str | None:
    """Compile ``source`` into ``lib`` atomically, its record first; None on success, else the
    error. The record is renamed into place before the library, so a library never has the
    record of another build for long: an interrupted build leaves a mismatch and is rebuilt."""
    _remove_stale(lib.parent)
    partial = files.partial(lib)
    cmd = [compiler, *flags, "-fPIC", "-shared", str(source), "-o", str(partial), "-lm"]
    try:
        result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode != 0:
            return result.stderr[-2000:]
        files.atomic_text(_record(lib), _fingerprint(partial) + "\n")
        os.replace(partial, lib)
    except OSError as error:
        return f"{type(error).__name__}: {error}"
    finally:
        files.unlink(partial)
    return None


def _load(names: list[str], lib: Path) -> list[ca.Function] | None:
    try:
        return [ca.external(name, str(lib)) for name in names]
    except RuntimeError:
        return None


def optimised_helpers(code: str, level: str = HELPER_LEVEL) -> str:
    """``code`` with CasADi's runtime helpers (``casadi_mtimes``, ``casadi_copy``, ...: short
    loops that derivative code calls thousands of times per evaluation, at the top of the
    generated file) compiled at ``-<level>`` whatever the file's flags, by ``#pragma GCC
    optimize`` around them; unchanged where they are not found. The bits are the same: no
    level reorders floating-point operations, and the flags keep fused multiply-adds out."""
    first = _HELPER.search(code)
    end = code.find("\nstatic ", first.start()) if first else -1
    if end < 0:
        return code
    return "".join([code[:first.start()], "#pragma GCC push_options\n",
                    f'#pragma GCC optimize ("{level}")\n', code[first.start():end],
                    "\n#pragma GCC pop_options", code[end:]])


def compile_function(fn: ca.Function, flags: tuple[str, ...] = FAST_FLAGS,
                     fallback: ca.Function | None = None) -> ca.Function:
    """``fn`` as a compiled external Function, or ``fallback`` (default ``fn`` itself, on the
    VM) when no compiler is found or the build fails.

    Compilation happens once per distinct source; later calls load the cached library after
    checking its size and SHA-256 against the record written when it was built. A damaged
    library (cut short, overwritten, foreign) is rebuilt. If the build fails with ``flags`` it
    is retried with the portable ``-O2``; if that fails too (or the cache cannot be written),
    ``fallback`` is returned, with a warning.
    """
    return compile_functions([fn], flags, None if fallback is None else [fallback])[0]


def compile_functions(fns: list[ca.Function], flags: tuple[str, ...] = FAST_FLAGS,
                      fallbacks: list[ca.Function] | None = None) -> list[ca.Function]:
    """``fns`` compiled into one library, as :func:`compile_function` does for one Function
    (``fallbacks``, default ``fns``: what is returned when that fails).

    The functions that several of them call (for example the kernels inside both a Jacobian
    and a Hessian) are generated and compiled once: the IPOPT derivatives of ``dual_arm_reach``
    are 3.7 MB of C in one file against 5.0 MB in three. The C is generated and the library
    loaded under :data:`CASADI_LOCK`; gcc runs without it, so that two threads build two
    libraries at once.
    """
    fallen_back = list(fns if fallbacks is None else fallbacks)
    if find_compiler() is None:  # before generating megabytes of C for nothing
        warnings.warn("no C compiler found; CasADi functions run on the virtual machine "
                      "(slower)", RuntimeWarning, stacklevel=2)
        return fallen_back
    names, name, code = _source(fns, flags)
    loaded, error = build_library(name, code, flags, _loader(names))
    if loaded is not None:
        return loaded
    instead = "the virtual machine" if fallbacks is None else "the fallback"
    warnings.warn(f"compiling {name} failed, using {instead}: {error}", RuntimeWarning,
                  stacklevel=2)
    return fallen_back


def compile_side_by_side(groups: list[tuple[list[ca.Function], tuple[str, ...]]]
                         ) -> list[list[ca.Function]]:
    """:func:`compile_functions` of each (functions, flags) group, a library each, with gcc
    building them all at once (the longest build best first: each starts as soon as its C is
    written). The C is generated and the libraries load in this thread, so a caller that
    holds :data:`CASADI_LOCK` waits for no thread that needs it; the other threads only run
    gcc. A library that does not build or load takes :func:`compile_functions`' own path
    (portable flags, then the VM with a warning)."""
    if find_compiler() is None or len(groups) < 2:
        return [compile_functions(fns, flags) for fns, flags in groups]
    sources, builds = [], []
    with ThreadPoolExecutor(len(groups), thread_name_prefix="gcc") as pool:
        for fns, flags in groups:  # each gcc starts as soon as its C is written
            sources.append(_source(fns, flags))
            _, name, code = sources[-1]
            builds.append(pool.submit(build_library, name, code, flags, lambda lib: lib))
        libs = [b.result()[0] for b in builds]
    out = []
    for (fns, flags), (names, _, _), lib in zip(groups, sources, libs, strict=True):
        loaded = None if lib is None else _loader(names)(lib)
        out.append(loaded if loaded is not None else compile_functions(fns, flags))
    return out


def _source(fns: list[ca.Function], flags: tuple[str, ...]) -> tuple[list[str], str, str]:
    """(the functions' names, the library's name, its C), generated under
    :data:`CASADI_LOCK`; CasADi's helpers raised to :data:`HELPER_LEVEL` in builds at -Og or
    -O1."""
    names = [fn.name() for fn in fns]
    name = "_".join(names)
    with CASADI_LOCK, tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for fn in fns:
            gen.add(fn)
        code = Path(gen.generate(tmp + os.sep)).read_text()
    if {"-Og", "-O1"} & set(flags):
        code = optimised_helpers(code)
    return names, name, code


def _loader(names: list[str]) -> Callable[[Path], list[ca.Function] | None]:
    """Loads the named functions from a library under :data:`CASADI_LOCK` and remembers
    their library (:func:`library_of`)."""
    def load(lib: Path) -> list[ca.Function] | None:
        with CASADI_LOCK:
            loaded = _load(names, lib)
            for fn in loaded or ():
                _LIBRARIES[fn] = lib
        return loaded

    return load


def open_ctypes(library: Path) -> ctypes.CDLL | None:
    """``library`` loaded by ctypes, or None when it does not load (:func:`build_library` then
    builds it again once): the ``load`` of hand-written C libraries."""
    try:
        return ctypes.CDLL(str(library))
    except OSError:
        return None


def build_library(name: str, code: str, flags: tuple[str, ...],
                  load: Callable[[Path], T | None],
                  headers: dict[str, str] | None = None) -> tuple[T | None, str | None]:
    """``load`` of the cached library built from C ``code`` with ``flags`` (retried with the
    portable ``-O2``, with a warning), building it first if needed; (None, the error) when that
    fails, (None, None) when there is no C compiler. ``headers`` (file name → text) are written
    beside the source for its ``#include "..."`` lines, and are part of the cache key.

    Safe to call from several threads: one library is built by one of them at a time (the
    others then load it), and every temporary file has a name of its own."""
    compiler = find_compiler()
    if compiler is None:
        return None, None
    try:
        directory = cache_dir()
    except OSError as exc:
        return None, f"cache directory unusable: {exc}"
    error = failed = None  # the last error, and the first build's
    headers = headers or {}
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / f"{name}.c"
        source.write_text(code)
        for header, text in headers.items():
            (Path(tmp) / header).write_text(text)
        texts = [code, *(f"{header}\n{text}" for header, text in sorted(headers.items()))]
        for attempt in (flags, PORTABLE_FLAGS):
            key = hashlib.sha256("\n".join([*texts, compiler, *attempt, ca.__version__,
                                            processor()]).encode()).hexdigest()[:20]
            lib = directory / f"{name}_{key}.so"
            with _building(lib):
                for _ in range(2):  # a library that is intact but does not load is rebuilt once
                    if not _intact(lib):
                        _discard(lib)
                        announce(name, code, attempt, directory)
                        BUILT.append(lib.name)
                        error = _build(compiler, attempt, source, lib)
                        if error is not None:
                            failed = failed or error
                            break
                    loaded = load(lib)
                    if loaded is not None:
                        if attempt is not flags:
                            warnings.warn(f"compiling {name} with {' '.join(flags)} failed, "
                                          f"built with {' '.join(attempt)} instead (slower "
                                          f"code): {failed}", RuntimeWarning, stacklevel=2)
                        return loaded, None
                    error = f"{lib} does not load as {name}"
                    _discard(lib)
    return None, error


def build_own(stem: str, flags: tuple[str, ...], load: Callable[[Path], T | None]
              ) -> tuple[T | None, str]:
    """``load`` of ``trajopt/<stem>.c`` (with its ``<stem>.h``) built by :func:`build_library`
    as ``trajopt_<stem>``, and ""; or None and why it is not there."""
    here = Path(__file__).parent
    library, error = build_library(f"trajopt_{stem}", (here / f"{stem}.c").read_text(), flags,
                                   load, {f"{stem}.h": (here / f"{stem}.h").read_text()})
    if library is None:
        return None, "no C compiler" if error is None else f"its build failed: {error}"
    return library, ""


SECONDS_PER_MB = {"-O3": 25.0, "-O2": 19.0, "-O1": 6.0, "-Og": 7.0}
"""gcc's time per MB of generated C on one core of an x86-64 server, by optimisation level
(the scenario evaluators at -O3, IPOPT's Hessians at -Og, the other derivatives at -O1;
other code builds faster): the libraries of a new robot, built side by side on the slower of
the two 2-core EPYCs the project is measured on."""
ANNOUNCE_SECONDS = 5.0  # builds expected to take longer are announced on stderr


_LEVELLED = re.compile(r'#pragma GCC optimize \("(\w+)"\)\n(.*?)#pragma GCC pop_options', re.S)


def _level(flags: tuple[str, ...]) -> str:
    """The optimisation level that ``flags`` set (the last one given; gcc's -O2 if none)."""
    return next((f for f in reversed(flags) if f in SECONDS_PER_MB), "-O2")


def build_seconds(code: str, flags: tuple[str, ...]) -> float:
    """About how long gcc takes over ``code`` with ``flags`` on one core (s), by
    :data:`SECONDS_PER_MB`: the parts between ``#pragma GCC optimize`` and its pop
    (:func:`optimised_helpers`) at their own level."""
    level = _level(flags)
    parts = [(f"-{m.group(1)}", len(m.group(2))) for m in _LEVELLED.finditer(code)]
    rest = len(code) - sum(size for _, size in parts)
    return (rest * SECONDS_PER_MB[level]
            + sum(size * SECONDS_PER_MB.get(own, SECONDS_PER_MB[level]) for own, size in parts)
            ) / 1e6


def announce(name: str, code: str, flags: tuple[str, ...], directory: Path) -> None:
    """Say on stderr what is being compiled (C ``code``) and about how long it takes, when that
    is long (a robot of many joints or a fine rollout can take minutes and gigabytes of
    gcc)."""
    level, size, seconds = _level(flags), len(code), build_seconds(code, flags)
    if seconds < ANNOUNCE_SECONDS:
        return
    about = f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"
    print(f"trajopt: compiling {name} ({size / 1e6:.1f} MB of C at {level}), about {about}; "
          f"once: later runs load it from {directory}", file=sys.stderr, flush=True)


_BUILD_LOCKS: dict[Path, threading.Lock] = {}
_BUILD_LOCKS_LOCK = threading.Lock()


def _building(lib: Path) -> threading.Lock:
    """The lock held while this process checks, builds or loads ``lib``."""
    with _BUILD_LOCKS_LOCK:
        return _BUILD_LOCKS.setdefault(lib, threading.Lock())


def library_of(fn: ca.Function) -> Path | None:
    """The cached library that a Function returned by :func:`compile_functions` was loaded
    from; None for any other Function."""
    return _LIBRARIES.get(fn)
