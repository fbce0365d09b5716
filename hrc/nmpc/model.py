"""The MPCs' model of the future: the gains of eq. (13) and the rollout of eqs. (13), (20)–(22).

Both controllers of :mod:`hrc.nmpc.problems` predict with what is here, and so do the nonlinear reference
solves of :mod:`hrc.nmpc.reference`.  The robot model, eq. (13), is written with a per-step gain
``g(k) >= 0``::

    S_R(k+1) = S_R(k) + g(k) v(k),   g(k) = Ts v_phys / (2 r l_i)   while the robot moves,
                                      g(k) = 0                       while it picks or places.

(the path is parametrised by arc length, so ``||p'(s)|| = 1``, and the physical speed behind
``v = 1`` is ``params.control.v_phys``).  :func:`gain_vector` fills ``g`` for the usual case
(finish the current path at full speed, pause, start the next path).  :func:`trust_rollout`
simulates the trust model of eq. (23) for a plan exactly as the trust simulator
(:class:`hrc.trust.TrustState`) does, P_R held where g = 0; :func:`trust_cost` scores it.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from hrc import _checks
from hrc.params import DEFAULT, Params

__all__ = ["progress_gain", "equal_effect_scale", "gain_vector", "held_P_R", "trust_rollout", "trust_cost"]

_number = _checks.number


def _horizon(x, N: int, name: str, nonneg: bool = False) -> np.ndarray:
    """A per-step input over the horizon: N finite values (one number fills all N)."""
    return _checks.vector(x, N, name, f"N = {N} values (one per step of the horizon)", nonneg=nonneg, broadcast=True)


# --------------------------------------------------------------------------- eq. (13) gains

def progress_gain(length: float, params: Params = DEFAULT) -> float:
    """The gain of eq. (13) on a path of ``length`` metres: Ts v_phys / (2 r l_i)."""
    length = _checks.positive(length, "length", "m")
    params = _checks.params(params)
    return params.control.Ts_mpc * params.control.v_phys / (2 * params.task.r * length)


def equal_effect_scale(params: Params = DEFAULT, length: float | None = None) -> float:
    """The gap scale at which eq. (15)'s two terms have equal effect at typical values (Section IV-A):
    ``g sqrt((N + 1)(2N + 1) / 6)``, g the gain of eq. (13) on a path of ``length`` m (default: the
    efficient path of ``hrc.paths.library``, the one C1 and C2 always take).

    A speed deviation dv from the human's pace, held over the horizon, opens the gap g k dv at step
    k = 1..N of eq. (13); its root mean square over the horizon is ``g sqrt(sum k^2 / N) |dv|``.
    Weighing the gap in units of that number makes the gap it opens cost, with Q = R, exactly what
    the deviation itself costs: following the human (no gap, speed term N R dv^2) and ignoring them
    (full speed, the gap term) are equally expensive, whatever dv, so neither term dominates. The
    rule uses only the MPC's own model (N, T_s, v_phys, r, the path), no trial outcome."""
    params = _checks.params(params)
    if length is None:
        from hrc import paths

        length = paths.library(params)["fwd_efficient"].length
    N = params.mpc.N
    return progress_gain(length, params) * math.sqrt((N + 1) * (2 * N + 1) / 6.0)


def gain_vector(length: float, remaining: float, params: Params = DEFAULT, *,
                pause_left: float = 0.0, pause: float | None = None,
                next_length: float | None = None, N: int | None = None, final: bool = False) -> np.ndarray:
    """Fill the gains g(0..N-1) of eq. (13) for the horizon.

    The robot is on a path of ``length`` m with ``remaining`` m to go, possibly still pausing
    for ``pause_left`` s (a pick or place under way).  The prediction assumes full speed
    ``v_bar_R`` to the path end (the earliest arrival), then a stop of ``pause`` s (default
    ``params.task.t_pick``) with g = 0, then the next path of ``next_length`` (default the same),
    or, when ``final``, no next path (g = 0 after the stop: the robot is done). Two
    simplifications remain (chapter 04): a partial last step keeps the full gain, and the
    arrival is timed at full speed, so at lower v the predicted stop comes a little early.
    """
    params = _checks.params(params)
    c, m = params.control, params.mpc
    N = m.N if N is None else _checks.integer(N, "N", 1)
    remaining = _checks.nonnegative(remaining, "remaining", "m")
    pause_left = _checks.nonnegative(pause_left, "pause_left", "s")
    pause = params.task.t_pick if pause is None else _checks.nonnegative(pause, "pause", "s")
    g_now, g_next = progress_gain(length, params), progress_gain(next_length or length, params)
    step = c.Ts_mpc * c.v_phys * m.v_bar_R              # metres per step at full speed
    n_pause0 = int(math.ceil(pause_left / c.Ts_mpc - 1e-9))
    n_move = int(math.ceil(remaining / step - 1e-9))
    n_pause = int(math.ceil(pause / c.Ts_mpc - 1e-9))
    g = np.full(N, g_next)
    k = min(n_pause0, N)
    g[:k] = 0.0
    g[k:min(k + n_move, N)] = g_now
    k = min(k + n_move, N)
    g[k:N if final else min(k + n_pause, N)] = 0.0
    return g


