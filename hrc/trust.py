"""Human-to-robot trust: performance models (21)–(22), trust dynamics (20), identification.

Progress ``S`` (``S_R`` of eq. (12) or ``S_H`` of eq. (14)) is counted in products: it grows by
exactly 1 per assembled product. Every product repeats the same motions, so the reference
working speed ``v_ref(S)`` is **periodic with period 1 in S**; it is stored as a short Fourier
series in ``hrc/assets/v_ref.json`` (loaded once) and refitted from two synthetic expert workers with
``python -m hrc fit-vref``.

Time indexing follows the paper: quantities measured at tick ``k`` give the performances
``P(k+1)`` (eqs. (21), (22)), and ``T(k+1) = a T(k) + b P_R(k) + c P_H(k)`` (eq. (20)).
"""
from __future__ import annotations

import collections
import functools
import importlib.resources
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _checks
from .params import DEFAULT, Params, TrustParams

V_REF_PATH = Path(str(importlib.resources.files("hrc") / "assets" / "v_ref.json"))
"""The shipped Fourier coefficients of v_ref(S) (package data, ``hrc/assets/v_ref.json``)."""


# --------------------------------------------------------------------------- helpers
def _arr(x, name: str) -> np.ndarray:
    if type(x) is float:                    # the fast path of the per-tick performances
        a = np.asarray(x)
    else:
        raw = np.asarray(x)
        if raw.dtype.kind not in "iuf":     # text, bools, None, dicts: not numbers
            raise ValueError(f"{name} = {x!r:.80} is invalid: must be real numbers, not {_checks.kind(x)}")
        a = np.asarray(raw, dtype=float)
    if not np.isfinite(a).all():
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
        _checks.number(self.a0, "Fourier.a0")
        for name in ("cos", "sin"):
            v = getattr(self, name)
            if not isinstance(v, tuple):
                raise ValueError(f"Fourier.{name} = {v!r:.80} is invalid: must be a tuple of numbers")
            for x in v:
                _checks.number(x, f"Fourier.{name}")
        if len(self.cos) != len(self.sin):
            raise ValueError("Fourier.cos and Fourier.sin must have the same length")

    @property
    def n_harmonics(self) -> int:
        return len(self.cos)

    def _arrays(self) -> tuple:
        """(w, cos, sin): the angular frequencies 2 pi n and the coefficients as arrays, built once
        (a per-call rebuild was half of an evaluation; issue 29)."""
        got = self.__dict__.get("_cached")
        if got is None:
            got = (2 * np.pi * np.arange(1, self.n_harmonics + 1), np.asarray(self.cos), np.asarray(self.sin))
            object.__setattr__(self, "_cached", got)          # frozen: the cache is no field
        return got

    def __call__(self, S, deriv: int = 0):
        if S.__class__ is float and S - S == 0.0:          # fast paths: a finite float, a finite float64 array
            S = np.asarray(S)
        elif not (S.__class__ is np.ndarray and S.dtype == np.float64 and np.isfinite(S).all()):
            S = _arr(S, "S")
        w, c, s = self._arrays()
        ph = np.multiply.outer(S, w)  # (..., K)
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
    """The Fourier series of v_ref from ``hrc/assets/v_ref.json`` (cached; the built-in default if
    that asset is absent). A ``path`` given explicitly must name an existing file."""
    if path is not None and (not isinstance(path, (str, Path)) or not str(path).strip()):
        raise ValueError(f"path = {path!r} is invalid: must be a file path (or None for the shipped asset)")
    p = Path(path) if path is not None else V_REF_PATH
    if not p.exists():
        if path is not None:
            raise ValueError(f"path = {str(path)!r} is invalid: no such file (a v_ref JSON from hrc fit-vref)")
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


MAX_EXPERT_PRODUCTS = 100
"""The most products :func:`expert_samples` simulates per expert."""


def expert_samples(params: Params = DEFAULT, seed: int = 0, n_products: int = 6, dt: float | None = None):
    """Progress and speed of the two synthetic experts (``hrc.human.experts``) doing the task alone.

    The context delivers the robot's parts on time (the hand never waits). Per 100 Hz tick:
    ``S_H`` of eq. (14), ``v_along = i_h . dp_h/dt`` on the current reference line (m/s) and the
    progress increment ``dS`` (the fit's weight). Returns a DataFrame (expert, t, S_H, v_along, dS).
    """
    import dataclasses

    import pandas as pd

    from .human import Human, HumanContext, experts
    from .progress import human_progress

    params = _checks.params(params)
    seed = _checks.seed(seed)
    n_products = _checks.count(n_products, "n_products", 1, MAX_EXPERT_PRODUCTS,
                               f"MAX_EXPERT_PRODUCTS = {MAX_EXPERT_PRODUCTS} (each expert is simulated tick by tick)")
    dt = params.control.Ts_clik if dt is None else _checks.number(
        dt, "dt", "must be a time step in (0, 0.1] s", lambda x: 0 < x <= 0.1)
    p = dataclasses.replace(params, task=dataclasses.replace(params.task, N_p=int(n_products)))
    rows = []
    for j, (ex, ss) in enumerate(zip(experts(p), np.random.SeedSequence(seed).spawn(2))):
        hand = Human(ex, p, np.random.default_rng(ss))
        t, prev = 0.0, hand.position.copy()
        S_prev = human_progress(prev, *hand.line, hand.c_h, p.task.h)
        while not hand.done and t < 600.0:
            p0, pf = hand.line
            i_h = (pf - p0) / np.linalg.norm(pf - p0)
            ctx = HumanContext(t, p.task.r * (hand.products_done + 1), None, "happy")
            ph = hand.step(dt, ctx)
            t += dt
            S = human_progress(ph, *hand.line, hand.c_h, p.task.h)
            rows.append((j, t, S, float(i_h @ (ph - prev)) / dt, S - S_prev))
            prev, S_prev = ph, S
    return pd.DataFrame(rows, columns=["expert", "t", "S_H", "v_along", "dS"])


