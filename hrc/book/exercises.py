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

Checkers, by chapter: 02 :func:`check_arc_length`; 03 :func:`check_damped_pinv`,
:func:`check_clik_tick`; 04 :func:`check_rollout`, :func:`check_qp`; 05 :func:`check_rls_update`;
06 :func:`check_trust_tick`; 07 :func:`check_trust_rollout`; 08 :func:`check_face`;
10 :func:`check_rm_anova`.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _checks

STATUSES = ("passed", "not done")
"""The statuses of a :class:`Result`."""

__all__ = [
    "Result", "WrongAnswer", "check_arc_length", "check_damped_pinv", "check_clik_tick",
    "check_rollout", "check_qp", "check_rls_update", "check_trust_tick", "check_trust_rollout",
    "check_face", "check_rm_anova",
]


# --------------------------------------------------------------------------- the engine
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


_HERE = str(Path(__file__).resolve())


def _where(exc: BaseException) -> str:
    """The line of the student's own code where ``exc`` was raised (no file names: they are paths
    of the machine)."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if f.filename != _HERE and "site-packages" not in f.filename
              and f"{Path(_HERE).parent}" not in f.filename]
    if not frames:
        return ""
    f = frames[-1]
    code = f" `{f.line.strip()}`" if f.line else ""
    return f" (in `{f.name}`, line {f.lineno}:{code})"


def _raised_in(exc: BaseException) -> str | None:
    """The name of the student's function that raised ``exc`` (the innermost frame of their code)."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if f.filename != _HERE and "site-packages" not in f.filename
              and f"{Path(_HERE).parent}" not in f.filename]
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


def _check(title: str, reference: str, fn, cases: Sequence[Case], compare: Callable[[Any, Any], str | None],
           diagnose: Callable[[Case, Any], str | None] | None = None) -> Result:
    """Run ``fn`` on ``cases``; see the module docstring for what is printed or raised."""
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


def _compare_parts(names: Sequence[str], rtol: float = 1e-6, atol: float = 1e-9):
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


def _compare_with_relation(rtol: float = 1e-6, atol: float = 1e-9, what: str = "the answer"):
    def compare(expected, got):
        p = _compare_array(expected, got, rtol, atol, what)
        if p:
            rel = _relation(expected, got)
            return p + (f"\n({what}: {rel})" if rel else "")
        return None
    return compare


# --------------------------------------------------------------------------- 02: arc length
def check_arc_length(fn) -> Result:
    """Chapter 02: ``fn(pois, s)`` returns the points (len(s), 3) at arc lengths ``s`` (an array)
    along the natural cubic spline through ``pois`` (drawn in the chord-length parameter u), with
    s clamped to [0, l]. Reference: :class:`hrc.paths.CubicPath`; agreement to 0.02 mm."""
    from .. import paths
    from ..params import DEFAULT

    rng = np.random.default_rng(2002)
    cases = []

    def add(name, pois, s, hint=""):
        pois = np.asarray(pois, dtype=float)
        cases.append(Case(name, (pois, np.asarray(s, dtype=float)), paths.CubicPath(pois).position(s), hint))

    add("a straight segment (by hand: l = 0.5 m)", [[0, 0, 0], [0.3, 0.4, 0]], [0.0, 0.1, 0.25, 0.5],
        "on a straight segment p(s) = d_1 + s (d_2 - d_1) / |d_2 - d_1|.")
    pois3 = [[0, 0, 0], [0.2, 0.2, 0], [0.4, 0, 0]]
    l3 = paths.CubicPath(pois3).length
    add("the chapter's three POIs", pois3, np.linspace(0.0, l3, 9),
        "s is the arc length, not the chord-length u: integrate |dp/du| to get s(u), then invert it. "
        "If only the ends agree, the reparametrisation is missing or too coarse.")
    add("s outside [0, l] is clamped", pois3, [-0.2, -1e-3, l3 + 1e-3, l3 + 0.5],
        "clamp s to [0, l] first: before the start you get d_1, after the end d_{n_p}.")
    eff = paths.efficient_pois(DEFAULT)
    add("the cell's efficient path", eff, np.linspace(0.0, paths.CubicPath(eff).length, 11))
    for k in range(2):
        steps, d = [], np.array([1.0, 0.0, 0.0])
        for _ in range(4):                                   # a wiggly 3-D path that never doubles back
            d = d + rng.normal(scale=0.5, size=3)
            d /= np.linalg.norm(d)
            steps.append(rng.uniform(0.08, 0.25) * d)
        pois = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        add(f"random 3-D path {k + 1}", pois, np.sort(rng.uniform(0.0, paths.CubicPath(pois).length, 12)))
    def diagnose(case, got):
        from scipy.interpolate import CubicSpline

        pois, s = case.args
        u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pois, axis=0), axis=1))]
        chord = CubicSpline(u, pois, bc_type="natural")(np.clip(s, 0.0, u[-1]))
        try:
            if np.allclose(np.asarray(got, dtype=float).reshape(chord.shape), chord, atol=1e-9):
                return "the chord-length spline evaluated at u = s, without the reparametrisation."
        except (TypeError, ValueError):
            pass
        return None

    return _check("Arc length (chapter 02)", "hrc.paths.CubicPath", fn, cases,
                  _compare_with_relation(rtol=0.0, atol=2e-5, what="the points"), diagnose)


