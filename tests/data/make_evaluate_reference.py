"""Write tests/data/evaluate_reference.npz: F and G of every bundled scenario (and planar_reach
with a fixed base) at seeded points, so that refactors of the problem code can be checked to
change no number (tests/test_refactor.py). Run: python tests/data/make_evaluate_reference.py

Cases already stored are kept as they are (a new scenario adds its own); delete the file to
write every case again."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import problems

CASES = [(name, {}) for name in problems.names()] + [("planar_reach", {"base": "fixed"})]


def points(p, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = rng.uniform(p.lower, p.upper, size=(4, p.n_var))
    return np.vstack([X, p.default_guess()])


def main() -> None:
    path = Path(__file__).with_name("evaluate_reference.npz")
    out = dict(np.load(path)) if path.exists() else {}
    for name, options in CASES:
        key = name + "".join(f"__{k}={v}" for k, v in options.items())
        if f"{key}__X" in out:
            continue
        p = problems.get(name, compiled=False, **options)
        X = points(p)
        F, G = p.evaluate(X)
        out[f"{key}__X"], out[f"{key}__F"], out[f"{key}__G"] = X, F, G
    np.savez_compressed(path, **out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
