"""Errors of the learning baselines: bad datasets and bad checkpoints (both ``ValueError`` subclasses)."""

from __future__ import annotations

from pkm_env.errors import InvalidInputError

__all__ = ["DatasetError", "CheckpointError", "OutputExistsError", "MissingExtraError"]


class DatasetError(InvalidInputError):
    """A demonstration dataset is missing, corrupt, or was recorded for other observation/action spaces."""


class CheckpointError(InvalidInputError):
    """A saved policy folder is missing, corrupt, or was made for other observation/action spaces."""


class OutputExistsError(InvalidInputError):
    """An output folder already exists and ``force`` was not given."""


class MissingExtraError(ImportError):
    """An optional dependency (extra ``train`` or ``data``) is not installed; the message says how to get it."""


def require(module: str, extra: str):
    """Import ``module`` or raise :class:`MissingExtraError` naming the ``pip install`` command."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - the extras are installed in the project's venv
        raise MissingExtraError(f"{module} is needed here: pip install 'pkm-env[{extra}]'") from exc