def fit_v_ref(S, v, weights=None, n_harmonics: int = 6, margin: float = 0.0) -> Fourier:
    """Least-squares Fourier series of period 1 through samples ``v(S)`` with ``0 <= v_ref <= 1``.

    ``v`` is normalised speed (``v_along / v_H_bar``); ``weights`` (e.g. the progress increment
    dS of each sample) make it a fit *in progress*, not in time, so dwells count once. The bounds
    are imposed on a 1024-point grid of one period (cvxpy, Clarabel); ``margin`` tightens them.
    """
    import cvxpy as cp

    n_harmonics = _checks.integer(n_harmonics, "n_harmonics", 1)
    if n_harmonics > 50:
        raise ValueError(f"n_harmonics = {n_harmonics!r} is invalid: at most 50 (v_ref is smooth)")
    margin = _checks.number(margin, "margin", "must lie in [0, 0.5) (the bounds are [margin, 1 - margin])",
                            lambda m: 0 <= m < 0.5)
    S, v = _arr(S, "S").ravel(), _arr(v, "v").ravel()
    w = np.ones_like(S) if weights is None else np.abs(_arr(weights, "weights")).ravel()
    if not (S.shape == v.shape == w.shape) or S.size < 2 * n_harmonics + 1:
        raise ValueError(f"S, v, weights have lengths {S.size}, {v.size}, {w.size}: they must have one equal length "
                         f">= 2 n_harmonics + 1 = {2 * n_harmonics + 1}")

    def basis(x):
        n = np.arange(1, n_harmonics + 1)
        ph = np.multiply.outer(x, 2 * np.pi * n)
        return np.column_stack([np.ones_like(x), np.cos(ph), np.sin(ph)])

    A, G = basis(S % 1.0) * np.sqrt(w)[:, None], basis(np.linspace(0, 1, 1024, endpoint=False))
    theta = cp.Variable(A.shape[1])
    prob = cp.Problem(cp.Minimize(cp.sum_squares(A @ theta - np.sqrt(w) * v)),
                      [G @ theta >= margin, G @ theta <= 1 - margin])
    prob.solve(solver=cp.CLARABEL)
    if theta.value is None:
        raise ValueError(f"v_ref fit failed: {prob.status}")
    th = theta.value
    return _check_range(Fourier(float(th[0]), tuple(map(float, th[1:n_harmonics + 1])),
                                tuple(map(float, th[n_harmonics + 1:]))), "fit_v_ref")


def refit_v_ref_asset(path: str | Path | None = None, params: Params = DEFAULT, seed: int = 0,
                      n_products: int = 6, n_harmonics: int = 6) -> dict:
    """Refit v_ref from the experts and write ``hrc/assets/v_ref.json`` (``python -m hrc fit-vref``)."""
    params = _checks.params(params)
    n_harmonics = _checks.integer(n_harmonics, "n_harmonics", 1)
    if path is not None and not isinstance(path, (str, Path)) or path == "":
        raise ValueError(f"path = {path!r} is invalid: must be a file path (or None for the shipped asset)")
    d = expert_samples(params, seed, n_products)
    x, y = d.S_H.to_numpy(), d.v_along.to_numpy() / params.trust.v_H_bar
    f = fit_v_ref(x, y, d.dS.to_numpy(), n_harmonics, margin=1e-3)
    w = np.abs(d.dS.to_numpy())
    rmse = float(np.sqrt(np.sum(w * (f(x) - y) ** 2) / np.sum(w)))
    # floor: spread of the samples around their own mean in 100 progress bins (expert disagreement)
    b = np.minimum((x % 1.0 * 100).astype(int), 99)
    sw = np.bincount(b, w, 100)
    mu = np.bincount(b, w * y, 100) / np.where(sw > 0, sw, 1.0)
    floor = float(np.sqrt(np.sum(w * (y - mu[b]) ** 2) / np.sum(w)))
    out = {**f.to_dict(), "source": f"fit_v_ref on hrc.human.experts(), seed {seed}, {n_products} products each",
           "n_samples": int(len(d)), "n_harmonics": n_harmonics, "rmse_in_progress": rmse,
           "rmse_floor_binned": floor, "v_H_bar": params.trust.v_H_bar}
    p = Path(path) if path is not None else V_REF_PATH
    p.write_text(json.dumps(out, indent=2) + "\n")
    load_v_ref.cache_clear()
    return out