# --------------------------------------------------------------------------- 03: DLS and CLIK
def check_damped_pinv(fn) -> Result:
    """Chapter 03: ``fn(J, lam)`` returns the damped least-squares inverse J* of eq. (9),
    n x m for an m x n J. Reference: :func:`hrc.kinematics.damped_pinv`."""
    from .. import baxter
    from .. import kinematics as kin

    rng = np.random.default_rng(2003)
    J0 = kin.jacobian(baxter.NEUTRAL)
    U, sv, Vt = np.linalg.svd(rng.normal(size=(6, 7)), full_matrices=False)
    J_sing = U @ np.diag(np.r_[sv[:5], 0.0]) @ Vt            # rank 5: one direction lost
    J_lam = U @ np.diag(np.r_[sv[:5], 0.05]) @ Vt            # smallest singular value = lambda
    cases = []
    for name, J, lam, hint in [
        ("Baxter's J at the neutral pose, lambda = 0.05", J0, 0.05,
         "eq. (9): J* = J^T (J J^T + lambda^2 I)^-1, with I the m x m identity (m = rows of J)."),
        ("a random 6 x 7 J, lambda = 0.05", rng.normal(size=(6, 7)), 0.05, ""),
        ("a singular J (rank 5)", J_sing, 0.05,
         "J J^T is singular here, but J J^T + lambda^2 I is not: solve with the damping included."),
        ("sigma_min = lambda (the largest gain, 1/(2 lambda))", J_lam, 0.05, ""),
        ("position rows only, 3 x 7", J0[:3], 0.05, "the identity is m x m with m = J.shape[0] (3 here)."),
        ("heavy damping, lambda = 1", rng.normal(size=(6, 7)), 1.0,
         "lambda enters squared: lambda^2 I, not lambda I."),
    ]:
        cases.append(Case(name, (J, lam), kin.damped_pinv(J, lam), hint))
    return _check("Damped pseudo-inverse, eq. (9) (chapter 03)", "hrc.kinematics.damped_pinv", fn, cases,
                  _compare_with_relation(rtol=1e-8, atol=1e-10, what="J*"))