# --------------------------------------------------------------------------- v_ref(S)

def _default_v_ref() -> Callable:
    from hrc import trust

    return trust.v_ref


def _vref_eval(v_ref: Callable, S: np.ndarray) -> np.ndarray:
    S = np.asarray(S, dtype=float)
    try:
        out = np.asarray(v_ref(S), dtype=float)
        if out.shape == S.shape:
            return out
    except Exception:                                          # noqa: BLE001 - scalar-only v_ref
        pass
    return np.array([float(v_ref(float(s))) for s in S.ravel()]).reshape(S.shape)


def _vref_lin(v_ref: Callable, S: np.ndarray, slope_fn: Callable | None = None, h: float = 1e-5):
    """v_ref and its slope at S (``slope_fn``, else central differences: v_ref is smooth)."""
    val = _vref_eval(v_ref, S)
    if slope_fn is not None:
        return val, _vref_eval(slope_fn, S)
    slope = (_vref_eval(v_ref, S + h) - _vref_eval(v_ref, S - h)) / (2 * h)
    return val, slope


# --------------------------------------------------------------------------- eqs. (20)-(22)

def held_P_R(g) -> np.ndarray:
    """Steps k of the horizon where P_R(k+1) = P_R(k): the robot does not move along its path
    (g(k) = 0 in eq. (13): picking, placing or done), as in the trust simulator.  ``g``: the
    finite gains g(0..N-1) >= 0, one per step."""
    g = np.asarray(g)
    return _checks.vector(g, g.size if g.ndim == 1 else -1, "g", "the gains g(0..N-1) >= 0, one per step",
                          nonneg=True) == 0.0


def _abs(x, delta):
    return np.abs(x) if delta is None else np.sqrt(x * x + delta * delta) - delta


def _pos(x, delta):
    return np.maximum(x, 0.0) if delta is None else 0.5 * (x + np.sqrt(x * x + delta * delta) - delta)


def trust_rollout(v, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g, *, params: Params = DEFAULT,
                  v_ref: Callable | None = None, delta: float | None = None) -> dict:
    """Simulate the model of eq. (23) for inputs v(0..N-1): eq. (13) for S_R, eqs. (21)–(22) for
    P_H, P_R and eq. (20) for T.  Returns arrays S_R(0..N), P_R(0..N), P_H(0..N), T(0..N).

    Timing: P(k+1) uses S(k) and v(k); T(k) = a T(k-1) + b P_R(k-1) + c P_H(k-1). Where the
    robot is predicted not to move along its path (g(k) = 0: a pick, a place, or done) P_R is held,
    P_R(k+1) = P_R(k), exactly as :class:`hrc.trust.TrustState` holds it.
    ``delta`` smooths |x| as sqrt(x^2 + delta^2) - delta and max(x, 0) likewise (None: exact).
    ``vh`` is the forecast hand speed along the reference line, m/s, for k = 0..N-1.
    ``T0`` is a trust, in [0, 1]; the other numbers are finite; N = len(v).
    """
    params = _checks.params(params)
    v = np.asarray(v)
    N = v.size if v.ndim == 1 else -1
    v = _checks.vector(v, N, "v", "the inputs v(0..N-1), one per step")
    S_R0, S_H0, P_R0, P_H0, a, b, c = (_number(x, n) for x, n in (
        (S_R0, "S_R0"), (S_H0, "S_H0"), (P_R0, "P_R0"), (P_H0, "P_H0"), (a, "a"), (b, "b"), (c, "c")))
    T0 = _checks.in_range(T0, "T0", 0, 1, "trust")
    S_H, vh, g = _horizon(S_H, N, "S_H"), _horizon(vh, N, "vh"), _horizon(g, N, "g", nonneg=True)
    v_ref = v_ref or _default_v_ref()
    tp, m = params.trust, params.mpc
    S_Hf = np.concatenate([[S_H0], np.asarray(S_H, dtype=float)])
    S_R = S_R0 + np.concatenate([[0.0], np.cumsum(np.asarray(g) * v)])
    d = S_R[:-1] - S_Hf[:-1]
    P_R = np.concatenate([[P_R0], tp.P_R_bar - tp.w3 * _abs(d, delta)
                          - tp.w4 * _abs(v / m.v_bar_R - _vref_eval(v_ref, S_R[:-1]), delta)])
    for k in np.flatnonzero(held_P_R(g)):               # as TrustState: P_R held while picking/placing
        P_R[k + 1] = P_R[k]
    P_H = np.concatenate([[P_H0], tp.P_H_bar - tp.w1 * _pos(d, delta)
                          - tp.w2 * _abs(np.asarray(vh) / tp.v_H_bar - _vref_eval(v_ref, S_Hf[:-1]), delta)])
    T = np.empty(len(v) + 1)
    T[0] = T0
    for k in range(1, len(v) + 1):
        T[k] = a * T[k - 1] + b * P_R[k - 1] + c * P_H[k - 1]
    return {"S_R": S_R, "S_H": S_Hf, "P_R": P_R, "P_H": P_H, "T": T}


