"""Exceptions raised by the model: every one is a ``ValueError`` or ``RuntimeError`` subclass."""

from __future__ import annotations

__all__ = ["InvalidInputError", "UnreachableError", "ConvergenceError", "SingularityError"]


class InvalidInputError(ValueError):
    """An argument has the wrong shape, a non-finite entry or a value outside its allowed range."""


class UnreachableError(ValueError):
    """A pose cannot be reached by at least one chain for the given ``zeta``.

    Attributes
    ----------
    chain : int
        Index (0, 1, 2) of the first chain that cannot close.
    excess_m : float
        How far, in metres, the distance ``|C_i - A_i|`` lies outside ``[|l2 - l3|, l2 + l3]``
        for that chain (the worst sample of a batch).

    """

    def __init__(self, message: str, chain: int = -1, excess_m: float = float("nan")):
        super().__init__(message)
        self.chain = chain
        self.excess_m = excess_m


class ConvergenceError(RuntimeError):
    """An iterative solver (forward kinematics) did not converge; no result is returned."""


class SingularityError(ValueError):
    """A configuration is singular where a finite answer was requested."""
