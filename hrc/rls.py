"""Learning the hand's kinematics on line: recursive least squares, eqs. (16)–(19) of the paper.

Model (16): the next hand velocity is a linear combination of recent velocities and positions,
``v_h(k+1) = θᵀ Φ(k)``, with the regressor (17)

    Φ(k) = [ -v_h(k), …, -v_h(k+1-i),  p_h(k), …, p_h(k-j) ]ᵀ      (i + j + 1 rows × 3 axes).

θ has ``n = i + j + 1`` scalar coefficients shared by the three axes (the paper's θᵀΦ with Φ a
matrix); each tick brings a 3-vector measurement. The recursion (18) is a Kalman filter whose
state θ never moves (F = I, Q = 0), measured through H = Φᵀ with unit noise R = I: filterpy's
``KalmanFilter.update`` is exactly (18) with K = FΦ(I + ΦᵀFΦ)⁻¹ (the 3×3 inverse replacing the
paper's scalar one). A forgetting factor λ < 1 is filterpy's fading memory, α² = 1/λ. Both filters
of this module run on :class:`LinearKF`, filterpy's operations written out (the same numbers
without its per-call bookkeeping, a third of the RLS time of a trial tick); filterpy stays the
reference the tests hold it to.

Measuring v_h(k). The paper's regressand is "the velocity of the hand"; a motion-capture system
gives positions. ``RLSParams.velocity`` chooses how the velocity is obtained:

- ``"kalman"`` (default): :class:`HandVelocityKF`, a constant-velocity Kalman filter on the mocap
  positions (also a :class:`LinearKF`), whose process noise is the peak acceleration of a fast reach of the
  hand model and
  whose measurement noise is the tracker's jitter. Φ then holds the filtered positions and
  velocities; a dropped frame is bridged by the filter's prediction.
- ``"difference"`` (paper-literal): backward differences v_h(k) = (p_h(k) − p_h(k−1))/T_s of
  consecutive positions; with 2 mm jitter at 100 Hz they are mostly noise (about 0.28 m/s).
  A dropped frame is bridged by the RLS model's own one-step prediction.

In both, the velocity that carries p̂(k+m−1) to p̂(k+m) in (19) is v̂_h(k+m). A dropped frame
(``None``) makes no RLS update; updates resume when the regressor again holds only measured samples.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import _checks
from .params import DEFAULT, Params, RLSParams

if TYPE_CHECKING:
    import pandas as pd


def regressor(positions, i: int, j: int, Ts: float) -> np.ndarray:
    """Φ(k) of eq. (17) from the last ``max(i, j) + 1`` positions (oldest first), shape (i+j+1, 3)."""
    i, j = _checks.integer(i, "i", 1), _checks.integer(j, "j", 0)
    Ts = _checks.positive(Ts, "Ts", "s")
    raw = np.asarray(positions)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"positions = {positions!r:.80} is invalid: must be rows of 3 real coordinates")
    P = np.asarray(raw, dtype=float)
    need = max(i, j) + 1
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < need or not np.isfinite(P).all():
        raise ValueError(f"positions of shape {P.shape} are invalid: need at least {need} finite rows of 3")
    V = np.diff(P, axis=0) / Ts                     # V[m] = v(m+1)
    vel = [-V[-1 - a] for a in range(i)]            # -v(k), ..., -v(k+1-i)
    pos = [P[-1 - b] for b in range(j + 1)]         # p(k), ..., p(k-j)
    return np.array(vel + pos)


MAX_HORIZON = 10_000
"""The longest forecast (steps) :func:`constant_velocity_forecast` and :meth:`HandRLS.forecast` make."""


def _check_horizon(N) -> None:
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or not 1 <= N <= MAX_HORIZON:
        raise ValueError(f"N = {N!r} is invalid: horizon must be an integer in [1, MAX_HORIZON = {MAX_HORIZON}]")


def constant_velocity_forecast(p, v, N: int, Ts: float) -> np.ndarray:
    """Baseline: p + m T_s v for m = 1..N, shape (N, 3)."""
    from .baxter import check_number, check_vector

    _check_horizon(N)
    check_number(Ts, "Ts", "must be finite and > 0 (s)", lambda x: x > 0)
    m = np.arange(1, N + 1)[:, None]
    return check_vector(p, 3, "p", "a 3-D point")[None, :] + m * Ts * check_vector(v, 3, "v", "a 3-D velocity")[None, :]


def _inv3(S: np.ndarray, diag: float = 0.0) -> np.ndarray:
    """(S + diag I)⁻¹ of a 3x3 matrix by its adjugate (cofactors over the determinant)."""
    (a, b, c), (d, e, f), (g, h, i) = S.tolist()
    a, e, i = a + diag, e + diag, i + diag
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    return np.array(((A, c * h - b * i, b * f - c * e), (B, a * i - c * g, c * d - a * f),
                     (C, b * g - a * h, a * e - b * d))) / det


class LinearKF:
    """A linear Kalman filter: the operations of filterpy's ``KalmanFilter.predict`` and ``update``
    written out, in the same order (so the same numbers, bit for bit), without what the loop
    never reads (the saved priors and posteriors, the likelihoods, the deep copy of z).

    ``x`` (dim_x, 1) state, ``P`` covariance, ``F`` transition, ``Q`` process noise, ``H``
    measurement, ``R`` measurement noise, ``alpha`` fading memory (P is scaled by alpha² at each
    predict). ``tests/test_rls.py`` holds it to filterpy's ``KalmanFilter``, the reference."""

    def __init__(self, dim_x: int, dim_z: int) -> None:
        dim_x = _checks.count(dim_x, "dim_x", 1, 1000)     # the filters here have 4 and 6 states
        dim_z = _checks.count(dim_z, "dim_z", 1, 1000)
        self.x = np.zeros((dim_x, 1))
        self.P, self.F, self.Q = np.eye(dim_x), np.eye(dim_x), np.eye(dim_x)
        self.H, self.R = np.zeros((dim_z, dim_x)), np.eye(dim_z)
        self._I = np.eye(dim_x)
        self.alpha = 1.0

    def predict(self) -> None:
        """x = F x, P = alpha² F P Fᵀ + Q."""
        F = self.F
        self.x = F @ self.x
        self.P = self.alpha ** 2 * ((F @ self.P) @ F.T) + self.Q

    def update(self, z: np.ndarray, H: np.ndarray | None = None) -> None:
        """The measurement ``z`` (dim_z, 1) through ``H`` (default ``self.H``): the gain
        K = P Hᵀ (H P Hᵀ + R)⁻¹, x += K (z − H x), and P in Joseph's form (I − K H) P (I − K H)ᵀ + K R Kᵀ."""
        H = self.H if H is None else H
        if not (isinstance(z, np.ndarray) and z.shape == (H.shape[0], 1) and z.dtype.kind in "iuf"
                and np.isfinite(z).all()):
            raise ValueError(f"z = {_checks.short(z)} is invalid: must be a finite numeric array of shape "
                             f"({H.shape[0]}, 1), the measurement")
        R = self.R
        y = z - H @ self.x
        PHT = self.P @ H.T
        K = PHT @ np.linalg.inv(H @ PHT + R)
        self.x = self.x + K @ y
        I_KH = self._I - K @ H
        self.P = (I_KH @ self.P) @ I_KH.T + (K @ R) @ K.T


