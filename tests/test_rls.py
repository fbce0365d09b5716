"""RLS of eqs. (16)–(19): batch least squares, exact constant-velocity forecast, dropped frames;
the hand-velocity Kalman filter against a numpy one typed by hand."""
import numpy as np
import pytest

from hrc.params import DEFAULT, RLSParams
from hrc.rls import HandRLS, HandVelocityKF, constant_velocity_forecast, regressor, velocity_kf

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
    rls = HandRLS(RLSParams(velocity="difference", i=i, j=j, F0=F0), Ts)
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
    rls = HandRLS(RLSParams(velocity="difference", i=i, j=j, F0=1e6), Ts)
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
    rls = HandRLS(RLSParams(velocity="difference", F0=1e6), Ts)
    for k in range(100):
        rls.update(p0 + k * Ts * v)
    N = 150
    true = p0 + (99 + np.arange(1, N + 1))[:, None] * Ts * v
    np.testing.assert_allclose(rls.forecast(N), true, atol=1e-6)
    np.testing.assert_allclose(rls.forecast(15, every=10), true[9::10], atol=1e-6)
    np.testing.assert_allclose(rls.predicted_velocity, v, atol=1e-6)
    # the baseline is exact here too
    np.testing.assert_allclose(constant_velocity_forecast(p0 + 99 * Ts * v, v, N, Ts), true, atol=1e-12)


def test_dropped_frames_no_update_and_forecast_continues():
    p0, v = np.array([0.9, 0.1, -0.1]), np.array([0.2, 0.1, 0.0])
    rls = HandRLS(RLSParams(velocity="difference", F0=1e6), Ts)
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
    rls = HandRLS(RLSParams(velocity="difference", F0=1e3, eps=1e-6), Ts)
    assert not rls.converged
    for k in range(3000):
        rls.update(p0 + k * Ts * v)
    assert rls.converged and rls.dtheta <= 1e-6


def test_forgetting_is_exponentially_weighted_least_squares():
    # with λ < 1, RLS minimises Σ_k λ^(K-k) |v(k+1) - θᵀΦ(k)|² + λ^K |θ|²/F0
    i, j, lam, F0 = 2, 1, 0.98, 1e3
    P = _curved_noisy_track(200, seed=5)
    rls = HandRLS(RLSParams(velocity="difference", i=i, j=j, F0=F0, forgetting=lam), Ts)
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


# --------------------------------------------------------------------------- Kalman velocity
def _cv_kalman_by_hand(Z, Ts, sa, sz, v0_sd=1.0):
    """A constant-velocity Kalman filter per axis in plain numpy (Bar-Shalom's DWNA model)."""
    F = np.array([[1.0, Ts], [0.0, 1.0]])
    Q = sa ** 2 * np.array([[Ts ** 4 / 4, Ts ** 3 / 2], [Ts ** 3 / 2, Ts ** 2]])
    H = np.array([[1.0, 0.0]])
    out = []
    for ax in range(3):
        x, P = np.array([Z[0][ax], 0.0]), np.diag([sz ** 2, v0_sd ** 2])
        est = [x.copy()]
        for z in Z[1:]:
            x, P = F @ x, F @ P @ F.T + Q
            if z is not None:
                S = H @ P @ H.T + sz ** 2
                K = P @ H.T / S
                x = x + (K * (z[ax] - H @ x)).ravel()
                P = (np.eye(2) - K @ H) @ P
            est.append(x.copy())
        out.append(np.array(est))
    return np.stack(out, axis=2)      # (K, 2, 3): position and velocity per axis


def test_velocity_kf_equals_numpy_filter_with_dropped_frames():
    P = _curved_noisy_track(200, seed=7)
    Z = [p for p in P]
    for k in (50, 51, 52, 120):
        Z[k] = None
    kf = HandVelocityKF(Ts, accel_sd=4.0, noise=0.002)
    got = []
    for z in Z:
        kf.step(z)
        got.append(np.r_[kf.position, kf.velocity])
    ref = _cv_kalman_by_hand(Z, Ts, 4.0, 0.002)
    np.testing.assert_allclose(np.array(got)[:, :3], ref[:, 0, :], atol=1e-10)
    np.testing.assert_allclose(np.array(got)[:, 3:], ref[:, 1, :], atol=1e-9)