def check_clik_tick(fn) -> Result:
    """Chapter 03: ``fn(q, path, s, v, R_d, params)`` returns the joint velocity (7,) of eq. (11)
    at joint angles ``q``, arc length ``s``, path velocity ``v`` and held orientation ``R_d``.
    Reference: :func:`hrc.kinematics.clik_qdot`."""
    import pinocchio as pin

    from .. import kinematics as kin
    from .. import paths
    from ..params import DEFAULT

    rng = np.random.default_rng(2011)
    path = paths.CubicPath(paths.efficient_pois(DEFAULT))
    c = DEFAULT.control
    q_on, _ = kin.solve_ik(path.position(0.1), kin.R_GRASP)
    cases = []

    def add(name, q, pth, s, v, R_d, params=DEFAULT, hint=""):
        cases.append(Case(name, (q, pth, s, v, R_d, params), kin.clik_qdot(q, pth, s, v, R_d, params), hint))

    q1 = q_on + 0.01 * rng.normal(size=7)
    add("near the path, v = 0.8", q1, path, 0.1, 0.8, kin.R_GRASP, hint=(
        "eq. (11): qdot = J* { v v_phys [rho1 t(s) + rho2 tau] + K [x(t) - f_t(q)] }, with "
        "x(t) - f_t(q) = [p(s) - p_a, log(R_d R_a^T)]."))
    add("v = 0: only the pose-error term", q1, path, 0.1, 0.0, kin.R_GRASP,
        hint="with v = 0 only K [x(t) - f_t(q)] is left; check its sign: reference minus actual.")
    q2 = q_on + 0.05 * rng.normal(size=7)
    add("a large pose error", q2, path, 0.1, 0.5, kin.R_GRASP,
        hint="the error is x(t) - f_t(q) (where the gripper should be minus where it is).")
    R_off = pin.exp3(np.array([0.0, 0.0, 0.2])) @ kin.R_GRASP
    add("orientation off by 0.2 rad", q1, path, 0.1, 0.5, R_off,
        hint="the angular error is the rotation vector log(R_d R_a^T) (pinocchio.log3), in base.")
    add("near the end (look-ahead clamped to l)", q1, path, path.length - 0.001, 1.0, kin.R_GRASP,
        hint="the look-ahead point is p(min(s + v v_phys Ts_clik, l)): clamp it at the end of the path.")
    p_a = kin.fk(q1)[:3, 3]
    d = np.array([0.6, 0.8, 0.0])
    ahead = 0.1 + 0.7 * c.v_phys * c.Ts_clik                 # p(s + look-ahead) is exactly p_a
    line = paths.CubicPath([p_a - ahead * d, p_a + 0.3 * d])
    add("gripper on the look-ahead point (tau undefined)", q1, line, 0.1, 0.7, kin.R_GRASP,
        hint="when |tau_p| is (almost) 0 its direction is undefined: use t(s) instead (below 1e-9 m).")
    p2 = dataclasses.replace(DEFAULT, control=dataclasses.replace(c, rho1=1.0, rho2=0.0, K=1.0))
    add("rho2 = 0, K = 1 (other parameters)", q2, path, 0.1, 0.6, kin.R_GRASP, p2,
        hint="read rho1, rho2, K, damping, v_phys and Ts_clik from params.control, not from DEFAULT.")
    return _check("One CLIK tick, eq. (11) (chapter 03)", "hrc.kinematics.clik_qdot", fn, cases,
                  _compare_with_relation(rtol=1e-7, atol=1e-10, what="qdot"), _diagnose_clik)


def _diagnose_clik(case, got) -> str | None:
    """Which known slip of eq. (11) a wrong CLIK tick matches (for :func:`check_clik_tick`)."""
    from .. import kinematics as kin

    q, pth, s, v, R_d, params = case.args
    cc = params.control
    ctl = lambda **kw: dataclasses.replace(params, control=dataclasses.replace(cc, **kw))  # noqa: E731
    ref = case.expected
    path_only = kin.clik_qdot(q, pth, s, v, R_d, ctl(K=1e-300))     # the feed-forward term alone
    g = np.asarray(got, dtype=float).reshape(7)
    variants = [("the pose error has the wrong sign: K [x(t) - f_t(q)] is reference minus actual.",
                 2 * path_only - ref),
                ("the pose-error term K [x(t) - f_t(q)] is missing.", path_only)]
    if cc.rho2 and v > 0:
        variants.append(("tau is not used (eq. (11) blends rho1 t(s) + rho2 tau).",
                         kin.clik_qdot(q, pth, s, v, R_d, ctl(rho1=1.0, rho2=0.0))))
    for text, alt in variants:
        if np.abs(alt - ref).max() > 1e-9 and np.allclose(g, alt, rtol=1e-7, atol=1e-10):
            return text
    return None