class HandVelocityKF:
    """Constant-velocity Kalman filter on the mocap positions: p̂_h(k), v̂_h(k).

    State (x, y, z, ẋ, ẏ, ż); transition p ← p + T_s v; the acceleration is white noise of
    standard deviation ``accel_sd`` per axis (filterpy's discrete white-noise model, a piecewise
    constant acceleration over one frame); measurement z = p + noise of ``noise`` m per axis.
    ``step(z)`` predicts one frame and, when ``z`` is not ``None``, updates with it. The first
    frame initialises the position at z with zero velocity of variance ``(v0_sd)^2``.

    The three axes share F, Q, R, the start and the frames they are measured in, so the 6x6
    covariance stays three copies of one 2x2 block [[P_pp, P_pv], [P_pv, P_vv]]: the filter runs
    on that block in closed form (a handful of float operations a frame, issue 29). ``F``, ``H``,
    ``Q``, ``R`` and ``P`` give the 6-state matrices it stands for; ``tests/test_rls.py`` holds it
    to filterpy's 6-state ``KalmanFilter`` on the same frames.
    """

    def __init__(self, Ts: float, accel_sd: float, noise: float, v0_sd: float = 1.0):
        from filterpy.common import Q_discrete_white_noise

        Ts, accel_sd = _checks.positive(Ts, "Ts", "s"), _checks.positive(accel_sd, "accel_sd", "m/s^2")
        noise, v0_sd = _checks.nonnegative(noise, "noise", "m"), _checks.positive(v0_sd, "v0_sd", "m/s")
        self.Ts, self.accel_sd, self.noise, self.v0_sd = float(Ts), float(accel_sd), float(noise), float(v0_sd)
        q = Q_discrete_white_noise(dim=2, dt=Ts, var=accel_sd ** 2)    # [[T^4/4, T^3/2], [T^3/2, T^2]] σ_a²
        self._q = (float(q[0, 0]), float(q[0, 1]), float(q[1, 1]))
        self._r = max(noise, 1e-6) ** 2                                 # a floor keeps a perfect tracker well posed
        self._p, self._v = np.zeros(3), np.zeros(3)
        self._P = (self._r, 0.0, v0_sd ** 2)                            # (P_pp, P_pv, P_vv) of each axis
        self.started = False

    # the 6-state matrices the closed form stands for (the reference filter's set-up)
    @property
    def F(self) -> np.ndarray:
        return np.block([[np.eye(3), self.Ts * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]])

    @property
    def H(self) -> np.ndarray:
        return np.hstack([np.eye(3), np.zeros((3, 3))])

    @property
    def Q(self) -> np.ndarray:
        return np.kron(np.array([[self._q[0], self._q[1]], [self._q[1], self._q[2]]]), np.eye(3))

    @property
    def R(self) -> np.ndarray:
        return self._r * np.eye(3)

    @property
    def P(self) -> np.ndarray:
        pp, pv, vv = self._P
        return np.kron(np.array([[pp, pv], [pv, vv]]), np.eye(3))

    def step(self, z) -> None:
        """One frame: predict, then update with ``z`` (a finite 3-vector) unless it is ``None``."""
        if z is not None:
            z = _checks.vector(z, 3, "z", "a finite 3-vector or None")
        if not self.started:
            if z is None:
                return
            self._p, self._v = z.copy(), np.zeros(3)
            self.started = True
            return
        T, (pp, pv, vv), (qpp, qpv, qvv) = self.Ts, self._P, self._q
        self._p = self._p + T * self._v                                 # predict: x = F x
        pp, pv, vv = pp + 2.0 * T * pv + T * T * vv + qpp, pv + T * vv + qpv, vv + qvv   # P = F P Fᵀ + Q
        if z is not None:                                               # update with gain (k_p, k_v) = P Hᵀ / S
            S = pp + self._r
            kp, kv = pp / S, pv / S
            y = z - self._p
            self._p = self._p + kp * y
            self._v = self._v + kv * y
            pp, pv, vv = (1.0 - kp) * pp, (1.0 - kp) * pv, vv - kv * pv  # P = (I - K H) P
        self._P = (pp, pv, vv)

    @property
    def position(self) -> np.ndarray:
        return self._p.copy()

    @property
    def velocity(self) -> np.ndarray:
        return self._v.copy()


