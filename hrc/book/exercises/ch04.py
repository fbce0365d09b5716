"""Chapter 04's checkers: the progress rollout of eq. (13) and the QP of eq. (15).

The cases, hints and diagnoses of these checkers; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import dataclasses

import numpy as np

from .core import Case, Result, compare_parts, compare_with_relation, run_cases

__all__ = ["check_rollout", "check_qp"]


def _mpc_params(N: int, **mpc):
    from ...params import DEFAULT

    return dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, N=N, **mpc))


def check_rollout(fn) -> Result:
    """Chapter 04: ``fn(S_R0, v, g)`` returns S_R(1..N) of eq. (13), S_R(k+1) = S_R(k) + g(k) v(k),
    for inputs v(0..N-1) and gains g(0..N-1). Reference: the S_R of :func:`hrc.nmpc.problems.trust_rollout`."""
    from ...nmpc import problems as nmpc
    from ...params import DEFAULT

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

    return run_cases("The eq. (13) rollout (chapter 04)", "hrc.nmpc.problems", fn, cases,
                     compare_with_relation(rtol=1e-10, atol=1e-12, what="S_R(1..N)"), diagnose)


def check_qp(fn) -> Result:
    """Chapter 04: ``fn(S_R0, S_H, g, params)`` returns (P, q) of eq. (15) written as the QP
    cost 1/2 v'Pv + q'v + const (0 <= v <= v_bar_R), with the gap weighed in units of
    ``params.mpc.S_scale``. Reference: :meth:`hrc.nmpc.problems.PHRIMPC.qp`."""
    from ...nmpc import problems as nmpc
    from ...params import DEFAULT

    rng = np.random.default_rng(2015)
    cases = []

    def add(name, S_R0, S_H, g, params, hint=""):
        P, q = nmpc.PHRIMPC(params).qp(S_R0, S_H, g)
        cases.append(Case(name, (S_R0, np.asarray(S_H, float), np.asarray(g, float), params), (P, q), hint))

    add("the chapter's N = 3 case", 0.0, [0.005, 0.010, 0.015], np.full(3, 0.01), _mpc_params(3),
        "write S_R(1..N) = S_R(0) + M v with M[k, j] = g(j) for j <= k, put it into the cost of eq. (15) "
        "and collect the terms quadratic in v (1/2 v'Pv) and linear in v (q'v); the gap is weighed by "
        "qS = Q / S_scale^2.")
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
    def diagnose(case, got):
        S_R0, S_H, g, params = case.args
        P_got = np.asarray(got["P"] if isinstance(got, dict) else got[0], dtype=float)
        m, N = params.mpc, len(g)
        M = np.tril(np.ones((N, N))) * g[None, :]
        qS = m.Q / m.S_scale ** 2
        variants = [("M M^T in place of M^T M: the cost sums over the steps k (the rows of M), the decisions v(j) "
                     "are its columns.", 2 * (qS * M @ M.T + m.R * np.eye(N))),
                    ("the gap is weighed by Q, not by Q / S_scale^2: measure it in units of params.mpc.S_scale.",
                     2 * (m.Q * M.T @ M + m.R * np.eye(N)))]
        for text, alt in variants:
            if P_got.shape == alt.shape and np.abs(alt - case.expected[0]).max() > 1e-9 and np.allclose(P_got, alt, rtol=1e-9):
                return text
        return None

    return run_cases("The eq. (15) QP (chapter 04)", "hrc.nmpc.problems.PHRIMPC.qp", fn, cases,
                     compare_parts(("P", "q"), rtol=1e-9, atol=1e-12), diagnose)
