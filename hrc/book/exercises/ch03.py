"""Chapter 03's checkers: the damped pseudo-inverse of eq. (9) and one CLIK tick of eq. (11).

The cases, hints and diagnoses of these checkers; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import dataclasses

import numpy as np

from .core import Case, Result, compare_with_relation, run_cases

__all__ = ["check_damped_pinv", "check_clik_tick"]


def check_damped_pinv(fn) -> Result:
    """Chapter 03: ``fn(J, lam)`` returns the damped least-squares inverse J* of eq. (9),
    n x m for an m x n J. Reference: :func:`hrc.kinematics.damped_pinv`."""
    from ... import baxter
    from ... import kinematics as kin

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
    return run_cases("Damped pseudo-inverse, eq. (9) (chapter 03)", "hrc.kinematics.damped_pinv", fn, cases,
                     compare_with_relation(rtol=1e-8, atol=1e-10, what="J*"), _diagnose_dls)


def _diagnose_dls(case, got) -> str | None:
    """Which known slip of eq. (9) a wrong J* matches (for :func:`check_damped_pinv`)."""
    J, lam = case.args
    eye = np.eye(J.shape[0])
    variants = [("lambda is not squared: the damping term is lambda^2 I, not lambda I.",
                 J.T @ np.linalg.inv(J @ J.T + lam * eye)),
                ("the damping is left out: that is the plain pseudo-inverse J^+, unbounded near a singularity.",
                 np.linalg.pinv(J))]
    g = np.asarray(got, dtype=float)
    for text, alt in variants:
        if g.shape == alt.shape and np.abs(alt - case.expected).max() > 1e-9 and np.allclose(g, alt, rtol=1e-7, atol=1e-10):
            return text
    return None


def check_clik_tick(fn) -> Result:
    """Chapter 03: ``fn(q, path, s, v, R_d, params)`` returns the joint velocity (7,) of eq. (11)
    at joint angles ``q``, arc length ``s``, path velocity ``v`` and held orientation ``R_d``.
    Reference: :func:`hrc.kinematics.clik_qdot`."""
    import pinocchio as pin

    from ... import kinematics as kin
    from ... import paths
    from ...params import DEFAULT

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
    return run_cases("One CLIK tick, eq. (11) (chapter 03)", "hrc.kinematics.clik_qdot", fn, cases,
                     compare_with_relation(rtol=1e-7, atol=1e-10, what="qdot"), _diagnose_clik)


def _diagnose_clik(case, got) -> str | None:
    """Which known slip of eq. (11) a wrong CLIK tick matches (for :func:`check_clik_tick`)."""
    from ... import kinematics as kin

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
