"""Robot emotions of Section IV-D: the safety index, the efficiency index and the face they pick.

Two numbers decide the face shown on Baxter's head screen and on the information screen:

* the **safety index** ``I_S = |x - p_h|``, the distance (m) between the gripper point ``x`` and
  the worker's hand ``p_h``;
* the **efficiency index** ``I_E = S_R - S_H``, how far the robot's progress is ahead of the
  human's (both counted in products, from 0 to N_p, eqs. (12)–(14); L_E = 0.5 is half a product).

The rule (Section IV-D):

=====================================  ===========  =====================================
condition                              face         robot
=====================================  ===========  =====================================
``I_S <= L_S``                         worried      stops (joint velocity zero) until ``I_S > L_S``
``I_S > L_S`` and ``I_E > L_E``        bored        moves on
``I_S > L_S`` and ``I_E <= L_E``       happy        moves on
hand position unknown (tracking lost)  worried      stops: **fail safe**
=====================================  ===========  =====================================

Fail safe: when the motion capture loses the hand (``p_h`` is ``None``), the distance to the hand
cannot be bounded from below, so the robot treats it as possibly close: worried and stopped. The
paper does not discuss lost tracking; this is our choice and the only safe one. The stop is
memoryless: it lasts exactly as long as ``I_S <= L_S`` (or unknown) holds, tick by tick.

Thresholds: ``L_S`` is chosen (``hrc.params.EmotionParams.L_S``), ``L_E = 0.5`` is the paper's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _checks

_F64 = np.dtype(np.float64)

EXPRESSIONS = ("happy", "worried", "bored")
"""The three faces of Fig. 7, in the figure's order."""


def _is_unknown(v) -> bool:
    return v is None or (isinstance(v, (float, np.floating)) and not math.isfinite(float(v)))


def _point(v, name: str) -> np.ndarray:
    raw = np.asarray(v)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"{name} = {v!r:.80} is invalid: must be a 3-vector (x, y, z) of real numbers in metres")
    arr = np.asarray(raw, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name} has shape {arr.shape}: expected a 3-vector (x, y, z) in metres")
    return arr


def safety_index(x, p_h) -> float:
    """Safety index ``I_S = |x - p_h|`` (m), Section IV-D.

    ``x`` is the end-effector position and ``p_h`` the hand position, both in Baxter's ``base``
    frame. ``p_h`` may be ``None`` or contain NaN/inf (motion capture lost the hand): the index is
    then unknown and returned as ``nan``, which :func:`expression` reads as unsafe.
    """
    if (x.__class__ is np.ndarray and x.dtype is _F64 and x.shape == (3,) and math.isfinite(sum(x.tolist()))
            and p_h.__class__ is np.ndarray and p_h.dtype is _F64 and p_h.shape == (3,)):
        if not math.isfinite(sum(p_h.tolist())):     # fast path (the loop's): two float 3-vectors
            return math.nan
        d = x - p_h
        return math.sqrt(d.dot(d))                   # |d|, as np.linalg.norm computes it
    x = _point(x, "x")
    if not np.isfinite(x).all():
        raise ValueError(f"x = {x} is invalid: the robot's own position must be finite")
    if p_h is None:
        return math.nan
    p = _point(p_h, "p_h")
    if not np.isfinite(p).all():
        return math.nan
    return float(np.linalg.norm(x - p))


def efficiency_index(S_R: float, S_H: float) -> float:
    """Efficiency index ``I_E = S_R - S_H`` (Section IV-D): the robot's lead in progress."""
    S_R = _checks.number(S_R, "S_R", "progress must be a finite number")
    S_H = _checks.number(S_H, "S_H", "progress must be a finite number")
    return S_R - S_H


def check_thresholds(L_S: float, L_E: float) -> None:
    """The thresholds of the expression rule: ``L_S`` a finite distance > 0 (m), ``L_E`` finite."""
    _checks.number(L_S, "L_S", "the safety threshold must be a finite distance > 0", lambda x: x > 0)
    _checks.number(L_E, "L_E", "the efficiency threshold must be finite")


