"""The shared core of the exercise checkers: what a check finds (:class:`Result`), one case
(:class:`Case`: arguments, the library's answer, hints), the engine that runs a student's function
on the cases and prints or raises (:func:`run_cases`), and the comparators whose messages say how
an answer differs (:func:`compare_with_relation` for one array, :func:`compare_parts` for named
parts). What is printed and raised is described in :mod:`hrc.book.exercises`; the cases of each
chapter are in its own module (``ch02`` ... ``ch10``).
"""
from __future__ import annotations

import copy
import math
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ... import _checks

STATUSES = ("passed", "not done")
"""The statuses of a :class:`Result`."""

__all__ = ["STATUSES", "Result", "NotAFunction", "WrongAnswer", "Case", "run_cases", "compare_parts",
           "compare_with_relation"]


@dataclass(frozen=True)
class Result:
    """What a checker found: ``status`` is ``"passed"`` or ``"not done"``; true once passed.
    (A wrong answer raises :class:`WrongAnswer` instead.) The message was printed already, so a
    notebook shows nothing more when a check call is the last line of a cell."""

    exercise: str
    status: str
    message: str
    n_cases: int = 0

    def __post_init__(self) -> None:
        for name in ("exercise", "message"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"Result.{name} = {getattr(self, name)!r:.80} is invalid: must be a string")
        _checks.choice(self.status, "Result.status", STATUSES)
        _checks.integer(self.n_cases, "Result.n_cases", 0)

    def __bool__(self) -> bool:
        return self.status == "passed"

    def _ipython_display_(self) -> None:
        pass


class NotAFunction(TypeError, ValueError):
    """A checker was given something that is not a function (``check(42)``, ``check(f())``): a
    TypeError for the student, a ValueError like every other bad argument of the library."""


class WrongAnswer(AssertionError):
    """A student's function disagrees with the library on one case: ``case`` names it and the
    message says how. In IPython it renders as the message alone (no traceback)."""

    def __init__(self, exercise: str, case: str, message: str):
        super().__init__(message)
        self.exercise, self.case, self.message = exercise, case, message

    def _render_traceback_(self) -> list[str]:
        return self.message.splitlines()


@dataclass
class Case:
    """One call of the student's function: ``args`` (deep-copied for each call), the library's
    ``expected`` answer and a ``hint`` shown if this case fails: a string, or a dict from the name
    of the part that fails (``"F"``, ``"theta"``...) to a hint, ``None`` for any other part."""

    name: str
    args: tuple
    expected: Any
    hint: str | dict = ""

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.strip()):
            raise ValueError(f"Case.name = {self.name!r} is invalid: must be a non-empty string")
        if not isinstance(self.args, tuple):
            raise ValueError(f"Case.args = {self.args!r:.80} is invalid: must be a tuple of the call's arguments")
        if not isinstance(self.hint, (str, dict)):
            raise ValueError(f"Case.hint = {self.hint!r:.80} is invalid: must be a string or a dict {{part: hint}}")

    def hint_for(self, part: str | None) -> str:
        if part is not None and not isinstance(part, str):
            raise ValueError(f"part = {part!r} is invalid: must be the name of a part of the answer (a string) or None")
        if isinstance(self.hint, dict):
            return self.hint.get(part) or self.hint.get(None, "")
        return self.hint


_LIBRARY = Path(__file__).resolve().parents[2]
"""The ``hrc`` package folder: frames in it are the library's, not the student's."""


def _theirs(exc: BaseException) -> list:
    """The frames of ``exc``'s traceback in the student's own code (not the library's, not an
    installed package's)."""
    return [f for f in traceback.extract_tb(exc.__traceback__)
            if "site-packages" not in f.filename and not Path(f.filename).resolve().is_relative_to(_LIBRARY)]


def _where(exc: BaseException) -> str:
    """The line of the student's own code where ``exc`` was raised (no file names: they are paths
    of the machine)."""
    frames = _theirs(exc)
    if not frames:
        return ""
    f = frames[-1]
    code = f" `{f.line.strip()}`" if f.line else ""
    return f" (in `{f.name}`, line {f.lineno}:{code})"


def _raised_in(exc: BaseException) -> str | None:
    """The name of the student's function that raised ``exc`` (the innermost frame of their code)."""
    frames = _theirs(exc)
    return frames[-1].name if frames and frames[-1].name != "<module>" else None


def _fmt(x) -> str:
    if isinstance(x, str):
        return repr(x)
    if isinstance(x, dict):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in x.items()) + "}"
    if isinstance(x, (tuple, list)) and not _is_numeric(x):
        return "(" + ", ".join(_fmt(v) for v in x) + ")"
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return repr(x)
    if a.ndim == 0:
        return f"{float(a):.6g}"
    with np.printoptions(precision=5, suppress=False, threshold=24, edgeitems=3, linewidth=100):
        text = np.array2string(a, separator=", ")
    return text if a.ndim < 2 else f"shape {a.shape}:\n      " + text.replace("\n", "\n      ")


