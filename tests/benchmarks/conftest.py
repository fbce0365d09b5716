"""Shared set-up of the benchmarks (``make bench``): recorded MPC inputs, sizes, a summary table.

Sizes are small by default so ``make bench`` stays within a few minutes; set
``HRC_BENCH_FULL=1`` for every recorded tick, and ``HRC_BENCH_STUDY_N=4,8,20,40`` for the study's
growth with participants (default ``2``).
"""
from __future__ import annotations

import warnings

import pandas as pd
import pytest

_ROWS: list[dict] = []


@pytest.fixture(scope="session")
def bench_rows():
    """Rows appended by the benchmarks, printed as one table at the end of the session."""
    return _ROWS


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def pytest_terminal_summary(terminalreporter):
    if not _ROWS:
        return
    df = pd.DataFrame(_ROWS)
    with pd.option_context("display.width", 200, "display.max_columns", 20, "display.max_rows", 200):
        for kind, part in df.groupby("kind", sort=False):
            terminalreporter.write_sep("-", f"hrc bench: {kind}")
            terminalreporter.write_line(part.drop(columns="kind").dropna(axis=1, how="all")
                                        .to_string(index=False, float_format=lambda x: f"{x:.4g}"))
