"""Chapter 06's checker: one tick of the trust model, eqs. (20)-(22).

The cases, hints and diagnoses of this checker; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import numpy as np

from .core import Case, Result, compare_parts, run_cases

__all__ = ["check_trust_tick"]


def _trust_reference(T, P_R, P_H, S_R, S_H, v, v_h_along, hold_P_R, a, b, c, params):
    from ...trust import TrustState

    ts = TrustState(params, a, b, c, T0=T)
    ts.P_R, ts.P_H = P_R, P_H
    ts.update(S_R, S_H, v, v_h_along, hold_P_R)
    return ts.T, ts.P_R, ts.P_H


def check_trust_tick(fn) -> Result:
    """Chapter 06: ``fn(T, P_R, P_H, S_R, S_H, v, v_h_along, hold_P_R, a, b, c, params)`` returns
    (T_next, P_R_next, P_H_next): one tick of eq. (20) from the previous T, P_R, P_H, and of
    eqs. (22), (21) from the tick's S_R, S_H, robot velocity v and hand speed along the line
    (m/s); P_R is held when ``hold_P_R``. Reference: :meth:`hrc.trust.TrustState.update`."""
    from ...params import DEFAULT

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
    return run_cases("One trust tick, eqs. (20)-(22) (chapter 06)", "hrc.trust.TrustState", fn, cases,
                     compare_parts(("T", "P_R", "P_H"), rtol=1e-9, atol=1e-12))