def test_kalman_velocity_tracks_while_differences_are_noise():
    # a hand moving at 0.3 m/s along x with 2 mm jitter: the filter's velocity is within a few
    # cm/s, a backward difference is off by ~0.28 m/s (2 mm * sqrt(2) / 10 ms)
    rng = np.random.default_rng(1)
    v = np.array([0.3, 0.0, 0.0])
    Z = [k * Ts * v + 0.002 * rng.standard_normal(3) for k in range(400)]
    kal, dif = HandRLS(DEFAULT, Ts), HandRLS(RLSParams(velocity="difference"), Ts)
    ek, ed = [], []
    for k, z in enumerate(Z):
        kal.update(z)
        dif.update(z)
        if k > 100:
            ek.append(np.linalg.norm(kal.measured_velocity - v))
            ed.append(np.linalg.norm(dif.measured_velocity - v))
    rms_k, rms_d = np.sqrt(np.mean(np.square(ek))), np.sqrt(np.mean(np.square(ed)))
    # a difference's error is sqrt(2) * 2 mm / 10 ms = 0.283 m/s per axis, 0.49 m/s in 3-D
    assert rms_d == pytest.approx(np.sqrt(3) * np.sqrt(2) * 0.002 / Ts, rel=0.1)
    assert rms_k < rms_d / 3


def test_kalman_mode_bridges_a_gap_at_constant_velocity():
    p0, v = np.array([0.9, 0.1, -0.1]), np.array([0.2, 0.1, 0.0])
    rls = HandRLS(DEFAULT, Ts)
    for k in range(300):
        rls.update(p0 + k * Ts * v)
    n = rls.n_updates
    for _ in range(5):
        rls.update(None)
    assert rls.n_updates == n
    np.testing.assert_allclose(rls.position, p0 + 304 * Ts * v, atol=1e-4)
    np.testing.assert_allclose(rls.measured_velocity, v, atol=1e-3)


def test_process_noise_is_the_hand_models_peak_acceleration():
    # minimum jerk: peak acceleration (10/sqrt 3) d / T^2, T = 1.875 d / v (by hand, at mean + 2 sd)
    from hrc import human

    d = np.linalg.norm(np.subtract(DEFAULT.cell.human_bin, DEFAULT.cell.human_ws))
    v = DEFAULT.human.peak_speed_mean + 2 * DEFAULT.human.peak_speed_sd
    T = 1.875 * d / v
    tau = np.linspace(0, 1, 20001)
    a_peak = np.max(np.abs(np.gradient(np.gradient(10 * tau**3 - 15 * tau**4 + 6 * tau**5, tau), tau))) * d / T**2
    assert human.reach_accel_peak(DEFAULT) == pytest.approx(a_peak, rel=1e-3)
    assert velocity_kf(DEFAULT).accel_sd == pytest.approx(a_peak, rel=1e-3)


def test_runaway_forecast_falls_back_to_constant_velocity():
    rls = HandRLS(RLSParams(velocity="difference", F0=1e6), Ts)
    for k in range(50):
        rls.update(np.array([0.01 * k, 0.0, 0.0]))
    rls.kf.x[:, 0] = [-50.0, 0.0, 1e3, -1e3]           # an absurd, unstable θ̂
    fc = rls.forecast(15, every=10)
    assert np.isfinite(fc).all()