def _is_numeric(x) -> bool:
    try:
        np.asarray(x, dtype=float)
        return True
    except (TypeError, ValueError):
        return False


def run_cases(title: str, reference: str, fn, cases: Sequence[Case], compare: Callable[[Any, Any], str | None],
           diagnose: Callable[[Case, Any], str | None] | None = None) -> Result:
    """Run ``fn`` on ``cases``, each compared with its expected answer by ``compare(expected, got)``
    (None when they agree, else a sentence or (sentence, part)); ``diagnose(case, got)`` may name a
    known slip. What is printed or raised: :mod:`hrc.book.exercises`."""
    for label, text in (("title", title), ("reference", reference)):
        if not (isinstance(text, str) and text.strip()):
            raise ValueError(f"{label} = {text!r:.80} is invalid: must be a non-empty string")
    if isinstance(cases, (str, bytes)) or not isinstance(cases, Sequence) or not cases \
            or not all(isinstance(c, Case) for c in cases):
        raise ValueError(f"cases = {cases!r:.80} is invalid: must be a non-empty sequence of Case")
    for label, f in (("compare", compare), ("diagnose", diagnose)):
        if not (callable(f) or (label == "diagnose" and f is None)):
            raise ValueError(f"{label} = {f!r:.80} is invalid: must be a function (expected, got) -> problem or None")
    name = getattr(fn, "__name__", "your function")
    if fn is None:
        return _not_done(title, name, "it is None")
    if not callable(fn):
        raise NotAFunction(f"{title}: fn = {fn!r:.80} is invalid: pass the function itself (e.g. "
                           f"`check(my_function)`), got {fn!r:.80}")
    for i, case in enumerate(cases):
        try:
            got = fn(*copy.deepcopy(case.args))
        except NotImplementedError as exc:
            if i == 0:
                raiser = _raised_in(exc)
                if raiser and raiser != name:           # fn itself may be done: a stub it calls is not
                    return _not_done(title, raiser, f"`{name}` calls `{raiser}`, which still raises "
                                     "NotImplementedError", first=True)
                return _not_done(title, name, "it still raises NotImplementedError")
            raise WrongAnswer(title, case.name, _message(
                title, name, reference, case, f"`{name}` raised NotImplementedError on this case{_where(exc)}, "
                "after answering the earlier ones.")) from exc
        except Exception as exc:                             # noqa: BLE001 - any error of the student's code
            raise WrongAnswer(title, case.name, _message(
                title, name, reference, case,
                f"`{name}` raised {type(exc).__name__}: {exc}{_where(exc)}")) from exc
        if got is None:
            if i == 0:
                return _not_done(title, name, "it returns None")
            raise WrongAnswer(title, case.name, _message(title, name, reference, case,
                                                         f"`{name}` returned None on this case."))
        problem = compare(case.expected, got)
        if problem:
            problem, part = problem if isinstance(problem, tuple) else (problem, None)
            try:
                extra = diagnose(case, got) if diagnose else None
            except Exception:                                # noqa: BLE001 - a diagnosis is optional
                extra = None
            raise WrongAnswer(title, case.name, _message(title, name, reference, case, problem, extra, part))
    msg = f"Well done: `{name}` agrees with {reference} on all {len(cases)} cases."
    print(msg)
    return Result(title, "passed", msg, len(cases))


def _not_done(title: str, name: str, why: str, first: bool = False) -> Result:
    todo = (f"Finish `{name}` first (its own exercise, above), run its cell, then run this check again."
            if first else f"Fill in `{name}` above, run its cell, then run this check again.")
    msg = f"{title}: not done yet ({why}).\n{todo}"
    print(msg)
    return Result(title, "not done", msg, 0)


def _message(title, name, reference, case: Case, problem: str, extra: str | None = None,
             part: str | None = None) -> str:
    lines = [f"{title}: `{name}` does not agree with {reference} yet.",
             f"  case: {case.name}", "  " + problem.replace("\n", "\n  ")]
    if extra:
        lines.append("  looks like: " + extra)
    hint = case.hint_for(part)
    if hint:
        lines.append("  hint: " + hint)
    return "\n".join(lines)