def velocity_kf(params: Params = DEFAULT, Ts: float | None = None) -> HandVelocityKF:
    """The :class:`HandVelocityKF` of ``params``: σ_a from the hand model, σ_z from the tracker."""
    from .human import reach_accel_peak

    params = _checks.params(params)
    Ts = 1.0 / params.mocap.rate if Ts is None else Ts
    return HandVelocityKF(Ts, reach_accel_peak(params), params.mocap.noise)


class HandRLS:
    """On-line RLS estimate of the hand velocity and its N-step forecast (eqs. (16)–(19)).

    ``update(p)`` once per mocap frame (``None`` for a dropped frame); ``forecast(N, every)``
    gives the positions ``every``, ``2·every``, … ``N·every`` frames ahead. The velocity v_h(k)
    that RLS learns from (``measured_velocity``) is the Kalman filter's (``RLSParams.velocity =
    "kalman"``, its hand and tracker taken from ``params`` when a full ``Params`` is given) or the
    backward difference (``"difference"``); ``predicted_velocity`` is the model's v̂_h(k+1).
    """

    def __init__(self, params: RLSParams | Params = DEFAULT.rls, Ts: float | None = None):
        full = params if isinstance(params, Params) else DEFAULT   # the hand and tracker of the KF
        if isinstance(params, Params):
            params = params.rls
        if not isinstance(params, RLSParams):
            raise ValueError(f"params = {params!r} is invalid: must be an RLSParams or Params")
        Ts = 1.0 / full.mocap.rate if Ts is None else Ts
        if isinstance(Ts, bool) or not isinstance(Ts, (int, float)) or not (Ts > 0 and math.isfinite(Ts)):
            raise ValueError(f"Ts = {Ts!r} is invalid: must be a finite number > 0")
        self.params, self.Ts = params, float(Ts)
        self.i, self.j = params.i, params.j
        self.n = self.i + self.j + 1
        self.vkf = velocity_kf(full, self.Ts) if params.velocity == "kalman" else None
        kf = LinearKF(dim_x=self.n, dim_z=3)
        kf.x = np.zeros((self.n, 1))                # θ̂(0) = 0
        kf.P = params.F0 * np.eye(self.n)           # F(0)
        kf.F = np.eye(self.n)                       # θ is constant ...
        kf.Q = np.zeros((self.n, self.n))           # ... and never diffuses
        kf.R = np.eye(3)                            # the "1 +" of eq. (18)
        if params.forgetting < 1.0:
            kf.alpha = 1.0 / math.sqrt(params.forgetting)
        self.kf = kf
        self._need = max(self.i + 1, self.j + 1) + 1   # measured frames behind one update
        self._phi = np.zeros((self.n, 3))
        self._p = None                             # p(k): measured, or predicted during a gap
        self._v = np.zeros(3)                      # v(k) (measured, or predicted)
        self._real = 0                             # consecutive measured frames up to k
        self.k = 0
        self.n_updates = 0
        self.n_dropped = 0
        self.dtheta = math.inf
        self._A = None

    # -- state -----------------------------------------------------------------------------
    @property
    def theta(self) -> np.ndarray:
        """θ̂(k), shape (i+j+1,)."""
        return self.kf.x[:, 0].copy()

    @property
    def F(self) -> np.ndarray:
        """F(k) of eq. (18) (the filter's covariance P)."""
        return self.kf.P.copy()

    @property
    def converged(self) -> bool:
        """Termination test of eq. (18): ‖θ̂(k) − θ̂(k−1)‖ ≤ ε at the last update."""
        return self.dtheta <= self.params.eps

    @property
    def position(self) -> np.ndarray | None:
        """p_h(k): the last measured position, or the model's prediction during a dropout."""
        return None if self._p is None else self._p.copy()

    @property
    def measured_velocity(self) -> np.ndarray:
        """v_h(k), the velocity measurement RLS learns from (Kalman-filtered or differenced)."""
        return self._v.copy()

    @property
    def predicted_velocity(self) -> np.ndarray:
        """v̂_h(k+1) = θ̂ᵀ Φ(k) (eq. 16), a one-step *prediction*; v_h(k) until the first update."""
        return self._predict_v()

    def _predict_v(self) -> np.ndarray:
        if self.n_updates == 0:
            return self._v.copy()
        return self.kf.x[:, 0] @ self._phi

    # -- one frame -------------------------------------------------------------------------
    def _shift(self, p: np.ndarray, v: np.ndarray) -> None:
        i, phi = self.i, self._phi
        if i > 1:
            phi[1:i] = phi[0:i - 1]
        phi[0] = -v
        if self.j > 0:
            phi[i + 1:] = phi[i:-1]
        phi[i] = p
        self._p, self._v = p, v

    def update(self, p) -> None:
        """One mocap frame: eq. (18) on (Φ(k−1), v_h(k)); ``None`` = dropped frame (no update)."""
        self.k += 1
        self._A = None
        if p is not None:
            p = _checks.vector(p, 3, "p", "a finite 3-vector or None")
        if self.vkf is not None:
            self.vkf.step(p)
        if p is None:
            self.n_dropped += 1
            self._real = 0
            if self._p is not None:          # bridge the gap: the filter's, else the model's prediction
                if self.vkf is not None:
                    self._shift(self.vkf.position, self.vkf.velocity)
                else:
                    v = self._predict_v()
                    self._shift(self._p + self.Ts * v, v)
            return
        if self._p is None:                  # first frame: a hand at rest
            self._real = 1
            for _ in range(self.j + 1):
                self._shift(p.copy(), np.zeros(3))
            return
        if self.vkf is not None:
            p, v = self.vkf.position, self.vkf.velocity
        else:
            v = (p - self._p) / self.Ts
        self._real += 1
        if self._real >= self._need:
            self._rls_step(v)
        self._shift(p, v)

    def _rls_step(self, v: np.ndarray) -> None:
        """Eq. (18) on (Φ(k−1), v_h(k)): the Kalman update of ``self.kf`` with H = Φᵀ and R = I
        (filterpy's ``KalmanFilter.update``, :meth:`LinearKF.update`) with the 3x3 inverse in closed
        form (its adjugate) instead of LAPACK's, the covariance in Joseph's form as there.
        ``tests/test_rls.py`` holds it to filterpy's update."""
        kf, phi = self.kf, self._phi
        if self.params.forgetting < 1.0:
            kf.P = kf.alpha ** 2 * kf.P                  # fading memory: F(k) / λ
        FPhi = kf.P @ phi                                # F Φ, (n, 3)
        K = FPhi @ _inv3(phi.T @ FPhi, 1.0)              # F Φ (I + Φᵀ F Φ)⁻¹
        step = K @ (v - kf.x[:, 0] @ phi)                # K (v_h − θ̂ᵀ Φ)
        kf.x = kf.x + step[:, None]
        I_KH = kf._I - K @ phi.T
        kf.P = (I_KH @ kf.P) @ I_KH.T + K @ K.T          # Joseph's form, as filterpy
        self.dtheta = math.sqrt(step.dot(step))
        self.n_updates += 1

    # -- forecast (19) ---------------------------------------------------------------------
    def _transition(self) -> np.ndarray:
        """A with Φ̂(k+m) = A Φ̂(k+m−1): eq. (19) is linear in Φ̂ for a fixed θ̂."""
        i, n, th, Ts = self.i, self.n, self.kf.x[:, 0], self.Ts
        A = np.zeros((n, n))
        A[0] = -th                              # -v̂(k+m) = -θ̂ᵀ Φ̂(k+m-1)
        for a in range(1, i):
            A[a, a - 1] = 1.0
        A[i] = Ts * th                          # p̂(k+m) = p̂(k+m-1) + T_s v̂(k+m)
        A[i, i] += 1.0
        for b in range(i + 1, n):
            A[b, b - 1] = 1.0
        return A

    def forecast(self, N: int, every: int = 1) -> np.ndarray:
        """p̂_h(k + every·m), m = 1..N, shape (N, 3) (eq. 19), from the current estimate θ̂(k).

        Before the first update, or if the fitted model runs away to overflow, the last velocity is
        held (constant velocity); after a dropout the RLS model runs on from its bridged history.
        Forecast speeds are capped at ``params.v_max``.
        """
        _check_horizon(N)
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"every = {every!r} is invalid: must be an integer >= 1")
        if self._p is None:
            raise ValueError("forecast before any measurement: call update(p) first")
        N, every = int(N), int(every)
        if self.n_updates == 0:
            out = constant_velocity_forecast(self._p, self._v, N, self.Ts * every)
        else:
            with np.errstate(over="ignore", invalid="ignore"):
                if self._A is None or self._A[0] != every:
                    self._A = (every, np.linalg.matrix_power(self._transition(), every))
                B, X = self._A[1], self._phi
                out = np.empty((N, 3))
                for m in range(N):
                    X = B @ X
                    out[m] = X[self.i]
            if not np.isfinite(out).all():   # an unstable fit (e.g. strong forgetting) ran away
                out = constant_velocity_forecast(self._p, self._v, N, self.Ts * every)
        d = np.diff(np.vstack([self._p, out]), axis=0)
        cap = self.params.v_max * self.Ts * every
        with np.errstate(over="ignore", invalid="ignore"):
            norms = np.linalg.norm(d, axis=1)
        if np.any(norms > cap):
            d *= np.minimum(1.0, cap / np.maximum(norms, 1e-300))[:, None]
            out = self._p + np.cumsum(d, axis=0)
        return out


