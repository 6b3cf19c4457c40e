"""What this processor is and has, read from /proc/cpuinfo without importing anything heavy
(:mod:`trajopt.blas` needs it before numpy loads)."""

from __future__ import annotations

import functools
import os
import platform

X86_64 = platform.machine() in ("x86_64", "AMD64")
SIMD = ("sse2", "avx2", "avx512")
"""Vector widths the generated code can be built for, narrowest first."""


@functools.cache
def cpuinfo() -> dict[str, str]:
    """The first ``model name`` and ``flags`` lines of /proc/cpuinfo as read, by key (empty
    when it is not readable)."""
    found: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as lines:
            for line in lines:
                key = line.split(":", 1)[0].strip()
                if key in ("model name", "flags") and key not in found:
                    found[key] = line
                if len(found) == 2:
                    break
    except OSError:
        pass
    return found


def model() -> str:
    """The processor's model name (``platform.processor()`` where /proc/cpuinfo has none)."""
    line = cpuinfo().get("model name")
    return line.split(":", 1)[1].strip() if line else platform.processor()


def features() -> set[str]:
    """The processor's feature flags (``avx2``, ``avx512f``, ...); empty off x86-64."""
    return set(cpuinfo().get("flags", ":").split(":", 1)[1].split()) if X86_64 else set()


def simd() -> str:
    """The widest of :data:`SIMD` this processor runs, capped by ``$TRAJOPT_SIMD`` (which
    builds for a narrower processor's path, e.g. ``avx2`` on an AVX-512 machine, for testing);
    ``"sse2"`` off x86-64 too (no vector flags)."""
    have = features()
    widest = "avx512" if "avx512f" in have else "avx2" if "avx2" in have else "sse2"
    cap = os.environ.get("TRAJOPT_SIMD", "").strip().lower()
    if cap and cap not in SIMD:
        raise ValueError(f"TRAJOPT_SIMD must be one of {SIMD}, got {cap!r}")
    return min(widest, cap or widest, key=SIMD.index)
