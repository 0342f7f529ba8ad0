"""One place for checking user input: shapes, finiteness and ranges (STYLE point 6)."""

from __future__ import annotations

import numpy as np

from .errors import InvalidInputError

__all__ = ["as_batch", "check_finite", "broadcast_batch"]


def as_batch(name: str, value, tail_shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a float64 array of shape ``(..., *tail_shape)`` with finite entries.

    Parameters
    ----------
    name : str
        Argument name, used in the error message.
    value : array_like
        The user's input.
    tail_shape : tuple of int
        Required trailing shape, e.g. ``(3,)`` for a pose.

    Raises
    ------
    InvalidInputError
        If the trailing axes do not match or an entry is NaN or infinite.

    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: expected a numeric array of shape (..., "
                                f"{', '.join(map(str, tail_shape))}), got {value!r}") from exc
    n = len(tail_shape)
    if arr.ndim < n or tuple(arr.shape[arr.ndim - n:]) != tuple(tail_shape):
        raise InvalidInputError(
            f"{name}: expected shape (..., {', '.join(map(str, tail_shape))}), got {arr.shape}")
    check_finite(name, arr)
    return arr


def check_finite(name: str, arr: np.ndarray) -> None:
    """Raise :class:`InvalidInputError` naming ``name`` if ``arr`` has a NaN or infinite entry."""
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InvalidInputError(
            f"{name}: every entry must be finite, got {arr[tuple(bad)]} at index {tuple(bad.tolist())}")


def broadcast_batch(**arrays: np.ndarray) -> list[np.ndarray]:
    """Broadcast the leading (batch) axes of several arrays that already have their tail shapes.

    Each keyword is ``name=(array, n_tail_axes)``; the returned arrays share one batch shape.
    """
    items = list(arrays.items())
    try:
        batch = np.broadcast_shapes(*(a.shape[: a.ndim - k] for _, (a, k) in items))
    except ValueError as exc:
        shapes = ", ".join(f"{name}{a.shape}" for name, (a, _) in items)
        raise InvalidInputError(f"batch axes do not broadcast: {shapes}") from exc
    return [np.broadcast_to(a, batch + a.shape[a.ndim - k:]) for _, (a, k) in items]