def evaluate_forecast(true_positions, frames, params: RLSParams | Params = DEFAULT.rls, Ts: float | None = None,
                      N: int = 15, every: int = 10, start: int = 100, stride: int = 10) -> dict:
    """Run :class:`HandRLS` over ``frames`` (mocap, ``None`` = dropped) and score its forecasts.

    Every ``stride`` frames after ``start`` the N-step forecast (eq. 19, spacing ``every`` frames)
    is compared with ``true_positions`` and with two baselines built from the same estimator's
    state: constant velocity (p̂ + m T v_h, the filtered state in ``"kalman"`` mode, the last
    finite difference in ``"difference"`` mode) and hold (the hand stays at p̂). Returns ``theta``
    (K, n), ``dtheta`` (K,), ``k`` (evaluation indices), ``err_rls``, ``err_cv``, ``err_hold``
    (len(k), N) Euclidean errors in metres, ``us_per_update`` (mean wall time of one update, µs).
    """
    import time

    raw = np.asarray(true_positions)
    if raw.dtype.kind not in "iuf" or raw.ndim != 2 or raw.shape[1] != 3:
        raise ValueError(f"true_positions = {true_positions!r:.60} is invalid: must be a (K, 3) array of positions")
    P = np.asarray(raw, dtype=float)
    if isinstance(frames, (str, bytes)) or not hasattr(frames, "__len__") or len(frames) != len(P):
        raise ValueError(f"frames is invalid: must be a list of K = {len(P)} entries (3-vectors or None), got "
                         f"{len(frames) if hasattr(frames, '__len__') else type(frames).__name__}")
    _check_horizon(N)
    for name, v, lo in (("every", every, 1), ("start", start, 0), ("stride", stride, 1)):
        _checks.integer(v, name, lo)
    rls = HandRLS(params, Ts)
    K, horizon = len(P), N * every
    theta, dtheta, ks, e_rls, e_cv, e_hold = np.zeros((K, rls.n)), np.full(K, np.nan), [], [], [], []
    spent = 0.0
    for k, z in enumerate(frames):
        t0 = time.perf_counter()
        rls.update(z)
        spent += time.perf_counter() - t0
        theta[k] = rls.theta
        dtheta[k] = rls.dtheta if rls.n_updates else np.nan
        if k >= start and (k - start) % stride == 0 and k + horizon < K and rls.position is not None:
            truth = P[k + every:k + horizon + 1:every]
            e_rls.append(np.linalg.norm(rls.forecast(N, every) - truth, axis=1))
            cv = constant_velocity_forecast(rls.position, rls.measured_velocity, N, rls.Ts * every)
            e_cv.append(np.linalg.norm(cv - truth, axis=1))
            e_hold.append(np.linalg.norm(rls.position - truth, axis=1))
            ks.append(k)
    return {"theta": theta, "dtheta": dtheta, "k": np.array(ks), "err_rls": np.array(e_rls),
            "err_cv": np.array(e_cv), "err_hold": np.array(e_hold), "us_per_update": 1e6 * spent / K,
            "rls": rls}


