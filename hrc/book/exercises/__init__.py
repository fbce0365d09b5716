"""Checkers for the "write it yourself" exercises of the chapters.

Such an exercise gives a stub, a function with ``raise NotImplementedError`` for the student to
fill in, and a check call on it, e.g. ``exercises.check_rollout(rollout)``. A checker runs the
function on a few edge cases and random cases, compares every answer with the library (the
implementation the chapter explains), and

* prints "not done yet" while the stub is unfilled (it raises ``NotImplementedError`` or returns
  ``None`` on the first case). Nothing is raised, so a notebook with open exercises still runs
  top to bottom;
* prints a short "well done" when every case agrees;
* raises :class:`WrongAnswer` at the first case that does not agree. Its message names the case,
  shows what was expected and what came back, says what the difference looks like (a flipped
  sign, a transpose, a factor of 2, ...) and gives a hint. In a notebook only that message is
  shown, no traceback, and the run stops there like a failing test.

Every checker returns a :class:`Result` (true once passed). The cases are fixed (seeded), so a
check gives the same verdict each time. The instructor notebooks run each checker on the
reference solution, so CI checks the checkers against the library too.

One module per chapter holds that chapter's checkers with their cases and hints (``ch03``:
:func:`check_damped_pinv`, :func:`check_clik_tick`; ``ch04``: :func:`check_rollout`,
:func:`check_qp`; ``ch02`` :func:`check_arc_length`, ``ch05`` :func:`check_rls_update`, ``ch06``
:func:`check_trust_tick`, ``ch07`` :func:`check_trust_rollout`, ``ch08`` :func:`check_face`,
``ch10`` :func:`check_rm_anova`, ``ch12`` :func:`check_position_counts`, :func:`check_row_roundtrip`);
:mod:`.core` holds what they share (the cases, the engine, the messages, the comparators). A chapter
calls ``exercises.check_x(fn)`` after ``from hrc import exercises``; ``exercises.ch03.check_clik_tick``
is the same function.
"""
from __future__ import annotations

from . import ch02, ch03, ch04, ch05, ch06, ch07, ch08, ch10, ch12, core
from .ch02 import check_arc_length
from .ch03 import check_clik_tick, check_damped_pinv
from .ch04 import check_qp, check_rollout
from .ch05 import check_rls_update
from .ch06 import check_trust_tick
from .ch07 import check_trust_rollout
from .ch08 import check_face
from .ch10 import check_rm_anova
from .ch12 import check_position_counts, check_row_roundtrip
from .core import Case, NotAFunction, Result, WrongAnswer

CHAPTERS = {"02": ch02, "03": ch03, "04": ch04, "05": ch05, "06": ch06, "07": ch07, "08": ch08, "10": ch10,
            "12": ch12}
"""The checker module of each chapter that has "write it yourself" exercises, by chapter number."""

__all__ = [
    "Result", "WrongAnswer", "NotAFunction", "Case", "CHAPTERS",
    "core", "ch02", "ch03", "ch04", "ch05", "ch06", "ch07", "ch08", "ch10", "ch12",
    "check_arc_length", "check_damped_pinv", "check_clik_tick", "check_rollout", "check_qp",
    "check_rls_update", "check_trust_tick", "check_trust_rollout", "check_face", "check_rm_anova",
    "check_position_counts", "check_row_roundtrip",
]