# --------------------------------------------------------------------------- performances
def human_performance(S_R, S_H, v_h_along, v_ref_H, trust: TrustParams = DEFAULT.trust):
    """Human performance ``P_H(k+1)`` of eq. (21) from quantities at tick k.

    ``P_H_bar - w1 (S_R - S_H) H(S_R - S_H) - w2 |v_h_along / v_H_bar - v_ref_H|``, where
    ``v_h_along = i_h . v_h`` (m/s) is the hand speed along the current reference line and
    ``v_ref_H = v_ref(S_H)``. The Heaviside convention is H(0) = 0; it does not matter for the
    value, since (S_R - S_H) H(S_R - S_H) = max(S_R - S_H, 0) is continuous and 0 at S_R = S_H.
    Not clipped: P_H can drop below 0 when the robot leads far enough (with w1 = w2 = 0.5: by
    2 products at the reference speed, by less when the speeds differ).
    """
    _trust_params(trust)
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
    _trust_params(trust)
    S_R, S_H = _arr(S_R, "S_R"), _arr(S_H, "S_H")
    v, vr = _arr(v, "v"), _arr(v_ref_R, "v_ref_R")
    vb = DEFAULT.mpc.v_bar_R if v_bar_R is None else _checks.positive(v_bar_R, "v_bar_R")
    return _out(trust.P_R_bar - trust.w3 * np.abs(S_R - S_H) - trust.w4 * np.abs(v / vb - vr))


def trust_step(T_prev, P_R_prev, P_H_prev, a, b, c):
    """Trust dynamics of eq. (20): ``T(k) = a T(k-1) + b P_R(k-1) + c P_H(k-1)`` (vectorised).

    The bare formula: a, b, c >= 0 and a < 1 as :func:`check_abc`, but a + b + c > 1 is allowed
    here, so that one can watch what it does (chapter 06: trust leaves [0, 1]); the model's
    simulators (:class:`TrustState`, :func:`simulate_reports`, a trial's ``trust_coeffs``) refuse it."""
    T, PR, PH = _arr(T_prev, "T_prev"), _arr(P_R_prev, "P_R_prev"), _arr(P_H_prev, "P_H_prev")
    a, b, c = check_abc(a, b, c, sum_at_most_one=False)
    return _out(a * T + b * PR + c * PH)


ABC_TOL = 1e-9
"""Round-off allowed in a + b + c <= 1."""


def check_abc(a, b, c, sum_at_most_one: bool = True) -> tuple[float, float, float]:
    """The trust coefficients of eq. (20) as floats, in the model's domain: finite real numbers
    (not bools or strings) with a, b, c >= 0, a < 1 and a + b + c <= 1 (so that trust stays in
    [0, 1] whenever the performances do; ``sum_at_most_one=False`` drops that last rule)."""
    a = _checks.number(a, "a", "must be a finite number with 0 <= a < 1", lambda x: 0 <= x < 1)
    b = _checks.nonnegative(b, "b")
    c = _checks.nonnegative(c, "c")
    if sum_at_most_one and a + b + c > 1 + ABC_TOL:
        raise ValueError(f"(a, b, c) = {(a, b, c)} is invalid: a + b + c = {a + b + c:.6g} must be <= 1 so that "
                         "eq. (20) keeps trust in [0, 1]")
    return a, b, c


def _trust_params(trust) -> TrustParams:
    if not isinstance(trust, TrustParams):
        hint = " (pass params.trust)" if isinstance(trust, Params) else ""
        raise ValueError(f"trust = {trust!r:.80} is invalid: must be an hrc.params.TrustParams{hint}")
    return trust


