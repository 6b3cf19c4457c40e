"""A Python Callback in the place of IPOPT's ``hess_lag`` (the modified and the parallel
Hessian are two)."""

from __future__ import annotations

import casadi as ca

_ALIVE: list[HessianCallback] = []
"""Every HessianCallback made: CasADi calls a Python Callback only while the Python object
lives, and the nlpsol that calls it (or a Function taken from it with ``get_function``) may
outlive the solver or cache entry that made it. One small object per NLP solver or structure
built."""


class HessianCallback(ca.Callback):
    """A Callback with the inputs of ``like`` ((x, p, lam_f, lam_g): names and sparsities)
    and one output, named as ``like``'s, of ``sparsity``; constructed as ``name``, and alive
    as long as the process (:data:`_ALIVE`)."""

    def __init__(self, name: str, like: ca.Function, sparsity: ca.Sparsity) -> None:
        ca.Callback.__init__(self)
        self._like, self._sparsity = like, sparsity
        self.construct(name, {})
        _ALIVE.append(self)

    def get_n_in(self) -> int:
        return self._like.n_in()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return self._like.name_in(i)

    def get_name_out(self, i: int) -> str:
        return self._like.name_out(0)

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self._like.sparsity_in(i)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._sparsity


def made() -> list[HessianCallback]:
    """Every HessianCallback of the process, oldest first."""
    return list(_ALIVE)
