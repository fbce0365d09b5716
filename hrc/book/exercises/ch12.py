"""Chapter 12's checkers: the counts of a class's condition orders (exercise 12.1) and a C1 row
written and read back (exercise 12.4).

The cases, hints and diagnoses of these checkers; the engine that runs them is
:mod:`hrc.book.exercises.core`. Both answers are tables, so each has its own comparator here: it
names the first condition, position or column that differs and says what the slip looks like."""
from __future__ import annotations

import functools
import math
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from ...conditions import CONDITIONS
from .core import Case, Result, run_cases

WHEEL = CONDITIONS[0]
"""The condition of exercise 12.4's rows (C1, the wrist wheel): the trials it reads back are of it."""

__all__ = ["check_position_counts", "check_row_roundtrip"]


# --------------------------------------------------------------------------- 12.1: position counts
def _counts(orders) -> np.ndarray:
    """The reference: how often each condition (rows C1..C4) comes in each position (columns 1..4)."""
    out = np.zeros((len(CONDITIONS), len(CONDITIONS)), dtype=int)
    for order in orders.values():
        for j, c in enumerate(order):
            out[CONDITIONS.index(c), j] += 1
    return out


def _as_counts(got):
    """The student's table as a 4 x 4 array in the order conditions x positions, or a sentence
    saying why it cannot be read so."""
    if isinstance(got, pd.DataFrame):
        rows, cols = [str(i) for i in got.index], [str(c) for c in got.columns]
        if set(cols) & set(CONDITIONS) and not set(rows) & set(CONDITIONS):
            return None, (f"the table's columns are conditions ({', '.join(cols)}): expected one row per condition "
                          "and one column per position (transpose it with .T)")
        if set(rows) & set(CONDITIONS):
            missing = [c for c in CONDITIONS if c not in rows]
            if missing:
                return None, (f"the table has no row for {', '.join(missing)}: a condition that never comes in a "
                              "position still needs its row of counts (0 there)")
            got = got.set_axis(rows, axis=0).loc[list(CONDITIONS)]
        got = got.to_numpy()
    try:
        a = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return None, (f"expected a table of counts (a DataFrame or an array, conditions x positions), got "
                      f"{type(got).__name__}")
    if a.shape != (len(CONDITIONS), len(CONDITIONS)):
        return None, (f"the table has shape {a.shape}, expected {(len(CONDITIONS), len(CONDITIONS))}: one row per "
                      "condition C1..C4, one column per position 1..4")
    return a, None


def _compare_counts(expected, got):
    a, problem = _as_counts(got)
    if problem:
        return problem
    if np.isnan(a).any():
        i, j = (int(k) for k in np.argwhere(np.isnan(a))[0])
        return (f"{CONDITIONS[i]} in position {j + 1} is NaN, expected {expected[i, j]}: a condition that never "
                "comes in a position counts 0 (value_counts leaves it out; fill it with .fillna(0))")
    if np.array_equal(a, expected):
        return None
    if np.array_equal(a, expected.T):
        return ("the table is transposed: expected one row per condition and one column per position, got one row "
                "per position (transpose it with .T)")
    i, j = (int(k) for k in np.argwhere(a != expected)[0])
    sums = a.sum(axis=0)
    extra = ""
    if not np.allclose(sums, expected.sum(axis=0)):
        extra = (f"\n(each position's counts should add up to the {int(expected.sum(axis=0)[0])} students; yours add "
                 f"up to {', '.join(f'{s:g}' for s in sums)})")
    return (f"{CONDITIONS[i]} in position {j + 1}: expected {expected[i, j]}, got {a[i, j]:g}{extra}\n"
            f"expected:\n{_table(expected)}\ngot:\n{_table(a)}")


def _table(a) -> str:
    head = "      " + " ".join(f"pos {j + 1}" for j in range(a.shape[1]))
    return "\n".join([head] + [f"  {c}  " + " ".join(f"{v:5g}" for v in row) for c, row in zip(CONDITIONS, a)])


def check_position_counts(fn) -> Result:
    """Chapter 12, exercise 12.1: ``fn(orders)`` counts, for a dict player -> order of C1..C4 (as
    :func:`hrc.play.classroom.class_orders` returns), how often each condition comes in each
    position: a table with one row per condition C1..C4 and one column per position 1..4 (a
    DataFrame indexed by condition, or a 4 x 4 array), 0 where a condition never comes. Balanced and
    unbalanced classes are both cases: the counts are right or wrong, whatever the design."""
    from ...play import classroom

    def names(n):
        return [f"s{i + 1}" for i in range(n)]

    hint_zero = "count 0 where a condition never comes in a position (value_counts leaves it out: .fillna(0))."
    cases = []
    for title, orders, hint in (
            ("a class of eight (the chapter's class: balanced)", classroom.class_orders(names(8)),
             "count, for each position (each column of pd.DataFrame(orders).T), how often each condition is there."),
            ("a class of six (rows 1 and 2 of the square twice, rows 3 and 4 once)", classroom.class_orders(names(6)),
             "the counts follow the orders as they are: two conditions twice and two once in each position."),
            ("a class of four (one Williams square)", classroom.class_orders(names(4)), ""),
            ("a class of two (some conditions never in some positions)", classroom.class_orders(names(2)), hint_zero),
            ("three players all in the order C1-C2-C3-C4 (not a Williams square)",
             {p: tuple(CONDITIONS) for p in names(3)}, hint_zero)):
        cases.append(Case(title, (orders,), _counts(orders), hint))
    return run_cases("Conditions per position (chapter 12)", "a count of the orders", fn, cases, _compare_counts)