def check_coeffs(coeffs, name: str = "trust_coeffs") -> tuple[float, float, float]:
    """Three trust coefficients ``(a, b, c)`` (a tuple, list or array of exactly three), checked by :func:`check_abc`."""
    if coeffs is None or isinstance(coeffs, (str, bytes, dict)) or not hasattr(coeffs, "__len__") or len(coeffs) != 3:
        raise ValueError(f"{name} = {coeffs!r} is invalid: must be three numbers (a, b, c)")
    return check_abc(*coeffs)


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
        if not isinstance(params, Params):
            raise ValueError(f"params = {params!r:.80} is invalid: must be an hrc.params.Params")
        tp = params.trust
        self.params = params
        self.a, self.b, self.c = check_abc(tp.a if a is None else a, tp.b if b is None else b, tp.c if c is None else c)
        self.T = tp.T0 if T0 is None else _checks.in_range(T0, "T0", 0, 1, "trust")
        self.P_R = tp.P_R_bar
        self.P_H = tp.P_H_bar
        self.k = 0
        self._window = collections.deque([self.T], maxlen=params.paths.avg_window)
        self._T_avg = None

    @property
    def T_avg(self) -> float:
        """Mean of the last ``avg_window`` trust values (Algorithm 2's T_avg), kept since the last update."""
        if self._T_avg is None:
            self._T_avg = float(np.mean(self._window))
        return self._T_avg

    def update(self, S_R: float, S_H: float, v: float, v_h_along: float, hold_P_R: bool = False) -> float:
        """Advance one tick; ``hold_P_R=True`` keeps P_R while the gripper only picks or places
        (the paper's Fig. 11: P_R does not change at the pick-and-place locations)."""
        for name, x in (("S_R", S_R), ("S_H", S_H), ("v", v), ("v_h_along", v_h_along)):
            if type(x) is not float or x != x or x in (math.inf, -math.inf):
                _checks.number(x, name)
        T_next = trust_step(self.T, self.P_R, self.P_H, self.a, self.b, self.c)
        if not hold_P_R:
            self.P_R = robot_performance(S_R, S_H, v, v_ref(S_R), self.params.trust, self.params.mpc.v_bar_R)
        self.P_H = human_performance(S_R, S_H, v_h_along, v_ref(S_H), self.params.trust)
        self.T = float(T_next)
        self.k += 1
        self._window.append(self.T)
        self._T_avg = None
        return self.T

    def snapshot(self) -> dict:
        return {"T": self.T, "P_R": self.P_R, "P_H": self.P_H, "T_avg": self.T_avg}


# --------------------------------------------------------------------------- identification
REPORT_SCALE = (0, 100)
"""Default per-product trust report: an integer on a 0–100 slider, mapped to [0, 1] by x/100.
A 1–7 Likert answer ``(1, 7)`` maps by (x - 1)/6 and is much coarser (see chapter 06)."""


def _scale(scale) -> tuple[float, float]:
    if not (isinstance(scale, tuple) and len(scale) == 2 and all(np.isfinite(scale)) and scale[1] > scale[0]):
        raise ValueError(f"scale = {scale!r} is invalid: need (lo, hi), finite, with hi > lo")
    return float(scale[0]), float(scale[1])


def report_to_unit(report, scale: tuple = REPORT_SCALE):
    """Map a report on the integer scale ``(lo, hi)`` to [0, 1]: ``(x - lo) / (hi - lo)``."""
    lo, hi = _scale(scale)
    r = _arr(report, "report")
    if np.any((r < lo) | (r > hi)):
        raise ValueError(f"report = {report!r} is invalid: must lie on the scale [{lo:g}, {hi:g}]")
    return _out((r - lo) / (hi - lo))


def unit_to_report(T, scale: tuple = REPORT_SCALE):
    """Round a trust in [0, 1] to the nearest integer of ``scale`` (clipped to its ends)."""
    lo, hi = _scale(scale)
    return _out(np.clip(np.rint(lo + _arr(T, "T") * (hi - lo)), lo, hi))


def _abc(participant) -> tuple[float, float, float]:
    if all(hasattr(participant, k) for k in "abc"):
        return check_abc(participant.a, participant.b, participant.c)
    return check_coeffs(participant, "participant")


MAX_TRIALS = 10_000
"""The longest training block :func:`simulate_reports` simulates (a real one has tens of products)."""
MAX_REPS = 10_000
"""The most repetitions :func:`identification_error` runs per block length."""


def _check_n_trials(n, name: str) -> int:
    return _checks.count(n, name, 2, MAX_TRIALS, f"MAX_TRIALS = {MAX_TRIALS} products per training block")


def _check_n_trials_list(n_trials_list) -> list[int]:
    if isinstance(n_trials_list, (str, bytes, dict)) or not hasattr(n_trials_list, "__iter__"):
        raise ValueError(f"n_trials_list = {n_trials_list!r:.80} is invalid: must be a list of block lengths")
    out = [_check_n_trials(n, "n_trials_list") for n in n_trials_list]
    if not out:
        raise ValueError("n_trials_list = [] is invalid: must hold at least one block length")
    return out


def _performances(x, name: str, n: int) -> np.ndarray:
    arr = _arr(x, name)
    if arr.shape != (n,):
        raise ValueError(f"{name} has shape {arr.shape}: expected ({n},), one mean performance per product")
    if np.any((arr < 0) | (arr > 1)):
        raise ValueError(f"{name} is invalid: mean performances must lie in [0, 1], got [{arr.min():g}, {arr.max():g}]")
    return arr