@pytest.mark.parametrize("forgetting", [1.0, 0.97])
def test_linear_kf_is_filterpys_kalman_filter_bit_for_bit(forgetting):
    """hrc.rls.LinearKF writes filterpy's KalmanFilter.predict/update out (issue 29): the same
    numbers, bit for bit, for the hand-velocity filter and for eq. (18) with forgetting; filterpy
    is the reference."""
    from filterpy.kalman import KalmanFilter

    from hrc.rls import LinearKF

    rng = np.random.default_rng(29)
    vkf = velocity_kf(DEFAULT)                                     # its 6-state F, H, Q, R
    n = 4                                                          # eq. (18): i = 2, j = 1
    for dim_x, setup in ((6, vkf), (n, None)):
        ours, ref = LinearKF(dim_x, 3), KalmanFilter(dim_x=dim_x, dim_z=3)
        for f in (ours, ref):
            if setup is not None:
                f.F, f.H, f.Q, f.R = setup.F.copy(), setup.H.copy(), setup.Q.copy(), setup.R.copy()
            else:
                f.F, f.Q, f.R = np.eye(n), np.zeros((n, n)), np.eye(3)
                f.alpha = 1.0 / np.sqrt(forgetting)
            f.x = np.zeros((dim_x, 1))
            f.P = 1e3 * np.eye(dim_x)
        for _ in range(200):
            ours.predict(), ref.predict()
            z = rng.normal(size=(3, 1))
            H = None if setup is not None else rng.normal(size=(n, 3)).T.copy()
            ours.update(z, H=H), ref.update(z, H=H)
            assert np.array_equal(ours.x, ref.x) and np.array_equal(ours.P, ref.P)


def test_velocity_kf_closed_form_is_filterpys_six_state_filter():
    """HandVelocityKF runs one 2x2 covariance block per axis in closed form (issue 29); filterpy's
    6-state KalmanFilter on the same frames (dropped ones included) is the reference."""
    from filterpy.kalman import KalmanFilter

    P = _curved_noisy_track(300, seed=3)
    Z = [p for p in P]
    for k in (40, 41, 42, 43, 150, 220):
        Z[k] = None
    ours = velocity_kf(DEFAULT)
    ref = KalmanFilter(dim_x=6, dim_z=3)
    ref.F, ref.H, ref.Q, ref.R = ours.F, ours.H, ours.Q, ours.R
    started = False
    for z in Z:
        ours.step(z)
        if not started:
            ref.x = np.r_[z, np.zeros(3)].reshape(6, 1)
            ref.P = np.diag(np.r_[np.full(3, ref.R[0, 0]), np.full(3, ours.v0_sd ** 2)])
            started = True
        else:
            ref.predict()
            if z is not None:
                ref.update(z.reshape(3, 1))
        np.testing.assert_allclose(ours.position, ref.x[:3, 0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(ours.velocity, ref.x[3:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("forgetting", [1.0, 0.97])
def test_rls_update_follows_filterpys_kalman_update(forgetting):
    """HandRLS's eq. (18) step (a closed-form 3x3 inverse, F - K (F Phi)^T symmetrised, issue 29)
    against filterpy's KalmanFilter.update on the same regressors, update by update."""
    from filterpy.kalman import KalmanFilter

    P = _curved_noisy_track(400, seed=11)
    est = HandRLS(RLSParams(forgetting=forgetting, velocity="difference"), Ts)
    ref = KalmanFilter(dim_x=est.n, dim_z=3)
    ref.x, ref.P, ref.F, ref.Q = np.zeros((est.n, 1)), est.params.F0 * np.eye(est.n), np.eye(est.n), np.zeros((est.n, est.n))
    ref.R = np.eye(3)
    ref.alpha = 1.0 / np.sqrt(forgetting)
    updates = 0
    for p in P:
        phi = est._phi.copy()
        before = est.n_updates
        est.update(p)
        if est.n_updates > before:                      # this frame made an update: the same one on filterpy
            if forgetting < 1.0:
                ref.predict()
            ref.update(est.measured_velocity.reshape(3, 1), H=phi.T.copy())
            updates += 1
            # the same recursion: they differ by round-off only, which the conditioning of Phi (positions
            # and velocities of one slow hand) and fading memory (F / lambda each update) grow in theta
            # and in its predictions (about 1e-7 relative after 400 updates at lambda = 0.97, 1e-9 at 1)
            atol = 1e-9 if forgetting == 1.0 else 1e-6
            np.testing.assert_allclose(est.theta, ref.x[:, 0], rtol=0, atol=atol)
            np.testing.assert_allclose(est.predicted_velocity, ref.x[:, 0] @ est._phi, rtol=0, atol=atol)   # m/s
            np.testing.assert_allclose(est.F, ref.P, rtol=1e-6, atol=1e-9 * est.params.F0)
    assert updates > 390