def is_safe(I_S, L_S: float) -> bool:
    """``True`` iff the hand is known to be farther than ``L_S``: ``I_S > L_S``.

    Unknown ``I_S`` (``None`` or NaN: tracking lost) is not safe.
    """
    check_thresholds(L_S, 0.0)
    if _is_unknown(I_S):
        return False
    d = _checks.number(I_S, "I_S", "a distance must be >= 0 (None or NaN when the hand is lost)", lambda x: x >= 0)
    return d > float(L_S)


def robot_stops(I_S, L_S: float) -> bool:
    """The stop rule of Section IV-D: the robot halts whenever it is not safe (``I_S <= L_S`` or unknown)."""
    return not is_safe(I_S, L_S)


def expression(I_S, I_E, L_S: float, L_E: float = 0.5) -> str:
    """The face of Section IV-D: ``"worried"``, ``"bored"`` or ``"happy"``.

    worried iff ``I_S <= L_S`` or ``I_S`` is unknown (``None``/NaN, fail safe); otherwise bored iff
    ``I_E > L_E``; otherwise happy. An unknown ``I_E`` (``None``/NaN) while safe gives happy: the
    robot has no evidence that the worker lags behind.
    """
    if (I_S.__class__ is float and I_E.__class__ is float and L_S.__class__ is float and L_E.__class__ is float
            and 0.0 < L_S < math.inf and -math.inf < L_E < math.inf and (I_S != I_S or 0.0 <= I_S < math.inf)
            and (I_E != I_E or -math.inf < I_E < math.inf)):
        if not I_S > L_S:                        # fast path (the loop's floats): unknown (NaN) or too close
            return "worried"
        return "bored" if I_E > L_E else "happy"     # an unknown (NaN) I_E: happy
    check_thresholds(L_S, L_E)
    if not is_safe(I_S, L_S):
        return "worried"
    if _is_unknown(I_E):
        return "happy"
    return "bored" if _checks.number(I_E, "I_E", "must be a real number (None or NaN when unknown)") > float(L_E) \
        else "happy"


def expressions(I_S, I_E, L_S: float, L_E: float = 0.5) -> np.ndarray:
    """:func:`expression` applied elementwise to two equal-length sequences (e.g. log columns)."""
    I_S = np.asarray(I_S, dtype=float).ravel()
    I_E = np.asarray(I_E, dtype=float).ravel()
    if I_S.shape != I_E.shape:
        raise ValueError(f"I_S and I_E have lengths {I_S.size} and {I_E.size}: they must match")
    return np.array([expression(s, e, L_S, L_E) for s, e in zip(I_S, I_E)], dtype=object)


@dataclass
class EmotionState:
    """A tiny tick-by-tick tracker: current face, whether the robot is stopped, and switch count.

    ``update(x, p_h, S_R, S_H)`` computes both indices, the face and the stop flag for one tick.
    """

    L_S: float
    L_E: float = 0.5
    face: str = "happy"
    stopped: bool = False
    switches: int = 0
    stops: int = 0

    def __post_init__(self) -> None:
        check_thresholds(self.L_S, self.L_E)
        _checks.choice(self.face, "EmotionState.face", EXPRESSIONS)
        if not isinstance(self.stopped, (bool, np.bool_)):
            raise ValueError(f"EmotionState.stopped = {self.stopped!r} is invalid: must be True or False")
        _checks.integer(self.switches, "EmotionState.switches", 0)
        _checks.integer(self.stops, "EmotionState.stops", 0)

    @classmethod
    def from_params(cls, params=None) -> EmotionState:
        from .params import DEFAULT

        p = (DEFAULT if params is None else _checks.params(params)).emotion
        return cls(L_S=p.L_S, L_E=p.L_E)

    def update(self, x, p_h, S_R: float, S_H: float) -> dict:
        I_S = safety_index(x, p_h)
        I_E = efficiency_index(S_R, S_H)
        face = expression(I_S, I_E, self.L_S, self.L_E)
        if face != self.face:
            self.switches += 1
        stopped = face == "worried"
        if stopped and not self.stopped:
            self.stops += 1
        self.face, self.stopped = face, stopped
        return {"I_S": I_S, "I_E": I_E, "emotion": face, "stop": stopped}