def simulate_reports(participant, n_trials: int, rng: np.random.Generator, P_R_mean=None, P_H_mean=None,
                     T0: float | None = None, noise: float | None = None, scale: tuple = REPORT_SCALE,
                     params: Params = DEFAULT):
    """A training block of ``n_trials`` products and the trust reported after each (Section IV-C).

    ``participant`` is an object with true ``a, b, c`` (``hrc.human.Participant``) or a tuple.
    Per-product mean performances are given, or drawn ``P_R ~ U(0.3, 1)``, ``P_H ~ U(0.4, 1)``
    (during training the robot's speed and path are varied, so performances vary and a, b, c are
    identifiable). The latent trust follows eq. (20) per product with an equation error
    ``N(0, noise^2)`` (trust drifts between reports; ``noise`` defaults to the participant's
    ``trust_noise``, else 0.03), starting at ``T0`` (``params.trust.T0``);
    the report is the latent trust rounded onto the integer ``scale``. Returns a DataFrame with
    columns trial, P_R, P_H, T_true, report, T_report (the report mapped to [0, 1]).
    """
    import pandas as pd

    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r:.80} is invalid: must be a numpy.random.Generator")
    n_trials = _check_n_trials(n_trials, "n_trials")
    params = _checks.params(params)
    _scale(scale)
    noise = _checks.nonnegative(getattr(participant, "trust_noise", 0.03) if noise is None else noise, "noise")
    a, b, c = _abc(participant)
    T0 = params.trust.T0 if T0 is None else _checks.in_range(T0, "T0", 0, 1, "trust")
    PR = rng.uniform(0.3, 1.0, n_trials) if P_R_mean is None else _performances(P_R_mean, "P_R_mean", n_trials)
    PH = rng.uniform(0.4, 1.0, n_trials) if P_H_mean is None else _performances(P_H_mean, "P_H_mean", n_trials)
    w = rng.normal(0.0, noise, n_trials)
    T = np.empty(n_trials)
    T[0] = T0 + w[0]
    for j in range(1, n_trials):
        T[j] = trust_step(T[j - 1], PR[j - 1], PH[j - 1], a, b, c) + w[j]
    rep = unit_to_report(T, scale)
    return pd.DataFrame({"trial": np.arange(1, n_trials + 1), "P_R": PR, "P_H": PH, "T_true": T,
                         "report": rep, "T_report": report_to_unit(rep, scale)})


METHODS = ("ols", "arx", "constrained")
"""The identification methods of :func:`identify`."""


@dataclass(frozen=True)
class TrustFit:
    """Identified coefficients of eq. (20) for one participant."""

    a: float
    b: float
    c: float
    method: str
    n_trials: int
    resid_std: float

    def __post_init__(self) -> None:
        for name in ("a", "b", "c"):
            _checks.number(getattr(self, name), f"TrustFit.{name}")
        _checks.choice(self.method, "TrustFit.method", METHODS)
        _checks.integer(self.n_trials, "TrustFit.n_trials", 4)
        _checks.nonnegative(self.resid_std, "TrustFit.resid_std")

    @property
    def abc(self) -> tuple[float, float, float]:
        return (self.a, self.b, self.c)


def _design(reports, P_R_mean, P_H_mean, lag: int = 1):
    T, PR, PH = _arr(reports, "reports"), _arr(P_R_mean, "P_R_mean"), _arr(P_H_mean, "P_H_mean")
    if T.ndim != 1 or T.shape != PR.shape or T.shape != PH.shape:
        raise ValueError(f"reports, P_R_mean and P_H_mean have shapes {T.shape}, {PR.shape}, {PH.shape}: they must "
                         "be 1-D and of the same length")
    if T.size < 4:
        raise ValueError(f"reports has {T.size} values: need >= 4 (3 unknowns, one lag)")
    if lag == 0:    # the report after product j is driven by product j's own performances
        return T, PR, PH, np.column_stack([T[:-1], PR[1:], PH[1:]]), T[1:]
    return T, PR, PH, np.column_stack([T[:-1], PR[:-1], PH[:-1]]), T[1:]


def _domain_least_squares(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """min |X θ - y|^2 s.t. θ >= 0, sum θ <= 1, θ_a <= 1 - 1e-6 (cvxpy, Clarabel)."""
    import cvxpy as cp

    th = cp.Variable(3)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(X @ th - y)), [th >= 0, cp.sum(th) <= 1, th[0] <= 1 - 1e-6])
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    if th.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        raise ValueError(f"the constrained trust fit failed: {prob.status}")
    # snap the solver's round-off (~1e-10) onto the bounds it reached
    theta = np.asarray(th.value, dtype=float)
    theta[theta < 1e-9] = 0.0
    theta[0] = min(theta[0], 1 - 1e-6)
    total = theta.sum()
    return theta / total if total > 1.0 else theta


REPORT_SLACK = 0.5
""":func:`identify` takes trust in [0, 1] with this much room either side (a latent trust with
noise strays a little outside); anything beyond is a report on its own scale, e.g. 0-100."""


