"""Checks of the data arguments of the plotting functions (issue 19), private to ``hrc.figures``.

A figure function gets a dict of runs, a DataFrame, a result object or an array; a wrong one must be
named in a ValueError before any drawing, not fail somewhere inside matplotlib or pandas. These
checks only look (type, required columns/attributes, dimensions): a valid argument is returned
unchanged, so no plot changes. Numbers go through :mod:`hrc._checks`.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from .._checks import kind


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def mapping(value, name: str, what: str) -> Mapping:
    """A non-empty dict-like ``{label: what}``."""
    if not isinstance(value, Mapping):
        raise ValueError(f"{name} = {_show(value)} is invalid: must be a dict {{label: {what}}}, not {kind(value)}")
    if not value:
        raise ValueError(f"{name} = {{}} is invalid: must hold at least one {what}")
    return value


def has(value, name: str, attrs: tuple[str, ...], what: str):
    """An object with the attributes ``attrs`` (e.g. a TrialResult has ``log`` and ``measures``)."""
    missing = [a for a in attrs if not hasattr(value, a)]
    if value is None or missing:
        raise ValueError(f"{name} = {_show(value)} is invalid: must be {what} (with {', '.join(attrs)}), "
                         f"not {kind(value)}{f' lacking {missing[0]!r}' if value is not None else ''}")
    return value


def table(value, name: str, columns: tuple[str, ...] = (), what: str = "a DataFrame") -> pd.DataFrame:
    """A pandas DataFrame holding ``columns``."""
    if not isinstance(value, pd.DataFrame):
        raise ValueError(f"{name} = {_show(value)} is invalid: must be {what} (a pandas DataFrame"
                         f"{' with columns ' + ', '.join(columns) if columns else ''}), not {kind(value)}")
    for col in columns:
        if col not in value:
            raise ValueError(f"{name} is missing column {col!r} (need {', '.join(columns)})")
    return value


def array(value, name: str, ndim: int, rows: int | None = None, min_cols: int | None = None,
          what: str = "") -> np.ndarray:
    """A numeric array (NaN allowed: plots show gaps) of ``ndim`` dimensions; with ``rows`` its
    first dimension must be that long, with ``min_cols`` its second at least that long."""
    desc = what or f"a {ndim}-D array of numbers"
    raw = np.asarray(value) if value is not None else None
    if raw is None or raw.dtype.kind not in "iuf":
        raise ValueError(f"{name} = {_show(value)} is invalid: must be {desc}, not {kind(value)}")
    if raw.ndim != ndim:
        raise ValueError(f"{name} has shape {raw.shape}: must be {desc}")
    if rows is not None and raw.shape[0] != rows:
        raise ValueError(f"{name} has shape {raw.shape}: must have {rows} rows, one per time step")
    if min_cols is not None and raw.shape[1] < min_cols:
        raise ValueError(f"{name} has shape {raw.shape}: must have at least {min_cols} columns")
    return raw


def axes(value, name: str = "ax"):
    """None (a new figure) or a matplotlib Axes."""
    from matplotlib.axes import Axes

    if value is not None and not isinstance(value, Axes):
        raise ValueError(f"{name} = {_show(value)} is invalid: must be None or a matplotlib Axes, not {kind(value)}")
    return value