# --------------------------------------------------------------------------- 04: eq. (13), eq. (15)
def _mpc_params(N: int, **mpc):
    from ..params import DEFAULT

    return dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, N=N, **mpc))


def check_rollout(fn) -> Result:
    """Chapter 04: ``fn(S_R0, v, g)`` returns S_R(1..N) of eq. (13), S_R(k+1) = S_R(k) + g(k) v(k),
    for inputs v(0..N-1) and gains g(0..N-1). Reference: the S_R of :func:`hrc.nmpc.problems.trust_rollout`."""
    from ..nmpc import problems as nmpc
    from ..params import DEFAULT

    rng = np.random.default_rng(2004)

    def ref(S_R0, v, g):
        N = len(v)
        return nmpc.trust_rollout(v, S_R0, 0.0, np.zeros(N), np.zeros(N), 0.5, 1.0, 1.0, 0.8, 0.1, 0.1, g)["S_R"][1:]

    g08 = nmpc.progress_gain(0.8, DEFAULT)
    cases = []
    for name, S_R0, v, g, hint in [
        ("constant gain, full speed", 0.0, np.ones(5), np.full(5, g08),
         "each step adds g(k) v(k) to the previous S_R: a running (cumulative) sum."),
        ("random inputs", 0.3, rng.uniform(0, 1, 15), np.full(15, g08),
         "S_R(1) = S_R(0) + g(0) v(0): the first input moves the first predicted step."),
        ("a pick in the horizon (g = 0)", 0.2, rng.uniform(0, 1, 15),
         nmpc.gain_vector(0.8, 0.15, DEFAULT, next_length=1.0),
         "where g(k) = 0 the progress stands still, whatever v(k)."),
        ("one step, N = 1", 1.25, np.array([0.4]), np.array([g08]), ""),
        ("robot stopped, v = 0", 0.7, np.zeros(6), np.full(6, g08), "with v = 0, S_R stays at S_R(0)."),
    ]:
        cases.append(Case(name, (S_R0, v, g), ref(S_R0, v, g), hint))

    def diagnose(case, got):
        S_R0, v, g = case.args
        try:
            arr = np.asarray(got, dtype=float).ravel()
        except (TypeError, ValueError):
            return None
        if arr.size == len(v) and np.allclose(arr, S_R0 + g * v):
            return "each S_R(k) adds only its own step to S_R(0): accumulate the steps."
        if arr.size == len(v) + 1 and np.allclose(arr[1:], case.expected):
            return "S_R(0..N): leave out the starting value S_R(0)."
        return None

    return _check("The eq. (13) rollout (chapter 04)", "hrc.nmpc.problems", fn, cases,
                  _compare_with_relation(rtol=1e-10, atol=1e-12, what="S_R(1..N)"), diagnose)