def identify(reports, P_R_mean, P_H_mean, method: str = "ols", lag: int = 1) -> TrustFit:
    """Fit a, b, c of eq. (20) to per-product reports (in [0, 1]) and mean performances.

    The regression is ``T_j = a T_{j-1} + b P_R,j-1 + c P_H,j-1 + e_j``, no intercept, j >= 2
    (``lag=1``, the convention of :func:`simulate_reports`); with ``lag=0`` it is
    ``T_j = a T_{j-1} + b P_R,j + c P_H,j + e_j``: the trust reported after product j is driven by
    that product's mean performances (the simulated training block, :func:`report_trust`):
    - ``"ols"``: ordinary least squares (``numpy.linalg.lstsq``);
    - ``"arx"``: statsmodels ``AutoReg(T, lags=1, trend="n", exog=lagged P)``, an ARX model
      fitted by conditional maximum likelihood, i.e. OLS given the first report: it agrees with
      ``"ols"`` to rounding. (SARIMAX would instead fit a regression with AR *errors* by exact
      likelihood, a different model, so it is not used.)
    - ``"constrained"``: least squares inside the model's domain, a, b, c >= 0 and
      a + b + c <= 1 (with a <= 1 - 1e-6): trust stays in [0, 1] whenever the performances do,
      and is stable and monotone in them. A convex QP, solved with cvxpy and Clarabel.
    """
    _checks.choice(method, "method", METHODS)
    lag = _checks.choice(lag, "lag", (0, 1))
    T, PR, PH, X, y = _design(reports, P_R_mean, P_H_mean, lag)
    if T.max() > 1 + REPORT_SLACK or T.min() < -REPORT_SLACK:
        raise ValueError(f"reports are invalid: they span [{T.min():g}, {T.max():g}], not trust in [0, 1] "
                         f"(give or take {REPORT_SLACK} of noise); reports on a slider or a Likert scale "
                         "must be mapped first: hrc.trust.report_to_unit(report, scale=(0, 100))")
    if method in ("ols", "arx", "constrained") and np.linalg.matrix_rank(X) < 3:
        raise ValueError("a, b, c are not identifiable from these data: the lagged reports and performances "
                         "are collinear (constant, or one a multiple of another); the training block needs "
                         "products whose performances differ")
    if method == "ols":
        theta = np.linalg.lstsq(X, y, rcond=None)[0]
    elif method == "arx":
        from statsmodels.tsa.ar_model import AutoReg

        exog = (np.column_stack([PR, PH]) if lag == 0       # row 0 is dropped
                else np.column_stack([np.r_[PR[0], PR[:-1]], np.r_[PH[0], PH[:-1]]]))
        res = AutoReg(T, lags=1, trend="n", exog=exog).fit()
        theta = np.asarray(res.params)  # order: lag 1, exog 1, exog 2
    elif method == "constrained":
        theta = _domain_least_squares(X, y)
    else:
        raise ValueError(f"method = {method!r} is invalid: must be 'ols', 'arx' or 'constrained'")
    resid = y - X @ theta
    return TrustFit(float(theta[0]), float(theta[1]), float(theta[2]), method, int(T.size),
                    float(np.sqrt(resid @ resid / max(y.size - 3, 1))))


T_MIN_QUANTILE = 0.1
"""Quantile of the training block's steady-state trust that sets a participant's T_min (chosen)."""


def individual_T_min(abc, P_R_train, P_H_train, params: Params = DEFAULT, q: float = T_MIN_QUANTILE) -> float:
    """T_min of eq. (23) for one participant, from their training block (Section IV-C).

    With the identified (a, b, c), each training product's performances give the trust the
    participant would settle at if the robot kept behaving so: T*_j = (b P_R,j + c P_H,j)/(1 - a)
    (eq. (20) in steady state). The rule (chosen; the paper sets T_min per individual from task
    specifications and preferences, without a formula): T_min is the ``q`` quantile of the T*_j,
    the trust of the worst tenth of the behaviours the participant accepted in training, capped
    at the population default ``params.mpc.T_min``. It lies below the trust the participant can
    reach, so the constraint is feasible for every participant.
    """
    a, b, c = check_coeffs(abc, "abc")
    q = _checks.probability(q, "q")
    params = _checks.params(params)
    PR, PH = _arr(P_R_train, "P_R_train"), _arr(P_H_train, "P_H_train")
    if PR.ndim != 1 or PR.shape != PH.shape or PR.size < 1:
        raise ValueError("P_R_train and P_H_train must be 1-D, non-empty and of the same length")
    steady = (b * PR + c * PH) / (1.0 - a)
    return float(min(np.quantile(steady, q), params.mpc.T_min))


