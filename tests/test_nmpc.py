"""Tests of hrc.nmpc.problems: the pHRI MPC of eq. (15) and the trust-constrained MPC of eq. (23).

Solutions are checked against independent solves: scipy's bounded least squares (BVLS) of the
same QP, a brute-force grid for N = 2, a hand-derived unconstrained minimiser, and SLSQP on
the nonlinear model.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from hrc import paths
from hrc.nmpc import problems as nmpc
from hrc.nmpc.model import equal_effect_scale
from hrc.params import DEFAULT, Params


def _params(**mpc) -> Params:
    return dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, **mpc))


# the hand-worked numbers below use v_phys = 0.3 m/s, whatever the shipped default is
P03 = dataclasses.replace(DEFAULT, control=dataclasses.replace(DEFAULT.control, v_phys=0.3))


def _vref(S):
    """A smooth stand-in v_ref for tests that must not depend on the shipped fit."""
    return 0.6 + 0.3 * np.sin(2 * np.pi * np.asarray(S, dtype=float)) ** 2


def _bvls(S0, S_H, g, params):
    """Eq. (15) as bounded least squares: ||sqrt(qS)(S0 + M v - S_H)||^2 + R ||v - v_bar||^2."""
    m = params.mpc
    N = len(g)
    qS = m.Q / m.S_scale ** 2
    M = np.tril(np.broadcast_to(np.asarray(g, float), (N, N)))
    A = np.vstack([np.sqrt(qS) * M, np.sqrt(m.R) * np.eye(N)])
    b = np.concatenate([np.sqrt(qS) * (np.asarray(S_H) - S0), np.sqrt(m.R) * np.full(N, m.v_bar_R)])
    return lsq_linear(A, b, bounds=(0.0, m.v_bar_R), method="bvls", tol=1e-14).x


def _random_case(rng, params=DEFAULT):
    N = params.mpc.N
    S0 = rng.uniform(0, 2)
    S_H = S0 + rng.uniform(-0.2, 0.2) + rng.uniform(0, 0.03) * np.arange(1, N + 1)
    g = nmpc.gain_vector(0.8, rng.uniform(0, 0.8), params, pause_left=rng.choice([0.0, 0.3]))
    return S0, S_H, g


# --------------------------------------------------------------------------- eq. (13) gains

def test_gain_matches_eq13_by_hand():
    # Ts = 0.1 s, v_phys = 0.3 m/s, r = 2, l = 0.8 m: g = 0.03 / 3.2 = 0.009375
    assert nmpc.progress_gain(0.8, P03) == pytest.approx(0.1 * 0.3 / (2 * 2 * 0.8))
    assert nmpc.progress_gain(0.8) == pytest.approx(0.1 * DEFAULT.control.v_phys / 3.2)


def test_gain_vector_pause_layout():
    # 0.2 s of pause left -> 2 zero steps; 0.1 m to go at 0.03 m/step -> 4 moving steps;
    # then a 0.8 s pick -> 8 zero steps; then the next path (1.0 m)
    g = nmpc.gain_vector(0.8, 0.1, P03, pause_left=0.2, next_length=1.0, N=16)
    g_now, g_next = 0.03 / 3.2, 0.03 / 4.0
    expect = np.r_[0, 0, [g_now] * 4, [0] * 8, [g_next] * 2]
    np.testing.assert_allclose(g, expect)


# --------------------------------------------------------------------------- eq. (15)

def test_worked_case_N3_by_hand():
    """N = 3, unconstrained optimum computed from the normal equations by hand-built matrices."""
    p = _params(N=3, Q=1.0, R=1.0, S_scale=0.05)
    g = np.array([0.01, 0.01, 0.01])
    S0, S_H = 0.0, np.array([0.005, 0.010, 0.015])      # human at half the robot's full pace
    # cost = 400 sum (S0 + M v - S_H)^2 + sum (v - 1)^2, M = 0.01 * lower-triangular ones
    M = 0.01 * np.array([[1, 0, 0], [1, 1, 0], [1, 1, 1]])
    H = 400 * M.T @ M + np.eye(3)
    rhs = 400 * M.T @ (S_H - S0) + np.ones(3)
    v_hand = np.linalg.solve(H, rhs)
    assert np.all((v_hand > 0) & (v_hand < 1))              # interior: bounds inactive
    res = nmpc.PHRIMPC(p).solve(S0, S_H, g)
    assert res.status == "optimal" and not res.fallback
    np.testing.assert_allclose(res.plan, v_hand, atol=1e-8)
    assert res.v == pytest.approx(v_hand[0], abs=1e-8)


def test_brute_force_N2():
    p = _params(N=2)
    S0, S_H, g = 0.3, np.array([0.29, 0.30]), np.array([0.02, 0.02])
    grid = np.linspace(0, 1, 1001)
    V1, V2 = np.meshgrid(grid, grid, indexing="ij")
    qS = p.mpc.Q / p.mpc.S_scale ** 2
    J = qS * ((S0 + 0.02 * V1 - 0.29) ** 2 + (S0 + 0.02 * (V1 + V2) - 0.30) ** 2) + (V1 - 1) ** 2 + (V2 - 1) ** 2
    i, j = np.unravel_index(np.argmin(J), J.shape)
    res = nmpc.PHRIMPC(p).solve(S0, S_H, g)
    np.testing.assert_allclose(res.plan, [grid[i], grid[j]], atol=1.5e-3)


@pytest.mark.parametrize("backend", ["cvxpy", "direct"])
def test_first_input_matches_bvls(backend):
    rng = np.random.default_rng(3)
    mpc = nmpc.PHRIMPC(DEFAULT, backend=backend)
    for _ in range(25):
        S0, S_H, g = _random_case(rng)
        res = mpc.solve(S0, S_H, g)
        assert res.status == "optimal" and not res.fallback
        np.testing.assert_allclose(res.plan, _bvls(S0, S_H, g, DEFAULT), atol=1e-5)


def test_direct_equals_cvxpy():
    rng = np.random.default_rng(4)
    a, b = nmpc.PHRIMPC(DEFAULT, backend="cvxpy"), nmpc.PHRIMPC(DEFAULT, backend="direct")
    for _ in range(25):
        case = _random_case(rng)
        np.testing.assert_allclose(a.solve(*case).plan, b.solve(*case).plan, atol=1e-5)


def test_dcp_dpp_and_compiled_once():
    mpc = nmpc.PHRIMPC(DEFAULT, backend="cvxpy")      # the constructor asserts DCP and DPP
    rng = np.random.default_rng(0)
    mpc.solve(*_random_case(rng))
    prog = mpc.problem._cache.param_prog
    assert prog is not None
    mpc.solve(*_random_case(rng))
    assert mpc.problem._cache.param_prog is prog            # reused: no recompilation


def test_human_far_ahead_full_speed_and_robot_ahead_slows():
    mpc = nmpc.PHRIMPC(DEFAULT)
    N = DEFAULT.mpc.N
    g = np.full(N, nmpc.progress_gain(0.8))
    ahead = mpc.solve(0.0, 0.5 + 0.01 * np.arange(1, N + 1), g)
    np.testing.assert_allclose(ahead.plan, 1.0, atol=1e-9)
    behind = mpc.solve(0.5, np.full(N, 0.45), g)             # robot leads, human waits
    assert behind.v < 0.5 * DEFAULT.mpc.v_bar_R


def test_Q_vs_R_behaviour():
    """Q >> R: robot stops when it leads; Q << R: robot ignores the human (Section IV-A)."""
    N = DEFAULT.mpc.N
    g = np.full(N, nmpc.progress_gain(0.8, P03))
    S_H = np.full(N, 0.52)                                   # human pauses just ahead of the robot
    S_scale = equal_effect_scale(P03, 0.8)                  # the equal-effect unit for this gain
    v = {}
    for name, (Q, R) in {"Q>>R": (100.0, 1.0), "Q=R": (1.0, 1.0), "Q<<R": (0.01, 1.0)}.items():
        v[name] = nmpc.PHRIMPC(_params(Q=Q, R=R, S_scale=S_scale)).solve(0.5, S_H, g).plan
    assert v["Q<<R"].min() > 0.95                           # close to v_bar: ignores the human
    assert v["Q>>R"][0] > 0.9                               # full speed to the human's progress ...
    assert np.max(v["Q>>R"][4:10]) < 0.05                   # ... then a stop: stop-and-go
    assert 0.2 < v["Q=R"].min() and v["Q=R"].max() < 0.95   # equal weights: a smooth slow-down
    # the plan of the stiff controller reaches S_H and stays there
    S_end = 0.5 + np.cumsum(g * v["Q>>R"])[-1]
    assert S_end == pytest.approx(0.52, abs=1e-2)


def test_equal_effect_scale_by_hand():
    """The rule of params.mpc.S_scale: g sqrt((N+1)(2N+1)/6), worked by hand."""
    # v_phys = 0.3 m/s, l = 0.8 m: g = 0.1 * 0.3 / (2 * 2 * 0.8) = 0.009375; N = 15:
    # sum k^2 = 15 * 16 * 31 / 6 = 1240, sqrt(1240 / 15) = 9.092121; S = 0.085239
    assert equal_effect_scale(P03, 0.8) == pytest.approx(0.009375 * 9.092121, rel=1e-6)
    assert equal_effect_scale(P03, 0.8) == pytest.approx(0.0852386, abs=1e-7)
    # the default: the efficient path, v_phys = 0.4 m/s, N = 15; params holds it to 4 digits
    length = paths.library(DEFAULT)["fwd_efficient"].length
    rule = 0.1 * DEFAULT.control.v_phys / (4 * length) * math.sqrt(1240 / 15)
    assert equal_effect_scale(DEFAULT) == pytest.approx(rule, rel=1e-12)
    assert DEFAULT.mpc.S_scale == pytest.approx(rule, abs=5e-5)
    assert DEFAULT.mpc.Q == DEFAULT.mpc.R                    # the paper's equal weights


def test_equal_effect_costs_of_a_hand_state():
    """At the rule's S_scale and Q = R, following the human and ignoring them cost the same.

    Synchronised (S_R(0) = S_H(0) = 1), on a 0.8 m path at v_phys = 0.3 (g = 0.009375), N = 15,
    the human moving at the pace v_H = 0.4 (S_H(k) = 1 + 0.4 g k). Following (v = 0.4): no gap,
    speed term 15 * 0.6^2 = 5.4. Full speed: no speed term, gap 0.6 g k, gap term
    (Q / S^2) 0.36 g^2 sum k^2 = 0.36 * 15 = 5.4 (S^2 = g^2 sum k^2 / 15). With an unscaled gap
    (S = 1) full speed would cost 0.36 * 0.009375^2 * 1240 = 0.0392 only."""
    N, g0 = 15, 0.009375
    S = equal_effect_scale(P03, 0.8)
    mpc = nmpc.PHRIMPC(_params(Q=1.0, R=1.0, S_scale=S))
    g = np.full(N, g0)
    S_H = 1.0 + 0.4 * g0 * np.arange(1, N + 1)
    P, q = mpc.qp(1.0, S_H, g)
    const = (1.0 / S ** 2) * np.sum((1.0 - S_H) ** 2) + N * 1.0      # qS |S_R(0) - S_H|^2 + R N v_bar^2

    def cost(v):
        return 0.5 * v @ P @ v + q @ v + const

    assert cost(np.full(N, 0.4)) == pytest.approx(5.4, rel=1e-9)
    assert cost(np.full(N, 1.0)) == pytest.approx(5.4, rel=1e-9)
    literal = nmpc.PHRIMPC(_params(Q=1.0, R=1.0, S_scale=1.0))
    P1, q1 = literal.qp(1.0, S_H, g)
    c1 = np.sum((1.0 - S_H) ** 2) + N
    assert 0.5 * np.ones(N) @ P1 @ np.ones(N) + q1 @ np.ones(N) + c1 == pytest.approx(0.36 * g0 ** 2 * 1240, rel=1e-9)
    # and the constant plan the controller would pick if it had to hold one speed is the midpoint
    # of the two: d/dv [15 (v - 1)^2 + 15 (v - 0.4)^2] = 0 at v = 0.7
    vs = np.linspace(0.0, 1.0, 1001)
    assert vs[np.argmin([cost(np.full(N, x)) for x in vs])] == pytest.approx(0.7, abs=1e-3)


def test_fallback_on_forced_failure():
    rng = np.random.default_rng(1)
    mpc = nmpc.PHRIMPC(DEFAULT)
    mpc.fail_next = True
    first = mpc.solve(*_random_case(rng))                   # no previous plan: stop
    assert first.fallback and first.v == 0.0 and np.all(first.plan == 0.0) and "forced" in first.status
    good = mpc.solve(*_random_case(rng))
    assert not good.fallback
    mpc.fail_next = RuntimeError("solver crashed")
    fb = mpc.solve(*_random_case(rng))
    assert fb.fallback and "solver crashed" in fb.status
    np.testing.assert_allclose(fb.plan, np.r_[good.plan[1:], good.plan[-1]])
    assert np.isfinite(fb.v) and fb.v == pytest.approx(good.plan[1])
    assert mpc.n_fallbacks == 2


def test_fallback_on_non_optimal_status(monkeypatch):
    mpc = nmpc.PHRIMPC(DEFAULT, backend="cvxpy")

    def fake_solve(**kw):
        mpc.v.value = np.full(mpc.N, np.nan)
        return np.nan

    monkeypatch.setattr(mpc.problem, "solve", fake_solve)
    res = mpc.solve(*_random_case(np.random.default_rng(2)))
    assert res.fallback and np.isfinite(res.v) and np.all(np.isfinite(res.plan))


@pytest.mark.parametrize("bad", [
    dict(S_H=np.zeros(3)), dict(S_H=np.r_[np.nan, np.zeros(DEFAULT.mpc.N - 1)]),
    dict(g=-np.ones(DEFAULT.mpc.N)), dict(S_R0=float("nan")), dict(g=np.zeros(DEFAULT.mpc.N + 1)),
])
def test_bad_inputs_raise(bad):
    args = dict(S_R0=0.0, S_H=np.zeros(DEFAULT.mpc.N), g=np.zeros(DEFAULT.mpc.N))
    args.update(bad)
    with pytest.raises(ValueError):
        nmpc.PHRIMPC(DEFAULT).solve(**args)


def test_bad_params_and_backend_raise():
    with pytest.raises(ValueError):
        _params(N=0)
    with pytest.raises(ValueError):
        _params(Q=-1.0)
    with pytest.raises(ValueError):
        nmpc.PHRIMPC(DEFAULT, backend="fast")


# --------------------------------------------------------------------------- eq. (23)

def _trust_state(**kw):
    N = DEFAULT.mpc.N
    st = dict(S_R0=0.30, S_H0=0.32, S_H=0.32 + 0.01 * np.arange(1, N + 1), vh=np.full(N, 0.1),
              T0=0.8, P_R0=0.9, P_H0=0.9, a=0.8, b=0.1, c=0.1, g=np.full(N, nmpc.progress_gain(0.8)))
    st.update(kw)
    return st


def test_trust_constraint_holds_without_slack():
    mpc = nmpc.TrustMPC(DEFAULT, v_ref=_vref)
    res = mpc.solve(**_trust_state())
    assert res.status == "optimal" and not res.fallback and res.slack == 0.0
    T = res.predicted["T"]
    assert np.all(T[1:] >= DEFAULT.mpc.T_min - 1e-7)
    # the reported trajectory is eq. (20) run by hand with the trust engineer's functions
    from hrc import trust
    st = _trust_state()
    S_R = res.predicted["S_R"]
    Tk, PR, PH = st["T0"], st["P_R0"], st["P_H0"]
    S_Hf = np.r_[st["S_H0"], st["S_H"]]
    for k in range(mpc.N):
        Tk, PR, PH = (trust.trust_step(Tk, PR, PH, st["a"], st["b"], st["c"]),
                      trust.robot_performance(S_R[k], S_Hf[k], res.plan[k], _vref(S_R[k])),
                      trust.human_performance(S_R[k], S_Hf[k], st["vh"][k], _vref(S_Hf[k])))
        assert T[k + 1] == pytest.approx(Tk, abs=1e-12)


def test_slack_positive_when_trust_far_below():
    mpc = nmpc.TrustMPC(DEFAULT, v_ref=_vref)
    res = mpc.solve(**_trust_state(T0=0.2, P_R0=0.3, P_H0=0.3))
    assert res.status == "optimal" and not res.fallback
    # T(1) = 0.8 * 0.2 + 0.1 * 0.3 + 0.1 * 0.3 = 0.22 is fixed by the past: sigma >= 0.55 - 0.22
    assert res.slack == pytest.approx(DEFAULT.mpc.T_min - 0.22, abs=1e-6)
    assert np.isfinite(res.v)


def test_trust_fallback_and_bad_inputs():
    mpc = nmpc.TrustMPC(DEFAULT, v_ref=_vref)
    mpc.fail_next = True
    res = mpc.solve(**_trust_state())
    assert res.fallback and res.v == 0.0
    with pytest.raises(ValueError):
        mpc.solve(**_trust_state(a=-0.1))
    with pytest.raises(ValueError):
        mpc.solve(**_trust_state(S_H=np.zeros(4)))
    with pytest.raises(ValueError):
        mpc.solve(**_trust_state(vh=np.full(DEFAULT.mpc.N, np.nan)))


def test_convexified_within_gap_of_nonlinear():
    p = _params(N=10)
    df = nmpc.compare_with_nonlinear(n_states=25, seed=5, params=p, v_ref=_vref)
    assert len(df) == 25 and not df["fallback_cvx"].any()
    # the SLSQP reference may not beat the convex solution by more than the reported gap,
    # which is small: the only approximation is the tangent of v_ref along the plan
    assert df["rel_gap"].max() < 1e-3
    assert df["viol_cvx"].max() <= df["viol_nlp"].max() + 1e-6


def test_trust_mpc_with_shipped_v_ref():
    mpc = nmpc.TrustMPC(DEFAULT)
    res = mpc.solve(**_trust_state())
    assert res.status == "optimal" and res.slack == 0.0 and 0.0 <= res.v <= 1.0


# --------------------------------------------------------------------------- direct backends

def test_backend_default_read_from_params():
    for be in ("cvxpy", "direct"):
        p = _params(backend=be)
        assert nmpc.PHRIMPC(p).backend == be and nmpc.TrustMPC(p, v_ref=_vref).backend == be
    assert nmpc.TrustMPC(_params(backend="direct"), v_ref=_vref, backend="cvxpy").backend == "cvxpy"
    with pytest.raises(ValueError, match="backend"):
        _params(backend="fast")
    with pytest.raises(ValueError, match="backend"):
        nmpc.TrustMPC(DEFAULT, v_ref=_vref, backend="fast")


def _compare_trust(p, states, v_ref=None, reset=True):
    kw = {} if v_ref is None else {"v_ref": v_ref}
    a, b = nmpc.TrustMPC(p, backend="cvxpy", **kw), nmpc.TrustMPC(p, backend="direct", **kw)
    worst, n_slack = 0.0, 0
    for st in states:
        if reset:
            a.reset(), b.reset()
        ra, rb = a.solve(**st), b.solve(**st)
        # at the 1e-13 tolerance Clarabel may stop at "almost solved" when P_R is held (a flat
        # optimal face): either status is a solution, and the plans must agree all the same
        assert ra.status in ("optimal", "optimal_inaccurate") and rb.status in ("optimal", "optimal_inaccurate")
        assert not ra.fallback and not rb.fallback
        np.testing.assert_allclose(rb.plan, ra.plan, atol=1e-5, rtol=0)
        assert rb.slack == pytest.approx(ra.slack, abs=1e-5)
        for k in ("S_R", "P_R", "P_H", "T"):
            np.testing.assert_allclose(rb.predicted[k], ra.predicted[k], atol=1e-5, rtol=0)
        worst = max(worst, float(np.max(np.abs(rb.plan - ra.plan))))
        n_slack += ra.slack > 0
    return worst, n_slack


def test_trust_direct_equals_cvxpy_on_sampled_states():
    """The hand-built conic problem (Clarabel's own API) against the cvxpy DPP problem, on 60
    states with the shipped v_ref: same plan, status, slack and predicted trust."""
    states = nmpc.sample_trust_states(60, np.random.default_rng(11))
    worst, n_slack = _compare_trust(DEFAULT, states)
    assert n_slack >= 5                                     # the soft constraint is exercised too


def test_trust_direct_equals_cvxpy_in_sequence_and_other_horizons():
    """Without reset (the SCP starts from the previous plan, as in the loop) and at N = 1, 2, 10
    with one and three SCP passes and a stand-in v_ref."""
    states = nmpc.sample_trust_states(15, np.random.default_rng(12))
    _compare_trust(DEFAULT, states, v_ref=_vref, reset=False)
    for N, it in ((1, 2), (2, 1), (10, 3)):
        p = _params(N=N, scp_iters=it)
        _compare_trust(p, nmpc.sample_trust_states(6, np.random.default_rng(N), p), v_ref=_vref)


def test_trust_direct_slack_by_hand_and_fallbacks(monkeypatch):
    mpc = nmpc.TrustMPC(DEFAULT, v_ref=_vref, backend="direct")
    res = mpc.solve(**_trust_state(T0=0.2, P_R0=0.3, P_H0=0.3))
    assert res.slack == pytest.approx(DEFAULT.mpc.T_min - 0.22, abs=1e-6)   # as for cvxpy above
    good = mpc.solve(**_trust_state())
    mpc.fail_next = True
    fb = mpc.solve(**_trust_state())
    assert fb.fallback and "forced" in fb.status
    np.testing.assert_allclose(fb.plan, np.r_[good.plan[1:], good.plan[-1]])
    monkeypatch.setattr(mpc._conic, "solve", lambda: ("solver_error", None))
    bad = mpc.solve(**_trust_state())
    assert bad.fallback and bad.status.startswith("solver_error") and np.all(np.isfinite(bad.plan))
    assert mpc.n_fallbacks == 2


def test_trust_direct_matrices_state_independent_pattern():
    """The sparsity pattern handed to Clarabel does not depend on the tick (data updates only),
    even when gains and slopes are zero; its solution obeys eq. (13) exactly and its hypograph
    trust T never exceeds eq. (20) run forward on the plan."""
    mpc = nmpc.TrustMPC(DEFAULT, v_ref=_vref, backend="direct")
    cz = mpc._conic
    nnz = cz._A.nnz
    assert not mpc.solve(**_trust_state(g=np.zeros(DEFAULT.mpc.N))).fallback
    st = _trust_state()
    res = mpc.solve(**st)
    assert cz._A.nnz == nnz and not res.fallback
    status, x = cz.solve()                                  # the last SCP pass again
    o, N = cz.off, DEFAULT.mpc.N
    v, S, T = x[o["v"]:o["v"] + N], x[o["S"]:o["S"] + N + 1], x[o["T"]:o["T"] + N]
    np.testing.assert_allclose(S, st["S_R0"] + np.r_[0.0, np.cumsum(st["g"] * v)], atol=1e-9)
    assert T[0] == pytest.approx(0.8 * 0.8 + 0.1 * 0.9 + 0.1 * 0.9, abs=1e-9)
    assert np.all(T <= res.predicted["T"][1:] + 1e-7)



@pytest.mark.parametrize("N", [1, 2, 15])
def test_trust_direct_partial_updates_bit_identical_to_full(N):
    """Clarabel's partial data updates (only the entries a tick or an SCP pass rewrites) give
    the very same bits as updating all of A and b before every solve (issue 20), in sequence
    (the SCP starting from the previous plan) and with the 1-entry updates of N = 1."""
    p = _params(N=N)
    states = nmpc.sample_trust_states(12, np.random.default_rng(20 + N), p)
    out = []
    for full in (False, True):
        mpc = nmpc.TrustMPC(p, v_ref=_vref, backend="direct")
        cz, solve = mpc._conic, mpc._conic.solve
        if full:
            def every_full(cz=cz, solve=solve):
                cz._full_update = True                      # update all of A and b again
                return solve()

            cz.solve = every_full
        res = [mpc.solve(**st) for st in states]
        assert not any(r.fallback for r in res)
        out.append(np.array([np.r_[r.plan, r.slack, r.predicted["T"]] for r in res]))
    assert np.array_equal(out[0], out[1])


# --------------------------------------------------------------------------- structure (issue 18)

def test_mpc_modules_stay_small_and_nmpc_keeps_every_public_name():
    """The split of nmpc.py holds: each MPC module under 450 lines, each function under 60, and
    the names users import from ``hrc.nmpc.problems`` are the very objects of their new modules."""
    import ast
    import inspect

    from hrc.book import bench
    from hrc.nmpc import direct as mpc_direct
    from hrc.nmpc import fallback as mpc_fallback
    from hrc.nmpc import model as mpc_model
    from hrc.nmpc import peers
    from hrc.nmpc import reference as mpc_reference

    for mod in (nmpc, mpc_model, mpc_fallback, mpc_direct, mpc_reference, peers, bench):
        src = inspect.getsource(mod)
        assert len(src.splitlines()) <= 450, mod.__name__
        long = [(f.name, f.end_lineno - f.lineno + 1) for f in ast.walk(ast.parse(src))
                if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 60]
        assert not long, (mod.__name__, long)
    assert nmpc.gain_vector is mpc_model.gain_vector and nmpc.trust_rollout is mpc_model.trust_rollout
    assert nmpc.MPCResult is mpc_fallback.MPCResult
    assert nmpc.compare_with_nonlinear is mpc_reference.compare_with_nonlinear
    assert set(nmpc.__all__) <= set(dir(nmpc))


@pytest.mark.parametrize("backend", ["cvxpy", "direct"])
def test_trust_out_of_its_range_falls_back_and_never_raises(backend):
    """Eq. (21) lets P_H go below 0, so the simulator's T can leave [0, 1]: the trust MPC then
    reports a fallback (logged, the previous plan shifted), as for any solver fault, not a crash
    in the middle of a trial."""
    from hrc.nmpc import reference as mpc_reference

    m = nmpc.TrustMPC(DEFAULT, backend=backend)
    state = dict(mpc_reference.sample_trust_states(1, np.random.default_rng(0))[0])
    first = m.solve(**state)
    assert not first.fallback
    state["T0"] = -0.05
    res = m.solve(**state)
    assert res.fallback and "T0" in res.status
    assert res.v == pytest.approx(first.plan[1], abs=1e-12)      # the previous plan, shifted by one tick


def _synthetic_log(ticks, every=10):
    """A trial log at 100 Hz from MPC ticks (phase, v, protective stop), each held for ``every`` rows."""
    import pandas as pd

    rows = [{"robot_phase": ph, "v": v, "stop": st, "S_R": 1.0, "S_H": 0.9}
            for ph, v, st in ticks for _ in range(every)]
    return pd.DataFrame(rows)


def test_smoothness_counts_the_stops_of_a_synthetic_log():
    from hrc.figures.mpc import smoothness

    M, P_, D = "move", "pick", "done"
    ticks = [(M, 0.0, False),                     # at rest from the start: not a stop
             (M, 1.0, False), (M, 1.0, False),
             (M, 0.02, False),                    # stop 1
             (M, 0.1, False), (M, 0.03, False),   # never back to 0.2: the same stop
             (M, 0.5, False), (M, 0.04, False),   # stop 2
             (M, 0.3, False),
             (P_, 0.0, False), (P_, 0.0, False),  # a pick: left out
             (M, 0.01, False),                    # stop 3: left the pick at < 0.05 after moving
             (M, 0.9, False),
             (M, 0.0, True),                      # a protective stop: left out
             (M, 0.9, False),
             (D, 0.0, False)]                     # robot done: left out
    m = smoothness(_synthetic_log(ticks))
    assert m["stops"] == 3 and m["ticks"] == 12
    assert m["stops_per_min"] == pytest.approx(3 / (12 * 0.1 / 60))          # 150 per minute
    assert m["mid_share"] == pytest.approx(5 / 12)     # 0.1, 0.5, 0.3, 0.9, 0.9
    assert m["low_share"] == pytest.approx(5 / 12) and m["high_share"] == pytest.approx(2 / 12)
    assert m["rms_sync"] == pytest.approx(0.1)
    # v_avg as the trial's measure: every row on a path, the protective stop's included
    assert m["v_avg"] == pytest.approx(4.8 / 13)
    with pytest.raises(ValueError, match="robot_phase"):
        smoothness(_synthetic_log(ticks).drop(columns="robot_phase"))
    with pytest.raises(ValueError, match="empty"):
        smoothness(_synthetic_log(ticks).iloc[:0])