def check_qp(fn) -> Result:
    """Chapter 04: ``fn(S_R0, S_H, g, params)`` returns (P, q) of eq. (15) written as the QP
    cost 1/2 v'Pv + q'v + const (0 <= v <= v_bar_R), with the gap weighed in units of
    ``params.mpc.S_scale``. Reference: :meth:`hrc.nmpc.problems.PHRIMPC.qp`."""
    from ..nmpc import problems as nmpc
    from ..params import DEFAULT

    rng = np.random.default_rng(2015)
    cases = []

    def add(name, S_R0, S_H, g, params, hint=""):
        P, q = nmpc.PHRIMPC(params).qp(S_R0, S_H, g)
        cases.append(Case(name, (S_R0, np.asarray(S_H, float), np.asarray(g, float), params), (P, q), hint))

    add("the chapter's N = 3 case", 0.0, [0.005, 0.010, 0.015], np.full(3, 0.01), _mpc_params(3),
        "with S_R(1..N) = S_R(0) + M v, M[k, j] = g(j) for j <= k: P = 2 (qS M^T M + R I), "
        "q = 2 (qS M^T (S_R(0) - S_H) - R v_bar 1), qS = Q / S_scale^2.")
    N = DEFAULT.mpc.N
    S_R0 = 0.55
    add("N = 15 with a place and the next path", S_R0, S_R0 + 0.01 + 0.004 * np.arange(1, N + 1),
        nmpc.gain_vector(0.8, 0.2, DEFAULT, pause=DEFAULT.task.t_place), _mpc_params(N),
        "M^T M, not M M^T: the cost sums over the steps k, the decisions are the columns j.")
    add("Q = 100 R", 0.1, 0.1 + rng.uniform(0, 0.05, 8).cumsum(), np.full(8, 0.012), _mpc_params(8, Q=100.0),
        "read Q, R, S_scale and v_bar_R from params.mpc.")
    add("the paper-literal S_scale = 1", 0.1, 0.12 + 0.01 * np.arange(1, 7), np.full(6, 0.012),
        _mpc_params(6, S_scale=1.0), "the gap weight is Q / S_scale^2.")
    add("human far ahead, random gains", 0.0, 0.05 + 0.01 * np.arange(10), rng.uniform(0, 0.02, 10), _mpc_params(10), "")
    return _check("The eq. (15) QP (chapter 04)", "hrc.nmpc.problems.PHRIMPC.qp", fn, cases,
                  _compare_parts(("P", "q"), rtol=1e-9, atol=1e-12))


# --------------------------------------------------------------------------- 05: eq. (18)
def _rls_reference(theta, F, Phi, v_next):
    """One update of eq. (18) as :class:`hrc.rls.HandRLS` makes it (filterpy's KalmanFilter.update)."""
    from .. import rls
    from ..params import RLSParams

    n = len(theta)
    est = rls.HandRLS(RLSParams(i=n - 2, j=1) if n >= 3 else RLSParams(i=1, j=0), 0.01)
    kf = est.kf
    kf.x = np.asarray(theta, dtype=float).reshape(n, 1).copy()
    kf.P = np.asarray(F, dtype=float).copy()
    kf.update(np.asarray(v_next, dtype=float).reshape(3, 1), H=np.asarray(Phi, dtype=float).T.copy())
    return kf.x[:, 0].copy(), kf.P.copy()


def check_rls_update(fn) -> Result:
    """Chapter 05: ``fn(theta, F, Phi, v_next)`` returns (theta_new, F_new), one update of
    eq. (18) from θ̂(k) (n,), F(k) (n, n), the regressor Φ(k) (n, 3) and the measured v_h(k+1) (3,).
    Reference: :class:`hrc.rls.HandRLS`'s update (filterpy's ``KalmanFilter.update``)."""
    from .. import rls

    rng = np.random.default_rng(2005)
    cases = []

    def add(name, theta, F, Phi, v, hint=""):
        cases.append(Case(name, (theta, F, Phi, v), _rls_reference(theta, F, Phi, v), hint))

    add("first update, F(0) = 1e3 I (the chapter's check)", np.zeros(4), 1e3 * np.eye(4),
        rng.normal(size=(4, 3)), rng.normal(size=3),
        {"theta": "K = F Phi (I + Phi^T F Phi)^-1 (a 3 x 3 inverse), theta_new = theta + K (v - Phi^T theta).",
         "F": "F_new = (I - K Phi^T) F, with the same K as for theta."})
    P_demo = np.array([[0.8 + 0.2 * 0.01 * k, 0.2, -0.1] for k in range(4)])
    Phi_h = rls.regressor(P_demo, i=2, j=1, Ts=0.01)
    add("a hand moving at 0.2 m/s (Phi from rls.regressor)", np.zeros(4), 1e3 * np.eye(4), Phi_h,
        np.array([0.2, 0.0, 0.0]), "the innovation is v_h(k+1) - Phi^T theta: measured minus predicted.")
    theta, F = np.zeros(4), 1e3 * np.eye(4)
    for _ in range(5):                                       # a few updates: a full, non-diagonal F
        theta, F = _rls_reference(theta, F, rng.normal(size=(4, 3)), rng.normal(size=3))
    add("after five updates (F full)", theta, F, rng.normal(size=(4, 3)), rng.normal(size=3),
        "use F(k) as given (not F(0)), and F Phi, not Phi F.")
    Phi_z = rng.normal(size=(4, 3))
    add("zero innovation: theta must not move", theta, F, Phi_z, Phi_z.T @ theta,
        "when v_h(k+1) equals the prediction Phi^T theta, theta stays; F still shrinks.")
    add("i = j = 1 (n = 3)", rng.normal(size=3), 10.0 * np.eye(3), rng.normal(size=(3, 3)), rng.normal(size=3),
        "work for any n: the identity in F's update is n x n, the one in the inverse 3 x 3.")
    return _check("One RLS update, eq. (18) (chapter 05)", "hrc.rls.HandRLS (filterpy)", fn, cases,
                  _compare_parts(("theta", "F"), rtol=1e-7, atol=1e-10))