# --------------------------------------------------------------------------- the training block, in the cell
def product_performance(log, h: int = DEFAULT.task.h):
    """Each finished product's mean robot and human performance from a trial's log (Section IV-C:
    "the average value of performances during that trial", one trial being one product).

    Product j (1-based) ends at the first tick where the worker has travelled ``2 h j`` reference
    lines (``c_h``, eq. (14)) and reaches out for the next face plate (``human_phase`` reach_out,
    or done), or has already arrived at the bin again (``c_h >= 2 h j + 1``): that tick is the
    first of product j + 1. Product 1 begins at the first tick. ``P_R`` and ``P_H`` are the log's
    columns (eqs. (21), (22), held between MPC ticks), so the mean over the product's 100 Hz rows
    is their time average. Products not finished in the log are left out. Returns a DataFrame
    with columns product, t_end, n_ticks, P_R, P_H.
    """
    import pandas as pd

    if not isinstance(log, pd.DataFrame) or not {"t", "c_h", "human_phase", "P_R", "P_H"} <= set(log.columns):
        raise ValueError(f"log = {log!r:.60} is invalid: must be a trial log (a DataFrame with t, c_h, human_phase, "
                         "P_R, P_H: hrc.trial.loop.TrialResult.log)")
    h = _checks.integer(h, "h", 1)
    c_h = log["c_h"].to_numpy()
    reaching = log["human_phase"].isin(("reach_out", "done")).to_numpy()
    PR, PH, t = (log[k].to_numpy(dtype=float) for k in ("P_R", "P_H", "t"))
    rows, start, j = [], 0, 1
    while True:
        lines = 2 * h * j
        ends = np.flatnonzero(((c_h >= lines) & reaching) | (c_h >= lines + 1))
        ends = ends[ends > start]
        if ends.size == 0:
            break
        end = int(ends[0])
        rows.append({"product": j, "t_end": float(t[end]), "n_ticks": end - start,
                     "P_R": float(PR[start:end].mean()), "P_H": float(PH[start:end].mean())})
        start, j = end, j + 1
    return pd.DataFrame(rows, columns=["product", "t_end", "n_ticks", "P_R", "P_H"])


def report_trust(participant, P_R, P_H, rng: np.random.Generator, T0: float | None = None,
                 noise: float | None = None, scale: tuple = REPORT_SCALE, params: Params = DEFAULT):
    """The trust a participant reports after each training product (Section IV-C).

    The participant's latent trust follows their TRUE eq. (20) once per product, driven by that
    product's mean performances: ``T_j = a T_{j-1} + b P_R,j + c P_H,j`` from ``T_0 = T0``
    (``params.trust.T0``, the trust they bring); the report is ``T_j`` plus report noise
    ``N(0, noise^2)`` (``noise`` defaults to the participant's ``trust_noise``), rounded onto the
    integer ``scale`` (0-100 by default, :func:`unit_to_report`). Returns a DataFrame with columns
    product, P_R, P_H, T_true, report, T_report (the report mapped back to [0, 1]).
    """
    import pandas as pd

    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r:.80} is invalid: must be a numpy.random.Generator")
    params = _checks.params(params)
    _scale(scale)
    PR, PH = _arr(P_R, "P_R"), _arr(P_H, "P_H")
    if PR.ndim != 1 or PR.shape != PH.shape or PR.size < 1:
        raise ValueError(f"P_R and P_H have shapes {PR.shape}, {PH.shape}: must be 1-D, non-empty, of one length")
    noise = _checks.nonnegative(getattr(participant, "trust_noise", 0.03) if noise is None else noise, "noise")
    a, b, c = _abc(participant)
    T_prev = params.trust.T0 if T0 is None else _checks.in_range(T0, "T0", 0, 1, "trust")
    T = np.empty(PR.size)
    for j in range(PR.size):
        T[j] = T_prev = a * T_prev + b * PR[j] + c * PH[j]
    rep = unit_to_report(T + rng.normal(0.0, noise, PR.size), scale)
    return pd.DataFrame({"product": np.arange(1, PR.size + 1), "P_R": PR, "P_H": PH, "T_true": T,
                         "report": rep, "T_report": report_to_unit(rep, scale)})


T_MIN_REPORT_QUANTILE = 0.25
"""Quantile of a participant's reports on the nominal training products that sets their T_min
(chosen: the lower quartile, a robust low statistic of 8-10 reports; see :func:`T_min_from_reports`)."""


def T_min_from_reports(T_report, nominal=None, q: float = T_MIN_REPORT_QUANTILE, T_bar: float = DEFAULT.mpc.T_bar) -> float:
    """T_min of eq. (23) for one participant from their own training reports (Section IV-C: "based
    on task specifications and individual preferences").

    The rule (chosen, fixed before any study was run): the ``q`` quantile (lower quartile) of the
    trust the participant reported (on [0, 1]) after the training products on which the robot ran
    its normal controller (``nominal``, a boolean mask; all products when None). It is the trust
    the participant reported in the worse quarter of ordinary collaboration, which they went on
    working with: the robot should not take them lower. It is a statement on the participant's
    own scale, so it sits where their closed-loop trust lives. Clipped to ``[0, T_bar)``.
    """
    T = _arr(T_report, "T_report")
    if T.ndim != 1 or T.size < 1:
        raise ValueError(f"T_report has shape {T.shape}: must be 1-D and non-empty (one report per product)")
    if nominal is not None:
        m = np.asarray(nominal)
        if m.dtype != bool or m.shape != T.shape:
            raise ValueError(f"nominal = {nominal!r:.60} is invalid: must be a boolean mask of T_report's length")
        if not m.any():
            raise ValueError("nominal selects no product: the rule needs at least one report on a nominal product")
        T = T[m]
    q = _checks.probability(q, "q")
    T_bar = _checks.number(T_bar, "T_bar", "must lie in (0, 1]", lambda x: 0 < x <= 1)
    return float(np.clip(np.quantile(T, q), 0.0, T_bar - 1e-6))


