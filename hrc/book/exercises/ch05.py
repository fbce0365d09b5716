"""Chapter 05's checker: one RLS update of eq. (18).

The cases, hints and diagnoses of this checker; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import numpy as np

from .core import Case, Result, compare_parts, run_cases

__all__ = ["check_rls_update"]


def _rls_reference(theta, F, Phi, v_next):
    """One update of eq. (18) as :class:`hrc.rls.HandRLS` makes it (filterpy's KalmanFilter.update)."""
    from ... import rls
    from ...params import RLSParams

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
    from ... import rls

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
    return run_cases("One RLS update, eq. (18) (chapter 05)", "hrc.rls.HandRLS (filterpy)", fn, cases,
                     compare_parts(("theta", "F"), rtol=1e-7, atol=1e-10))