# --------------------------------------------------------------------------- 06: eqs. (20)-(22)
def _trust_reference(T, P_R, P_H, S_R, S_H, v, v_h_along, hold_P_R, a, b, c, params):
    from ..trust import TrustState

    ts = TrustState(params, a, b, c, T0=T)
    ts.P_R, ts.P_H = P_R, P_H
    ts.update(S_R, S_H, v, v_h_along, hold_P_R)
    return ts.T, ts.P_R, ts.P_H


def check_trust_tick(fn) -> Result:
    """Chapter 06: ``fn(T, P_R, P_H, S_R, S_H, v, v_h_along, hold_P_R, a, b, c, params)`` returns
    (T_next, P_R_next, P_H_next): one tick of eq. (20) from the previous T, P_R, P_H, and of
    eqs. (22), (21) from the tick's S_R, S_H, robot velocity v and hand speed along the line
    (m/s); P_R is held when ``hold_P_R``. Reference: :meth:`hrc.trust.TrustState.update`."""
    from ..params import DEFAULT

    rng = np.random.default_rng(2006)
    P = DEFAULT
    cases = []

    def add(name, args, hint=""):
        args = tuple(args) + (P,)
        cases.append(Case(name, args, _trust_reference(*args), hint))

    add("the chapter's numbers (v_ref from the library)", (0.8, 0.8, 0.8, 0.6, 0.4, 0.5, 0.5, False, 0.8, 0.1, 0.1),
        {"T": "T_next = a T + b P_R + c P_H with the *previous* P_R, P_H (eq. (20)), not the new ones.",
         "P_R": "eq. (22): P_R_bar - w3 |S_R - S_H| - w4 |v / v_bar_R - v_ref(S_R)| (hrc.trust.v_ref).",
         "P_H": "eq. (21): P_H_bar - w1 max(S_R - S_H, 0) - w2 |v_h_along / v_H_bar - v_ref(S_H)|."})
    add("robot leads: the lag term of eq. (21) counts", (0.7, 0.9, 0.9, 0.8, 0.5, 0.6, 0.4, False, 0.8, 0.1, 0.1),
        "the human loses w1 (S_R - S_H) only while the robot leads: max(S_R - S_H, 0).")
    add("worker leads: no lag term for the human", (0.7, 0.9, 0.9, 0.5, 0.8, 0.6, 0.4, False, 0.8, 0.1, 0.1),
        "(S_R - S_H) H(S_R - S_H) is 0 when the worker leads; the robot still loses w3 |S_R - S_H|.")
    add("in step, S_R = S_H", (0.75, 0.8, 0.85, 1.3, 1.3, 0.7, 0.3, False, 0.8, 0.1, 0.1),
        "the speed terms use v_ref(S_R) for the robot and v_ref(S_H) for the human (hrc.trust.v_ref).")
    add("picking: P_R held", (0.75, 0.63, 0.85, 0.25, 0.4, 0.0, 0.5, True, 0.8, 0.1, 0.1),
        "with hold_P_R the robot performance keeps its previous value; P_H and T update as usual.")
    add("robot far ahead: P_H below 0 (not clipped)", (0.6, 0.5, 0.5, 3.0, 0.4, 1.0, 0.0, False, 0.8, 0.1, 0.1),
        "neither performance is clipped.")
    add("other coefficients (a, b, c) = (0.95, 0.05, 0)", (0.5, 0.7, 0.2, 1.1, 1.0, 0.9, 0.9, False, 0.95, 0.05, 0.0),
        "use the a, b, c passed in, not the defaults.")
    for k in range(2):
        S_R = rng.uniform(0, 3)
        add(f"random state {k + 1}", (rng.uniform(0.3, 1), rng.uniform(0.3, 1), rng.uniform(0.3, 1), S_R,
                                       S_R + rng.uniform(-0.3, 0.3), rng.uniform(0, 1), rng.uniform(0, 0.8), False,
                                       0.8, 0.12, 0.08))
    return _check("One trust tick, eqs. (20)-(22) (chapter 06)", "hrc.trust.TrustState", fn, cases,
                  _compare_parts(("T", "P_R", "P_H"), rtol=1e-9, atol=1e-12))


