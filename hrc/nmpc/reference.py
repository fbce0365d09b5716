"""The nonlinear reference solves the convexification of eq. (23) is checked against.

:class:`hrc.nmpc.problems.TrustMPC` solves a convexified eq. (23) by sequential convex programming.
Here the original nonlinear problem is solved by another method, scipy's SLSQP on the smoothed
model (:func:`nonlinear_trust_solve`), from random states of the loop (:func:`sample_trust_states`),
and the two are scored on the exact model (:func:`compare_with_nonlinear`).
"""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from hrc import _checks
from hrc.nmpc.model import _default_v_ref, gain_vector, trust_cost, trust_rollout
from hrc.params import DEFAULT, Params

__all__ = ["nonlinear_trust_solve", "sample_trust_states", "compare_with_nonlinear"]

_KEYS = ("S_R0", "S_H0", "S_H", "vh", "T0", "P_R0", "P_H0", "a", "b", "c", "g")

MAX_STATES = 100_000
"""Most states :func:`sample_trust_states` draws and :func:`compare_with_nonlinear` solves (a state is
a Python loop turn; a comparison solves two MPCs for each)."""


def _n_states(n, name: str) -> int:
    return _checks.count(n, name, 1, MAX_STATES, f"MAX_STATES = {MAX_STATES}")


def nonlinear_trust_solve(state: dict, params: Params = DEFAULT, v_ref: Callable | None = None,
                          delta: float = 1e-4, x0s=None) -> dict:
    """Reference solve of the original eq. (23) with scipy's SLSQP on the smoothed model.

    Decision (v(0..N-1), sigma): the same soft constraint T(k) >= T_min - sigma (k = 1..N),
    sigma >= 0 with the same exact penalty, so both solvers face the same problem.  |x| and
    max(x, 0) are smoothed with ``delta`` (see :func:`hrc.nmpc.model.trust_rollout`); v_ref is
    used exactly.  Multi-start from each of ``x0s`` (default: full speed and half speed); best is kept.
    ``state``: a dict with the keywords of :meth:`hrc.nmpc.problems.TrustMPC.solve` (S_R0, S_H0, S_H, vh, T0,
    P_R0, P_H0, a, b, c, g), e.g. one of :func:`sample_trust_states`.
    """
    from scipy.optimize import minimize

    if not isinstance(state, dict) or any(k not in state for k in _KEYS):
        missing = [k for k in _KEYS if k not in state] if isinstance(state, dict) else list(_KEYS)
        raise ValueError(f"state = {state!r:.80} is invalid: must be a dict with the keys {', '.join(_KEYS)} "
                         f"(missing: {', '.join(missing)})")
    params = _checks.params(params)
    delta = _checks.positive(delta, "delta")

    v_ref = v_ref or _default_v_ref()
    m = params.mpc
    N = len(state["S_H"])
    args = [state[k] for k in _KEYS]

    def roll(z):
        return trust_rollout(z[:N], *args, params=params, v_ref=v_ref, delta=delta)

    def fun(z):
        return trust_cost(z[:N], roll(z), params, slack=z[N])

    def con(z):
        return roll(z)["T"][1:] - (m.T_min - z[N])

    bounds = [(0.0, m.v_bar_R)] * N + [(0.0, None)]
    starts = x0s if x0s is not None else [np.full(N, m.v_bar_R), np.full(N, 0.5 * m.v_bar_R)]
    best, t0 = None, time.perf_counter()
    for x0 in starts:
        r0 = roll(np.concatenate([x0, [0.0]]))
        z0 = np.concatenate([x0, [max(0.0, float(np.max(m.T_min - r0["T"][1:])))]])
        res = minimize(fun, z0, method="SLSQP", bounds=bounds, constraints=[{"type": "ineq", "fun": con}],
                       options={"maxiter": 300, "ftol": 1e-10})
        z = np.clip(res.x, [b[0] for b in bounds], [b[1] if b[1] is not None else np.inf for b in bounds])
        if best is None or fun(z) < best[1]:
            best = (z, fun(z), res)
    z, _, res = best
    return {"v": z[:N], "slack": float(z[N]), "success": bool(res.success), "message": res.message,
            "time": time.perf_counter() - t0}