class _LazyRollout(dict):
    """The ``predicted`` trajectories of an eq. (23) solve: ``T_model`` (the convex pass's T,
    which the loop reads every solve, :func:`hrc.trial.speed.constraint_state`) at once, and the exact
    rollout's S_R, S_H, P_R, P_H, T (:func:`trust_rollout`) computed on first use: the loop never
    reads them, and a rollout per solve was ~4 % of a C3 tick (issue 29). A plain dict to every
    reader (keys in the rollout's order, then T_model; pickled as a dict)."""

    _KEYS = ("S_R", "S_H", "P_R", "P_H", "T")

    def __init__(self, compute: Callable[[], dict], T_model: np.ndarray) -> None:
        super().__init__(T_model=T_model)
        self._compute = compute

    def _fill(self) -> None:
        compute = self.__dict__.get("_compute")
        if compute is not None:
            self._compute = None
            T_model = dict.pop(self, "T_model")
            dict.update(self, compute())
            dict.__setitem__(self, "T_model", T_model)

    def __missing__(self, key):
        if self.__dict__.get("_compute") is None:
            raise KeyError(key)
        self._fill()
        return dict.__getitem__(self, key)

    def get(self, key, default=None):
        if key in self._KEYS:
            self._fill()
        return dict.get(self, key, default)

    def __contains__(self, key) -> bool:
        return dict.__contains__(self, key) or (self.__dict__.get("_compute") is not None and key in self._KEYS)

    def __bool__(self) -> bool:
        return True                                   # T_model is always there

    __hash__ = None

    def copy(self) -> dict:
        self._fill()
        return dict(self)

    def __reduce__(self):
        self._fill()
        return (dict, (dict(self),))


def _filled(name: str):
    """A dict method of :class:`_LazyRollout` that computes the rollout first."""
    def method(self, *args, **kwargs):
        self._fill()
        return getattr(dict, name)(self, *args, **kwargs)

    method.__name__ = name
    return method


for _name in ("__iter__", "__len__", "__eq__", "__ne__", "__repr__", "keys", "items", "values", "pop", "popitem",
              "setdefault", "update", "__setitem__", "__delitem__"):
    setattr(_LazyRollout, _name, _filled(_name))
del _name


def trust_cost(v, roll: dict, params: Params = DEFAULT, slack: float = 0.0) -> float:
    """The cost of eq. (23) for inputs v and their rollout (same quadratic reading as eq. (15)),
    plus the exact penalty ``slack_penalty * slack`` of the soft trust constraint.  ``roll``: the
    dict :func:`trust_rollout` returns (arrays S_R, S_H and T of N + 1 values)."""
    params = _checks.params(params)
    if not isinstance(roll, dict) or not all(k in roll for k in ("S_R", "S_H", "T")):
        raise ValueError(f"roll = {roll!r:.80} is invalid: must be the dict trust_rollout returns "
                         "(with arrays S_R, S_H and T)")
    slack = _checks.nonnegative(slack, "slack")
    m = params.mpc
    gap = roll["S_R"][1:] - roll["S_H"][1:]
    return float(m.Q / m.S_scale ** 2 * np.sum(gap ** 2) + m.R * np.sum((np.asarray(v) - m.v_bar_R) ** 2)
                 + m.W * np.sum(np.maximum(m.T_bar - roll["T"][1:], 0.0) ** 2) + m.slack_penalty * slack)
