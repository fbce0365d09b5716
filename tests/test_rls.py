"""RLS of eqs. (16)–(19): batch least squares, exact constant-velocity forecast, dropped frames."""
import numpy as np
import pytest

from hrc.params import DEFAULT, RLSParams
from hrc.rls import HandRLS, constant_velocity_forecast, regressor

Ts = 0.01


def _phi_by_hand(P, k, i, j):
    """Φ(k) of eq. (17) written out from positions P[0..k] (independent of hrc.rls)."""
    v = lambda m: (P[m] - P[m - 1]) / Ts  # noqa: E731
    return np.array([-v(k - a) for a in range(i)] + [P[k - b] for b in range(j + 1)])


def _curved_noisy_track(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * Ts
    P = np.c_[0.8 + 0.1 * np.sin(2.0 * t), 0.2 + 0.15 * np.cos(1.3 * t), -0.1 + 0.02 * t]
    return P + 0.002 * rng.standard_normal(P.shape)


@pytest.mark.parametrize("i,j", [(1, 1), (2, 1), (2, 3)])
def test_rls_equals_regularised_batch_least_squares(i, j):
    # RLS from θ(0)=0, F(0)=F0·I minimises Σ|v(k+1) - θᵀΦ(k)|² + |θ|²/F0 exactly
    P = _curved_noisy_track(300)
    F0 = 1e3
    rls = HandRLS(RLSParams(i=i, j=j, F0=F0), Ts)
    for p in P:
        rls.update(p)
    first = max(i, j) + 1            # first k whose Φ(k-1) is all measured: k-1 >= max(i, j)
    A = np.zeros((i + j + 1,) * 2)
    y = np.zeros(i + j + 1)
    for k in range(first, len(P)):
        Phi = _phi_by_hand(P, k - 1, i, j)
        vk = (P[k] - P[k - 1]) / Ts
        A += Phi @ Phi.T
        y += Phi @ vk
    theta = np.linalg.solve(A + np.eye(len(y)) / F0, y)
    assert rls.n_updates == len(P) - first
    np.testing.assert_allclose(rls.theta, theta, atol=1e-6, rtol=1e-6)


def test_rls_large_F0_is_min_norm_batch_least_squares():
    # Φ always has a null direction (v(k) is a difference of p(k), p(k-1)); with a large F0 RLS
    # lands on the minimum-norm least-squares solution (np.linalg.lstsq). F0 = 1e6: much larger
    # and rounding in the unexcited null direction (variance F0) starts to show (1e-4 at 1e10).
    i, j = 1, 1
    P = _curved_noisy_track(400, seed=3)
    rls = HandRLS(RLSParams(i=i, j=j, F0=1e6), Ts)
    for p in P:
        rls.update(p)
    rows, rhs = [], []
    for k in range(2, len(P)):
        Phi = _phi_by_hand(P, k - 1, i, j)
        rows.append(Phi.T)              # 3 equations per step
        rhs.append((P[k] - P[k - 1]) / Ts)
    theta, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    np.testing.assert_allclose(rls.theta, theta, atol=1e-6)


def test_regressor_matches_hand_written_eq17():
    P = _curved_noisy_track(10)
    np.testing.assert_allclose(regressor(P[:8], 2, 3, Ts), _phi_by_hand(P, 7, 2, 3))


def test_constant_velocity_forecast_exact():
    p0, v = np.array([0.9, 0.1, -0.1]), np.array([0.3, -0.4, 0.1])
    rls = HandRLS(RLSParams(F0=1e8), Ts)
    for k in range(100):
        rls.update(p0 + k * Ts * v)
    N = 150
    true = p0 + (99 + np.arange(1, N + 1))[:, None] * Ts * v
    np.testing.assert_allclose(rls.forecast(N), true, atol=1e-6)
    np.testing.assert_allclose(rls.forecast(15, every=10), true[9::10], atol=1e-6)
    np.testing.assert_allclose(rls.velocity, v, atol=1e-6)
    # the baseline is exact here too
    np.testing.assert_allclose(constant_velocity_forecast(p0 + 99 * Ts * v, v, N, Ts), true, atol=1e-12)


def test_dropped_frames_no_update_and_forecast_continues():
    p0, v = np.array([0.9, 0.1, -0.1]), np.array([0.2, 0.1, 0.0])
    rls = HandRLS(RLSParams(F0=1e8), Ts)
    for k in range(80):
        rls.update(p0 + k * Ts * v)
    theta, n = rls.theta, rls.n_updates
    for _ in range(5):                      # 5 dropped frames
        rls.update(None)
    assert rls.n_updates == n and np.array_equal(rls.theta, theta) and rls.n_dropped == 5
    # during the gap the position is predicted: 5 frames later along the line
    np.testing.assert_allclose(rls.position, p0 + 84 * Ts * v, atol=1e-6)
    np.testing.assert_allclose(rls.forecast(3), p0 + (84 + np.arange(1, 4))[:, None] * Ts * v, atol=1e-6)
    # after the gap, no update until the regressor is made of measured frames again
    need = max(rls.i + 1, rls.j + 1) + 1
    for k in range(85, 85 + need - 1):
        rls.update(p0 + k * Ts * v)
        assert rls.n_updates == n
    rls.update(p0 + (85 + need - 1) * Ts * v)
    assert rls.n_updates == n + 1


def test_converged_flag():
    p0, v = np.zeros(3), np.array([0.1, 0.0, 0.0])
    rls = HandRLS(RLSParams(F0=1e3, eps=1e-6), Ts)
    assert not rls.converged
    for k in range(3000):
        rls.update(p0 + k * Ts * v)
    assert rls.converged and rls.dtheta <= 1e-6


def test_forgetting_is_exponentially_weighted_least_squares():
    # with λ < 1, RLS minimises Σ_k λ^(K-k) |v(k+1) - θᵀΦ(k)|² + λ^K |θ|²/F0
    i, j, lam, F0 = 2, 1, 0.98, 1e3
    P = _curved_noisy_track(200, seed=5)
    rls = HandRLS(RLSParams(i=i, j=j, F0=F0, forgetting=lam), Ts)
    for p in P:
        rls.update(p)
    ks = list(range(max(i, j) + 1, len(P)))
    K = len(ks)
    A = lam ** K * np.eye(i + j + 1) / F0
    y = np.zeros(i + j + 1)
    for n, k in enumerate(ks):
        w = lam ** (K - 1 - n)
        Phi = _phi_by_hand(P, k - 1, i, j)
        A += w * Phi @ Phi.T
        y += w * Phi @ ((P[k] - P[k - 1]) / Ts)
    np.testing.assert_allclose(rls.theta, np.linalg.solve(A, y), atol=1e-6, rtol=1e-6)


@pytest.mark.parametrize("call", [
    lambda r: r.forecast(0),
    lambda r: r.forecast(5, every=0),
    lambda r: r.update([0.0, np.nan, 0.0]),
    lambda r: r.update([0.0, 0.0]),
])
def test_bad_input_raises(call):
    r = HandRLS(DEFAULT.rls, Ts)
    r.update(np.zeros(3))
    with pytest.raises(ValueError):
        call(r)


def test_bad_construction_raises():
    with pytest.raises(ValueError):
        HandRLS(DEFAULT.rls, 0.0)
    with pytest.raises(ValueError):
        HandRLS(DEFAULT.rls).forecast(3)         # nothing measured yet
    with pytest.raises(ValueError):
        RLSParams(i=0)
