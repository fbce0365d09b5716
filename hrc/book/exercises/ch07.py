"""Chapter 07's checker: the trust rollout inside eq. (23).

The cases, hints and diagnoses of this checker; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import numpy as np

from .core import Case, Result, compare_parts, run_cases

__all__ = ["check_trust_rollout"]


_ROLL_KEYS = ("S_R0", "S_H0", "S_H", "vh", "T0", "P_R0", "P_H0", "a", "b", "c", "g")


def check_trust_rollout(fn) -> Result:
    """Chapter 07: ``fn(v, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g, params)`` returns
    (S_R, P_R, P_H, T), each k = 0..N: the model of eq. (23) under the inputs v(0..N-1) (eq. (13),
    eqs. (21)-(22) with P_R held where g(k) = 0, eq. (20)). Reference: :func:`hrc.nmpc.problems.trust_rollout`."""
    from ...nmpc import problems as nmpc
    from ...params import DEFAULT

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
    return run_cases("The trust rollout of eq. (23) (chapter 07)", "hrc.nmpc.problems.trust_rollout", fn, cases,
                     compare_parts(("S_R", "P_R", "P_H", "T"), rtol=1e-9, atol=1e-12))