# --------------------------------------------------------------------------- comparators
def _compare_array(expected, got, rtol: float = 1e-6, atol: float = 1e-9, what: str = "the answer") -> str | None:
    """None if ``got`` matches the array ``expected``; else a sentence saying how it differs."""
    exp = np.asarray(expected, dtype=float)
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return f"{what} should be numbers of shape {exp.shape}, got {type(got).__name__}: {got!r}"
    if g.shape != exp.shape:
        if g.size == exp.size and exp.ndim <= 1 and g.squeeze().shape == exp.shape:
            g = g.reshape(exp.shape)                       # a column or row vector: accept it
        else:
            hint = ""
            if exp.ndim == 2 and g.shape == exp.shape[::-1]:
                hint = " (the transposed shape: a missing or extra transpose?)"
            elif exp.ndim == 1 and g.ndim == 1 and g.size == exp.size + 1:
                hint = " (one entry too many: does it include the starting value?)"
            return f"{what} has shape {g.shape}, expected {exp.shape}{hint}"
    if not np.isfinite(g).all():
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(g))[0])
        return (f"{what} contains {g[idx]} at index {list(idx)} (a division by zero or an undefined "
                f"direction?); expected {_fmt(exp[idx])} there")
    tol = atol + rtol * max(1.0, float(np.max(np.abs(exp))) if exp.size else 1.0)
    err = np.abs(g - exp)
    if exp.size == 0 or float(err.max()) <= tol:
        return None
    idx = tuple(int(i) for i in np.unravel_index(int(np.argmax(err)), exp.shape)) if exp.ndim else ()
    where = f"at index {list(idx)}: expected {_fmt(exp[idx])}, got {_fmt(g[idx])}" if idx else ""
    if exp.size > 16:                                      # too long to print: the worst entry only
        return f"{what} (shape {exp.shape}) differs by up to {float(err.max()):.3g}, {where}"
    pad = " " * len(f"expected {what}: ")
    where = f"\n(largest difference {where})" if idx and exp.size > 1 else ""
    if _fmt(exp) == _fmt(g):                               # they print alike: say by how much they differ
        where += (f"\n(they differ by up to {float(err.max()):.2g}, below the printed precision; "
                  f"the tolerance is {tol:.2g})")
    return f"expected {what}: {_fmt(exp)}\n{'got:'.ljust(len(pad))}{_fmt(g)}{where}"


def _relation(expected, got) -> str | None:
    """Name a simple relation between a wrong answer and the right one, if there is one."""
    exp = np.asarray(expected, dtype=float)
    try:
        g = np.asarray(got, dtype=float).reshape(exp.shape)
    except (TypeError, ValueError):
        return None
    if not np.isfinite(g).all() or not np.any(exp):
        return None
    tol = 1e-6 * max(1.0, float(np.max(np.abs(exp))))
    close = lambda a: bool(np.max(np.abs(a - g)) <= tol)  # noqa: E731
    if close(-exp):
        return "the sign is flipped."
    if close(2 * exp):
        return "twice the right value (a factor 2 too many)."
    if close(exp / 2):
        return "half the right value (a factor 2 missing)."
    if exp.ndim == 2 and exp.shape[0] == exp.shape[1] and close(exp.T):
        return "the transpose of the right matrix."
    return None


def _parts(got, names: Sequence[str]):
    """The named parts of a student's answer: a tuple/list in the order of ``names`` or a dict."""
    if isinstance(got, dict):
        missing = [n for n in names if n not in got]
        if missing:
            return None, f"the returned dict has no {', '.join(map(repr, missing))} (expected keys {list(names)})"
        return [got[n] for n in names], None
    if isinstance(got, (tuple, list)) and len(got) == len(names):
        return list(got), None
    return None, (f"expected {len(names)} results ({', '.join(names)}), as a tuple in that order or a "
                  f"dict; got {type(got).__name__}" + (f" of length {len(got)}" if hasattr(got, "__len__") else ""))


def _tolerances(rtol, atol) -> None:
    for label, x in (("rtol", rtol), ("atol", atol)):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
            raise ValueError(f"{label} = {x!r} is invalid: must be a finite number >= 0")


def compare_parts(names: Sequence[str], rtol: float = 1e-6, atol: float = 1e-9):
    """A ``compare`` for :func:`run_cases` when the answer has named parts (``("P", "q")``), given
    as a tuple in that order or a dict: the first part that differs is named, with its relation
    to the right one (a flipped sign, a factor 2, a transpose) when there is one."""
    if isinstance(names, str) or not isinstance(names, Sequence) or not names \
            or not all(isinstance(n, str) and n for n in names):
        raise ValueError(f"names = {names!r:.80} is invalid: must be a non-empty sequence of part names (strings)")
    _tolerances(rtol, atol)

    def compare(expected, got):
        parts, problem = _parts(got, names)
        if problem:
            return problem
        for n, e, g in zip(names, expected, parts):
            p = _compare_array(e, g, rtol, atol, what=n)
            if p:
                rel = _relation(e, g)
                return p + (f"\n({n}: {rel})" if rel else ""), n
        return None
    return compare


def compare_with_relation(rtol: float = 1e-6, atol: float = 1e-9, what: str = "the answer"):
    """A ``compare`` for :func:`run_cases` when the answer is one array (``what`` names it in the
    message), with its relation to the right one when there is one."""
    _tolerances(rtol, atol)
    if not (isinstance(what, str) and what.strip()):
        raise ValueError(f"what = {what!r:.80} is invalid: must be a non-empty string naming the answer")

    def compare(expected, got):
        p = _compare_array(expected, got, rtol, atol, what)
        if p:
            rel = _relation(expected, got)
            return p + (f"\n({what}: {rel})" if rel else "")
        return None
    return compare