def fit_profile(reports, P_R_mean, P_H_mean, a_grid, lag: int = 0):
    """The constrained fit of :func:`identify` with ``a`` held at each value of ``a_grid``: for each
    ``a``, least squares over ``b, c >= 0`` with ``b + c <= 1 - a`` (cvxpy, Clarabel). Returns a
    DataFrame a, b, c, rss, steady (``(b + c) / (1 - a)``, the trust of perfect performances):
    a flat ``rss`` over ``a`` is the excitation problem (the data do not tell the coefficients apart)."""
    import cvxpy as cp
    import pandas as pd

    T, PR, PH, X, y = _design(reports, P_R_mean, P_H_mean, _checks.choice(lag, "lag", (0, 1)))
    grid = _arr(a_grid, "a_grid").ravel()
    if grid.size < 1 or np.any((grid < 0) | (grid >= 1)):
        raise ValueError("a_grid must hold values in [0, 1)")
    th = cp.Variable(2)
    a_par = cp.Parameter(nonneg=True)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(X[:, 1:] @ th - (y - a_par * X[:, 0]))),
                      [th >= 0, cp.sum(th) <= 1 - a_par])
    rows = []
    for a in grid:
        a_par.value = float(a)
        prob.solve(solver=cp.CLARABEL)
        b, c = np.maximum(np.asarray(th.value, dtype=float), 0.0)
        r = y - a * X[:, 0] - X[:, 1:] @ np.array([b, c])
        rows.append({"a": float(a), "b": float(b), "c": float(c), "rss": float(r @ r),
                     "steady": float((b + c) / (1 - a))})
    return pd.DataFrame(rows)


def population_recovery(participants, n_trials_list, seed: int = 0, method: str = "constrained",
                        params: Params = DEFAULT):
    """Median over ``participants`` of |estimate - truth| of a, b, c after one training block of
    each length in ``n_trials_list`` (each participant and length its own stream of ``seed``).
    Also the share of fits with b or c at 0, and the median of b and c themselves for scale."""
    import pandas as pd

    if isinstance(participants, (str, bytes, dict)) or not hasattr(participants, "__iter__"):
        raise ValueError(f"participants = {participants!r:.80} is invalid: must be a list of participants")
    people = list(participants)
    if not people:
        raise ValueError("participants = [] is invalid: need at least one participant")
    for p in people:
        _abc(p)
    n_trials_list = _check_n_trials_list(n_trials_list)
    _checks.choice(method, "method", METHODS)
    params = _checks.params(params)
    rows = []
    seed = _checks.seed(seed, "seed")
    for n, ss_n in zip(n_trials_list, np.random.SeedSequence(seed).spawn(len(n_trials_list))):
        err, zero = [], 0
        for p, ss in zip(people, ss_n.spawn(len(people))):
            d = simulate_reports(p, int(n), np.random.default_rng(ss), params=params)
            est = np.array(identify(d.T_report, d.P_R, d.P_H, method).abc)
            err.append(np.abs(est - np.array(_abc(p))))
            zero += bool(min(est[1], est[2]) <= 1e-9)
        med = np.median(np.array(err), axis=0)
        rows.append({"n_trials": int(n), "median_err_a": med[0], "median_err_b": med[1], "median_err_c": med[2],
                     "share_b_or_c_zero": zero / len(people)})
    out = pd.DataFrame(rows)
    out.attrs["median_b"] = float(np.median([_abc(p)[1] for p in people]))
    out.attrs["median_c"] = float(np.median([_abc(p)[2] for p in people]))
    return out


def identification_error(participant, n_trials_list, n_rep: int, rng: np.random.Generator,
                         method: str = "ols", **kw):
    """Mean |estimate - truth| of a, b, c over ``n_rep`` synthetic training blocks per length, and
    ``err_max_median``: the median over blocks of the worst of the three errors."""
    import pandas as pd

    truth = np.array(_abc(participant))
    n_trials_list = _check_n_trials_list(n_trials_list)
    n_rep = _checks.count(n_rep, "n_rep", 1, MAX_REPS, f"MAX_REPS = {MAX_REPS} blocks per length")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r:.80} is invalid: must be a numpy.random.Generator")
    _checks.choice(method, "method", METHODS)
    rows = []
    for n in n_trials_list:
        err = []
        for _ in range(n_rep):
            d = simulate_reports(participant, int(n), rng, **kw)
            err.append(np.abs(np.array(identify(d.T_report, d.P_R, d.P_H, method).abc) - truth))
        err = np.array(err)
        rows.append({"n_trials": int(n), "err_a": err[:, 0].mean(), "err_b": err[:, 1].mean(),
                     "err_c": err[:, 2].mean(), "err_max_median": float(np.median(err.max(axis=1)))})
    return pd.DataFrame(rows)