# --------------------------------------------------------------------------- 07: the rollout of eq. (23)
_ROLL_KEYS = ("S_R0", "S_H0", "S_H", "vh", "T0", "P_R0", "P_H0", "a", "b", "c", "g")


def check_trust_rollout(fn) -> Result:
    """Chapter 07: ``fn(v, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g, params)`` returns
    (S_R, P_R, P_H, T), each k = 0..N: the model of eq. (23) under the inputs v(0..N-1) (eq. (13),
    eqs. (21)-(22) with P_R held where g(k) = 0, eq. (20)). Reference: :func:`hrc.nmpc.problems.trust_rollout`."""
    from ..nmpc import problems as nmpc
    from ..params import DEFAULT

    rng = np.random.default_rng(2007)
    N = DEFAULT.mpc.N
    cases = []

    def add(name, v, st, hint=""):
        v = np.asarray(v, dtype=float)
        r = nmpc.trust_rollout(v, **st, params=DEFAULT)
        args = (v,) + tuple(st[k] for k in _ROLL_KEYS) + (DEFAULT,)
        cases.append(Case(name, args, (r["S_R"], r["P_R"], r["P_H"], r["T"]), hint))

    g08 = np.full(N, nmpc.progress_gain(0.8, DEFAULT))
    base = dict(S_R0=0.30, S_H0=0.32, S_H=0.32 + 0.01 * np.arange(1, N + 1), vh=np.full(N, 0.1),
                T0=0.8, P_R0=0.9, P_H0=0.9, a=0.8, b=0.1, c=0.1, g=g08)
    add("the chapter's state, full speed", np.ones(N), base,
        "P(k+1) uses S(k) and v(k); T(k) = a T(k-1) + b P_R(k-1) + c P_H(k-1); every array has N + 1 entries.")
    add("the chapter's state, a varying plan", rng.uniform(0, 1, N), base,
        "S_R(k) = S_R(0) + sum of g(j) v(j) for j < k (eq. (13)).")
    pick = dict(base, g=nmpc.gain_vector(0.8, 0.12, DEFAULT, next_length=0.8))
    add("a pick in the horizon (g = 0: P_R held)", rng.uniform(0, 1, N), pick,
        "where g(k) = 0 the robot picks or places: P_R(k+1) = P_R(k), as TrustState holds it.")
    add("b = c = 0: trust only decays", rng.uniform(0, 1, N), dict(base, b=0.0, c=0.0),
        "T(k) = a T(k-1) + b P_R(k-1) + c P_H(k-1): with b = c = 0 it is a^k T(0).")
    one = dict(base, S_H=base["S_H"][:1], vh=base["vh"][:1], g=g08[:1])
    add("one step, N = 1", [0.5], one, "")
    for k, st in enumerate(nmpc.sample_trust_states(2, rng, DEFAULT)):
        add(f"random state {k + 1}", rng.uniform(0, 1, N), st,
            "the human's speed term uses the forecast vh(k) / v_H_bar against v_ref(S_H(k)).")
    return _check("The trust rollout of eq. (23) (chapter 07)", "hrc.nmpc.problems.trust_rollout", fn, cases,
                  _compare_parts(("S_R", "P_R", "P_H", "T"), rtol=1e-9, atol=1e-12))