def sample_trust_states(n: int, rng: np.random.Generator, params: Params = DEFAULT) -> list[dict]:
    """``n`` random states of the trust MPC: progress gap, human pace, trust, performances,
    trust coefficients with a + b + c = 1, and gains with a pick/place pause in the horizon.
    ``n``: an integer in [1, MAX_STATES]."""
    n = _n_states(n, "n")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r:.80} is invalid: must be a numpy.random.Generator")
    params = _checks.params(params)
    N, c = params.mpc.N, params.control
    l_h = 0.5                                             # metres: a typical human reference line
    out = []
    for _ in range(n):
        S_R0 = rng.uniform(0.0, 2.5)
        S_H0 = max(0.0, S_R0 + rng.uniform(-0.3, 0.3))
        rate = rng.uniform(0.0, 0.04)                     # human progress per MPC step
        S_H = S_H0 + rate * np.arange(1, N + 1)
        vh = np.full(N, rate * 2 * params.task.h * l_h / c.Ts_mpc) * rng.uniform(0.8, 1.2, N)
        a = rng.uniform(0.5, 0.9)
        u = rng.uniform()
        length = rng.uniform(0.6, 1.0)
        g = gain_vector(length, rng.uniform(0.0, length), params, pause_left=rng.choice([0.0, 0.0, 0.5]), N=N)
        out.append(dict(S_R0=S_R0, S_H0=S_H0, S_H=S_H, vh=vh, T0=rng.uniform(0.3, 1.0),
                        P_R0=rng.uniform(0.4, 1.0), P_H0=rng.uniform(0.4, 1.0),
                        a=a, b=(1 - a) * u, c=(1 - a) * (1 - u), g=g))
    return out


def _score(row: dict, tag: str, v, t: float, st: dict, params: Params, v_ref: Callable) -> None:
    """Cost, largest violation of T >= T_min, time and first input of plan ``v`` on the exact model."""
    r = trust_rollout(v, *[st[k] for k in _KEYS], params=params, v_ref=v_ref)
    viol = float(max(0.0, np.max(params.mpc.T_min - r["T"][1:])))
    row[f"J_{tag}"] = trust_cost(v, r, params, slack=viol)
    row[f"viol_{tag}"] = viol
    row[f"time_{tag}"] = t
    row[f"v0_{tag}"] = float(v[0])


def compare_with_nonlinear(n_states: int = 100, seed: int = 0, params: Params = DEFAULT,
                           v_ref: Callable | None = None, delta: float = 1e-4):
    """Convexified SCP solve (:class:`hrc.nmpc.problems.TrustMPC`) against the SLSQP reference at
    ``n_states`` sampled states.  Both solutions are scored on the exact (unsmoothed) model of
    eq. (23): ``J_*`` the cost including the slack penalty, ``viol_*`` the largest violation of
    T(k) >= T_min, ``gap`` = J_cvx - J_nlp and ``rel_gap`` = gap / max(|J_nlp|, 1e-9).
    Returns a pandas DataFrame, one row per state.  ``n_states``: an integer in [1, MAX_STATES]."""
    import pandas as pd

    n_states, seed = _n_states(n_states, "n_states"), _checks.seed(seed)
    params = _checks.params(params)
    delta = _checks.positive(delta, "delta")

    from hrc.nmpc.problems import TrustMPC

    rng = np.random.default_rng(seed)
    mpc = TrustMPC(params, v_ref=v_ref)
    v_ref = mpc.v_ref
    rows = []
    for i, st in enumerate(sample_trust_states(n_states, rng, params)):
        mpc.reset()
        res = mpc.solve(**st)
        nl = nonlinear_trust_solve(st, params, v_ref, delta, x0s=[np.full(mpc.N, mpc.v_bar), res.plan])
        row = {"state": i, "T0": st["T0"], "gap_S0": st["S_R0"] - st["S_H0"]}
        _score(row, "cvx", res.plan, res.solve_time, st, params, v_ref)
        _score(row, "nlp", nl["v"], nl["time"], st, params, v_ref)
        row["fallback_cvx"] = res.fallback
        row["success_nlp"] = nl["success"]
        row["gap"] = row["J_cvx"] - row["J_nlp"]
        row["rel_gap"] = row["gap"] / max(abs(row["J_nlp"]), 1e-9)
        rows.append(row)
    return pd.DataFrame(rows)