def hand_run(participant, params: Params = DEFAULT, seed: int = 0):
    """One worker doing the task alone at the mocap rate, robot parts always on time.

    Returns a dict of arrays per frame: ``P`` true positions (K, 3), ``frames`` (mocap, ``None``
    = dropped), ``S_H`` (eq. 14), ``c_h``, ``p0``, ``pf`` (K, 3) of the current reference line,
    ``phase``.
    """
    from .human import Human, HumanContext, Mocap, Participant
    from .progress import human_progress

    if not isinstance(participant, Participant):
        raise ValueError(f"participant = {participant!r:.80} is invalid: must be an hrc.human.Participant")
    params, seed = _checks.params(params), _checks.seed(seed)
    rng_h, rng_m = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    hand, mocap = Human(participant, params, rng_h), Mocap(params.mocap, rng_m)
    dt = 1.0 / params.mocap.rate
    ctx = HumanContext(0.0, 10 ** 9, np.array(params.cell.shared_ws, dtype=float), "happy")
    out = {k: [] for k in ("P", "frames", "S_H", "c_h", "p0", "pf", "phase")}
    while not hand.done:
        p = hand.step(dt, ctx)
        p0, pf = hand.line
        for key, val in (("P", p), ("frames", mocap.measure(p)), ("c_h", hand.c_h), ("p0", p0), ("pf", pf),
                         ("S_H", human_progress(p, p0, pf, hand.c_h, params.task.h)), ("phase", hand.phase)):
            out[key].append(val)
    return {k: (v if k == "frames" else np.array(v)) for k, v in out.items()}