# --------------------------------------------------------------------------- 08: the face
def check_face(fn) -> Result:
    """Chapter 08: ``fn(I_S, I_E, L_S, L_E)`` returns "worried", "bored" or "happy" (Section IV-D;
    a lost hand, I_S = NaN, is worried). Reference: :func:`hrc.emotion.expression`."""
    from .. import emotion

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

    return _check("The face of Section IV-D (chapter 08)", "hrc.emotion.expression", fn, cases, compare)


# --------------------------------------------------------------------------- 10: RM-ANOVA
def check_rm_anova(fn) -> Result:
    """Chapter 10: ``fn(Y)`` returns (F, epsilon) for a participants x conditions array Y: the
    one-way repeated-measures F from sums of squares and the Greenhouse-Geisser epsilon.
    Reference: :func:`hrc.stats.rm_anova_numpy` and :func:`hrc.stats.gg_epsilon_numpy`."""
    from .. import stats

    rng = np.random.default_rng(2010)
    cases = []

    def add(name, Y, hint=""):
        Y = np.asarray(Y, dtype=float)
        cases.append(Case(name, (Y,), (stats.rm_anova_numpy(Y)["F"], stats.gg_epsilon_numpy(Y)), hint))

    def table(n, k, effect, subject_sd, noise_sd):
        return (np.asarray(effect, float)[None, :] + rng.normal(0, subject_sd, (n, 1))
                + rng.normal(0, noise_sd, (n, k)))

    eps_hint = ("epsilon = tr(S_c)^2 / ((k - 1) tr(S_c^2)), S_c = C S C the double-centred covariance of the "
                "columns (np.cov(Y, rowvar=False)), C = I - 1/k.")
    add("20 participants x 4 conditions", table(20, 4, [3.0, 3.4, 3.1, 3.9], 0.8, 0.5),
        {"F": "F = (SS_cond / (k - 1)) / (SS_error / ((n - 1)(k - 1))), "
              "SS_error = SS_total - SS_cond - SS_subject.", "epsilon": eps_hint})
    add("2 conditions (epsilon = 1)", table(12, 2, [1.0, 1.5], 0.5, 0.4),
        {"epsilon": "with k = 2 there is one contrast, so epsilon is exactly 1.", None: ""})
    Y_het = table(20, 4, [0.0, 0.2, 0.4, 0.6], 0.3, 0.2)
    Y_het[:, 3] += rng.normal(0, 1.5, 20)                    # one condition far noisier: sphericity fails
    add("unequal variances (epsilon < 1)", Y_het, {"epsilon": eps_hint, None: ""})
    add("5 participants x 4 conditions", table(5, 4, [2.0, 2.5, 2.2, 3.0], 1.0, 0.6),
        {"F": "the error degrees of freedom are (n - 1)(k - 1), not n (k - 1).", "epsilon": eps_hint})
    add("large subject effects", table(15, 3, [10.0, 10.5, 11.0], 5.0, 0.5),
        {"F": "the subject sum of squares k sum_i (mean_i - grand mean)^2 is removed from the error.",
         "epsilon": eps_hint})
    return _check("RM-ANOVA F and Greenhouse-Geisser epsilon (chapter 10)", "hrc.stats", fn, cases,
                  _compare_parts(("F", "epsilon"), rtol=1e-8, atol=1e-12))
