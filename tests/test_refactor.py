"""The bundled scenarios give the numbers stored in tests/data/evaluate_reference.npz (written by
tests/data/make_evaluate_reference.py): refactors of the problem code change no number."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import problems

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(DATA))
from make_evaluate_reference import CASES  # noqa: E402

STORED = np.load(DATA / "evaluate_reference.npz")


@pytest.mark.parametrize(("name", "options"), CASES)
def test_evaluate_gives_the_stored_numbers(name, options):
    key = name + "".join(f"__{k}={v}" for k, v in options.items())
    p = problems.get(name, compiled=False, **options)
    X = STORED[f"{key}__X"]
    F, G = p.evaluate(X)
    np.testing.assert_allclose(F, STORED[f"{key}__F"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(G, STORED[f"{key}__G"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(p.default_guess(), X[-1], rtol=0, atol=1e-9)