# --------------------------------------------------------------------------- 12.4: a row written and read back
@functools.lru_cache(maxsize=1)
def _trial_measures() -> tuple:
    """The measures of the cases of :func:`check_row_roundtrip`: four finished C1 trials of the
    synthetic study (its shipped rows) and one short C1 trial run here, cut at 3 s (unfinished)."""
    from ... import human, trial
    from ...play import classroom
    from ...study import design

    shipped = design.load_default_study()
    rows = shipped[shipped["condition"] == WHEEL].sort_values("participant").head(4)
    out = []
    for r in rows.itertuples(index=False):
        m = {c: getattr(r, c) for c in classroom.MEASURE_COLUMNS}
        m["finished"] = bool(m["finished"])
        for c in classroom.COUNT_MEASURES:
            m[c] = int(m[c])
        out.append((f"participant {r.participant}'s C1 trial of the synthetic study (finished)",
                    {"condition": WHEEL, **m}))
    cut = trial.run_trial(human.population(20, seed=0)[1], WHEEL, seed=12, max_time=3.0)
    out.append(("a C1 trial cut at 3 s (unfinished)", dict(cut.measures)))
    return tuple(out)


def _compare_row(expected, got):
    from ...play import classroom

    measures, folder = expected
    if isinstance(got, dict):
        return ("got a dict (the row of make_row?): return the table read back from the file, "
                "classroom.read_rows(classroom.write_row(folder, row))")
    if not isinstance(got, pd.DataFrame):
        return f"expected the table classroom.read_rows returns (a pandas DataFrame), got {type(got).__name__}"
    files = sorted(p.name for p in Path(folder).glob("*.csv"))
    if not files:
        return "nothing was written into `folder`: write the row there with classroom.write_row(folder, row)"
    if len(got) != 1:
        return f"the table read back has {len(got)} rows, expected 1 (the one row of this trial)"
    missing = [c for c in classroom.ROW_COLUMNS if c not in got.columns]
    if missing:
        return (f"the table read back lacks column(s) {', '.join(missing)}: return what classroom.read_rows reads, "
                "not a selection of its columns")
    row = got.iloc[0]
    if row["condition"] != WHEEL:
        return f"the row is for condition {row['condition']}, expected C1 (the exercise's trials are C1 trials)"
    seq = str(row["sequence"]).split("-")
    if WHEEL in seq and int(row["order"]) != seq.index(WHEEL) + 1:
        return f"order is {row['order']}, but C1 is in position {seq.index('C1') + 1} of the sequence {row['sequence']}"
    for c in classroom.MEASURE_COLUMNS:
        want, have = measures[c], row[c]
        same = (bool(want) == bool(have)) if c == "finished" else math.isclose(float(want), float(have),
                                                                                rel_tol=1e-9, abs_tol=1e-12)
        if not same:
            return (f"column {c}: the trial's measures say {want}, the row read back holds {have}\n"
                    "(does the row come from the function's own `measures` argument, not from a trial defined "
                    "elsewhere in the notebook?)")
    return None


def check_row_roundtrip(fn) -> Result:
    """Chapter 12, exercise 12.4: ``fn(measures, folder)`` makes a C1 row from a trial's ``measures``
    (``TrialResult.measures``) with :func:`hrc.play.classroom.make_row` (any name, ratings and
    sequence), writes it into ``folder`` with :func:`~hrc.play.classroom.write_row` and returns the
    table :func:`~hrc.play.classroom.read_rows` reads back. Checked: one row, every row column,
    condition C1 at its position in the sequence, and every measure column equal to ``measures``,
    for four finished trials of the synthetic study and one unfinished short trial."""
    if fn is not None and callable(fn):
        measures = _trial_measures()
    else:                                  # refused or "not done" by run_cases before any case runs
        measures = (("no function", {}),)
    with tempfile.TemporaryDirectory(prefix="hrc-ex12-") as tmp:
        cases = []
        for k, (title, m) in enumerate(measures):
            folder = Path(tmp) / f"case{k + 1}"
            hint = ("make_row(measures, player=..., condition='C1', order=<C1's position in your sequence>, "
                    "sequence=..., trial_seed=..., ratings={...}), then classroom.read_rows(classroom.write_row("
                    "folder, row)).")
            if not m.get("finished", True):
                hint = ("an unfinished trial goes through make_row like any other: finished stays False and the "
                        "assembly time is the time of the cut. " + hint)
            cases.append(Case(title, (m, folder), (m, folder), hint))
        return run_cases("A C1 row written and read back (chapter 12)", "the trial's measures", fn, cases,
                         _compare_row)
