"""Human-to-robot trust: performance models (21)–(22), trust dynamics (20), identification.

Progress ``S`` (``S_R`` of eq. (12) or ``S_H`` of eq. (14)) is counted in products: it grows by
exactly 1 per assembled product. Every product repeats the same motions, so the reference
working speed ``v_ref(S)`` is **periodic with period 1 in S**; it is stored as a short Fourier
series in ``assets/v_ref.json`` (loaded once) and refitted from two synthetic expert workers with
``python -m hrc.trust fit-vref``.

Time indexing follows the paper: quantities measured at tick ``k`` give the performances
``P(k+1)`` (eqs. (21), (22)), and ``T(k+1) = a T(k) + b P_R(k) + c P_H(k)`` (eq. (20)).
"""
from __future__ import annotations

import collections
import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .params import DEFAULT, Params, TrustParams

V_REF_PATH = Path(__file__).resolve().parent.parent / "assets" / "v_ref.json"
"""The shipped Fourier coefficients of v_ref(S)."""


# --------------------------------------------------------------------------- helpers
def _arr(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {x!r}")
    return a


def _out(a: np.ndarray):
    return float(a) if a.ndim == 0 else a


# --------------------------------------------------------------------------- v_ref(S)
@dataclass(frozen=True)
class Fourier:
    """A real Fourier series of period 1: ``a0 + sum_n cos_n cos(2 pi n S) + sin_n sin(2 pi n S)``."""

    a0: float
    cos: tuple
    sin: tuple

    def __post_init__(self) -> None:
        if len(self.cos) != len(self.sin):
            raise ValueError("Fourier.cos and Fourier.sin must have the same length")
        _arr([self.a0, *self.cos, *self.sin], "Fourier coefficients")

    @property
    def n_harmonics(self) -> int:
        return len(self.cos)

    def __call__(self, S, deriv: int = 0):
        S = _arr(S, "S")
        n = np.arange(1, self.n_harmonics + 1)
        w = 2 * np.pi * n
        ph = np.multiply.outer(S, w)  # (..., K)
        c, s = np.asarray(self.cos), np.asarray(self.sin)
        if deriv == 0:
            val = self.a0 + np.cos(ph) @ c + np.sin(ph) @ s
        elif deriv == 1:
            val = (-np.sin(ph) * w) @ c + (np.cos(ph) * w) @ s
        elif deriv == 2:
            val = (-np.cos(ph) * w**2) @ c + (-np.sin(ph) * w**2) @ s
        else:
            raise ValueError(f"deriv = {deriv!r} is invalid: must be 0, 1 or 2")
        return _out(np.asarray(val))

    def to_dict(self) -> dict:
        return {"period": 1.0, "a0": self.a0, "cos": list(self.cos), "sin": list(self.sin)}


DEFAULT_V_REF = Fourier(0.4, (0.0, -0.4), (0.0, 0.0))
"""Reasoned default before any fit: h = 1 gives two hand legs per product (S in [0, 0.5) to the
bin, [0.5, 1) back); speed 0 at both ends of a leg, peak 0.8 v_H_bar mid-leg: 0.8 sin^2(2 pi S)."""


def _check_range(f: Fourier, source: str) -> Fourier:
    grid = np.linspace(0.0, 1.0, 4097)
    v = f(grid)
    if v.min() < -1e-9 or v.max() > 1 + 1e-9:
        raise ValueError(f"v_ref coefficients from {source} leave [0, 1]: min {v.min():.4f}, max {v.max():.4f}")
    return f


@functools.lru_cache(maxsize=4)
def load_v_ref(path: str | None = None) -> Fourier:
    """The Fourier series of v_ref from ``assets/v_ref.json`` (cached; the default if absent)."""
    p = Path(path) if path is not None else V_REF_PATH
    if not p.exists():
        return DEFAULT_V_REF
    d = json.loads(p.read_text())
    if float(d.get("period", 1.0)) != 1.0:
        raise ValueError(f"{p}: period must be 1 (progress counts products)")
    return _check_range(Fourier(float(d["a0"]), tuple(d["cos"]), tuple(d["sin"])), str(p))


def v_ref(S):
    """Reference working speed ``v_ref(S)`` in [0, 1] of Section IV-C (normalised by v_H_bar).

    Vectorised, smooth (a finite Fourier series) and periodic with period 1 in progress S.
    """
    return load_v_ref()(S)


def v_ref_slope(S):
    """``d v_ref / dS``, for linearising v_ref(S_R) along a plan (the MPC's SCP step)."""
    return load_v_ref()(S, deriv=1)


# --------------------------------------------------------------------------- performances
def human_performance(S_R, S_H, v_h_along, v_ref_H, trust: TrustParams = DEFAULT.trust):
    """Human performance ``P_H(k+1)`` of eq. (21) from quantities at tick k.

    ``P_H_bar - w1 (S_R - S_H) H(S_R - S_H) - w2 |v_h_along / v_H_bar - v_ref_H|``, where
    ``v_h_along = i_h . v_h`` (m/s) is the hand speed along the current reference line and
    ``v_ref_H = v_ref(S_H)``. The Heaviside convention is H(0) = 0; it does not matter for the
    value, since (S_R - S_H) H(S_R - S_H) = max(S_R - S_H, 0) is continuous and 0 at S_R = S_H.
    Not clipped: P_H can drop below 0 when the robot leads by more than about one product.
    """
    S_R, S_H = _arr(S_R, "S_R"), _arr(S_H, "S_H")
    vh, vr = _arr(v_h_along, "v_h_along"), _arr(v_ref_H, "v_ref_H")
    gap = S_R - S_H
    lag = gap * np.heaviside(gap, 0.0)
    return _out(trust.P_H_bar - trust.w1 * lag - trust.w2 * np.abs(vh / trust.v_H_bar - vr))


def robot_performance(S_R, S_H, v, v_ref_R, trust: TrustParams = DEFAULT.trust, v_bar_R: float | None = None):
    """Robot performance ``P_R(k+1)`` of eq. (22) from quantities at tick k.

    ``P_R_bar - w3 |S_R - S_H| - w4 |v / v_bar_R - v_ref_R|`` with ``v_ref_R = v_ref(S_R)``;
    ``v_bar_R`` defaults to ``DEFAULT.mpc.v_bar_R`` (= 1, the paper's normalisation).
    """
    S_R, S_H = _arr(S_R, "S_R"), _arr(S_H, "S_H")
    v, vr = _arr(v, "v"), _arr(v_ref_R, "v_ref_R")
    vb = DEFAULT.mpc.v_bar_R if v_bar_R is None else float(v_bar_R)
    if not vb > 0:
        raise ValueError(f"v_bar_R = {v_bar_R!r} is invalid: must be > 0")
    return _out(trust.P_R_bar - trust.w3 * np.abs(S_R - S_H) - trust.w4 * np.abs(v / vb - vr))


def trust_step(T_prev, P_R_prev, P_H_prev, a, b, c):
    """Trust dynamics of eq. (20): ``T(k) = a T(k-1) + b P_R(k-1) + c P_H(k-1)`` (vectorised)."""
    T, PR, PH = _arr(T_prev, "T_prev"), _arr(P_R_prev, "P_R_prev"), _arr(P_H_prev, "P_H_prev")
    for name, val in (("a", a), ("b", b), ("c", c)):
        if not (isinstance(val, (int, float, np.floating, np.integer)) and math.isfinite(val)):
            raise ValueError(f"{name} = {val!r} is invalid: must be a finite number")
    return _out(a * T + b * PR + c * PH)


class TrustState:
    """The trust simulator of Fig. 8, run once per MPC tick.

    Holds ``T(k)``, ``P_R(k)``, ``P_H(k)`` and the running average ``T_avg`` of the last
    ``params.paths.avg_window`` trust values. Start: ``T(0) = params.trust.T0`` and maximal
    performances ``P(0) = P_bar`` (region A of Fig. 11 begins with both high).
    ``update`` takes the tick-k quantities (``v`` is the velocity commanded for tick k) and
    returns the new ``T(k+1)``.
    """

    def __init__(self, params: Params = DEFAULT, a: float | None = None, b: float | None = None,
                 c: float | None = None, T0: float | None = None) -> None:
        tp = params.trust
        self.params = params
        self.a = tp.a if a is None else float(a)
        self.b = tp.b if b is None else float(b)
        self.c = tp.c if c is None else float(c)
        if min(self.a, self.b, self.c) < 0 or not self.a < 1:
            raise ValueError(f"(a, b, c) = {(self.a, self.b, self.c)} is invalid: need a, b, c >= 0 and a < 1")
        self.T = tp.T0 if T0 is None else float(T0)
        self.P_R = tp.P_R_bar
        self.P_H = tp.P_H_bar
        self.k = 0
        self._window = collections.deque([self.T], maxlen=params.paths.avg_window)

    @property
    def T_avg(self) -> float:
        """Mean of the last ``avg_window`` trust values (Algorithm 2's T_avg)."""
        return float(np.mean(self._window))

    def update(self, S_R: float, S_H: float, v: float, v_h_along: float) -> float:
        T_next = trust_step(self.T, self.P_R, self.P_H, self.a, self.b, self.c)
        self.P_R = robot_performance(S_R, S_H, v, v_ref(S_R), self.params.trust, self.params.mpc.v_bar_R)
        self.P_H = human_performance(S_R, S_H, v_h_along, v_ref(S_H), self.params.trust)
        self.T = float(T_next)
        self.k += 1
        self._window.append(self.T)
        return self.T

    def snapshot(self) -> dict:
        return {"T": self.T, "P_R": self.P_R, "P_H": self.P_H, "T_avg": self.T_avg}
