"""A Python Callback in the place of one of IPOPT's NLP functions (the modified and the
parallel Hessian, the gradient and Jacobian read from an iterate)."""

from __future__ import annotations

import casadi as ca

_ALIVE: list[NLPCallback] = []
"""Every NLPCallback made: CasADi calls a Python Callback only while the Python object lives,
and the nlpsol that calls it (or a Function taken from it with ``get_function``) may outlive
the solver or cache entry that made it. A few small objects per NLP solver or structure
built."""


class NLPCallback(ca.Callback):
    """A Callback with the inputs of ``like`` (names and sparsities) and its outputs' names,
    the outputs of ``sparsities`` (default: ``like``'s); constructed as ``name``, and alive as
    long as the process (:data:`_ALIVE`)."""

    def __init__(self, name: str, like: ca.Function,
                 sparsities: list[ca.Sparsity] | None = None) -> None:
        ca.Callback.__init__(self)
        self._like = like
        self._sparsities = sparsities or [like.sparsity_out(i) for i in range(like.n_out())]
        self.construct(name, {})
        _ALIVE.append(self)

    def get_n_in(self) -> int:
        return self._like.n_in()

    def get_n_out(self) -> int:
        return len(self._sparsities)

    def get_name_in(self, i: int) -> str:
        return self._like.name_in(i)

    def get_name_out(self, i: int) -> str:
        return self._like.name_out(i)

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self._like.sparsity_in(i)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._sparsities[i]


def made() -> list[NLPCallback]:
    """Every NLPCallback of the process, oldest first."""
    return list(_ALIVE)