def s_h_forecast_errors(run: dict, params: Params = DEFAULT, N: int | None = None, every: int | None = None,
                        start: int = 100) -> dict:
    """Errors of three S_H forecasts over the MPC horizon on one :func:`hand_run`.

    At every MPC tick (``every`` frames, default T_mpc / T_mocap) after ``start``, eq. (14) is
    applied on the current reference line to (a) the RLS forecast of eq. (19), (b) a constant-
    velocity forecast from the estimator's state and (c) the held position (S_H stays), and
    compared with the true S_H ``m·every`` frames later, m = 1..N. Returns ``err`` {name: (K, N)}
    signed errors in products and ``reach`` (K,) whether the hand is reaching at the tick.
    """
    from .progress import human_progress_forecast

    need = ("P", "frames", "S_H", "c_h", "p0", "pf", "phase")
    if not isinstance(run, dict) or not all(k in run for k in need):
        raise ValueError(f"run is invalid: must be a dict from hrc.rls.hand_run with keys {', '.join(need)}")
    params = _checks.params(params)
    if N is not None:
        _check_horizon(N)
    N = params.mpc.N if N is None else int(N)
    every = int(round(params.control.Ts_mpc * params.mocap.rate)) if every is None else _checks.integer(every, "every", 1)
    start = _checks.integer(start, "start", 0)
    h, Ts = params.task.h, 1.0 / params.mocap.rate
    rls = HandRLS(params, Ts)
    K = len(run["P"])
    err, reach = {"rls": [], "constant velocity": [], "hold": []}, []
    for k, z in enumerate(run["frames"]):
        rls.update(z)
        if k < start or (k - start) % every or k + N * every >= K or rls.position is None:
            continue
        truth = run["S_H"][k + every:k + N * every + 1:every]
        p0, pf, c_h = run["p0"][k], run["pf"][k], int(run["c_h"][k])
        fc = {"rls": rls.forecast(N, every),
              "constant velocity": constant_velocity_forecast(rls.position, rls.measured_velocity, N, Ts * every),
              "hold": np.tile(rls.position, (N, 1))}
        for name, P in fc.items():
            err[name].append(human_progress_forecast(P, p0, pf, c_h, h) - truth)
        reach.append(run["phase"][k] in ("reach_out", "reach_back"))
    return {"err": {k: np.array(v) for k, v in err.items()}, "reach": np.array(reach)}


def forecast_rmse(participants, params: Params = DEFAULT, seed: int = 0) -> pd.DataFrame:
    """RMSE of the three S_H forecasts of :func:`s_h_forecast_errors` per participant, during
    reaches and overall (products, over all horizon steps), one :func:`hand_run` each."""
    import pandas as pd

    if isinstance(participants, (str, bytes, dict)) or not hasattr(participants, "__len__") or not len(participants):
        raise ValueError(f"participants = {participants!r:.80} is invalid: must be a non-empty list of participants")
    seed, params = _checks.seed(seed), _checks.params(params)
    rows = []
    for p, ss in zip(participants, np.random.SeedSequence(seed).spawn(len(participants))):
        res = s_h_forecast_errors(hand_run(p, params, int(ss.generate_state(1)[0])), params)
        for name, e in res["err"].items():
            rows.append({"participant": p.index, "forecast": name,
                         "rmse_reach": float(np.sqrt(np.mean(e[res["reach"]] ** 2))),
                         "rmse_all": float(np.sqrt(np.mean(e ** 2)))})
    return pd.DataFrame(rows)
