"""Files written so that a reader never sees half of one, from any number of threads or
processes at once; and names that every generated C function accepts."""

from __future__ import annotations

import hashlib
import os
import re
import secrets
from pathlib import Path


def partial(path: Path) -> Path:
    """A temporary name beside ``path``, unique to this call (writers in several threads or
    processes never share one); the pid before ``.tmp`` tells whose it is."""
    return path.with_name(f"{path.stem}.{secrets.token_hex(6)}.{os.getpid()}.tmp")


def unlink(path: Path) -> None:
    """Remove ``path`` if it exists; in a read-only directory there is nothing to remove."""
    try:
        path.unlink(missing_ok=True)
    except OSError:
        pass


def atomic_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    temporary = partial(path)
    try:
        temporary.write_text(text)
        os.replace(temporary, path)
    finally:
        unlink(temporary)


def identifier(name: str) -> str:
    """``name`` as a C identifier (what CasADi's Function names must be): itself when it is one,
    else its letters, digits and underscores with an 8-hex digest of the whole name, so that
    two names never map to one ("my-arm" → "my_arm_1b2c3d4e")."""
    if re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) and "__" not in name:
        return name
    cleaned = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", name)).strip("_")
    digest = hashlib.sha256(name.encode()).hexdigest()[:8]
    return f"{cleaned}_{digest}" if cleaned[:1].isalpha() else f"n_{cleaned}_{digest}".replace(
        "__", "_")
