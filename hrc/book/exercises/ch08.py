"""Chapter 08's checker: the face of Section IV-D.

The cases, hints and diagnoses of this checker; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import math

from .core import Case, Result, run_cases

__all__ = ["check_face"]


def check_face(fn) -> Result:
    """Chapter 08: ``fn(I_S, I_E, L_S, L_E)`` returns "worried", "bored" or "happy" (Section IV-D;
    a lost hand, I_S = NaN, is worried). Reference: :func:`hrc.emotion.expression`."""
    from ... import emotion

    cases = []
    for name, I_S, I_E, hint in [
        ("hand far, in step", 0.50, 0.0, ""),
        ("hand far, robot 0.6 ahead", 0.50, 0.6, "bored needs a safe hand and I_E > L_E."),
        ("I_E = L_E exactly", 0.30, 0.5, "bored needs I_E strictly above L_E: at I_E = L_E the face is happy."),
        ("I_S = L_S exactly", 0.15, 0.0, "worried includes the boundary: I_S <= L_S."),
        ("hand close, robot far ahead", 0.05, 0.9, "safety first: a close hand is worried whatever I_E."),
        ("hand lost (I_S = NaN)", math.nan, 0.0,
         "NaN compares False with everything: test for it (math.isnan) before the thresholds."),
        ("hand lost, robot far ahead", math.nan, 0.9, "a lost hand is worried, whatever I_E."),
        ("robot behind (I_E < 0)", 0.40, -0.4, ""),
    ]:
        cases.append(Case(name, (I_S, I_E, 0.15, 0.5), emotion.expression(I_S, I_E, 0.15, 0.5), hint))

    def compare(expected, got):
        if got == expected:
            return None
        return f"expected {expected!r}, got {got!r}"

    return run_cases("The face of Section IV-D (chapter 08)", "hrc.emotion.expression", fn, cases, compare)
