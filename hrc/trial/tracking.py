"""The hand as the robot knows it: motion capture, the plausibility rule, the estimator (Fig. 8).

:class:`HandTracker` is the sensing block of one trial (:class:`hrc.trial.loop.TrialLoop.sense`): each
100 Hz tick it takes one motion-capture frame (:class:`hrc.human.Mocap`), applies the injected
faults (:class:`hrc.trial.faults.Faults`), rejects NaN frames and jumps no hand can make, and feeds the
rest to the hand-velocity filter and RLS of eqs. (16)-(19) (:class:`hrc.rls.HandRLS`). After
:data:`TRACKING_LOST_FRAMES` frames without a valid sample the hand counts as unknown, which the
safety index treats as unsafe (Section IV-D): the robot stops.
"""
from __future__ import annotations

import math

import numpy as np

from .. import _checks
from ..params import Params
from .events import Events
from .faults import Faults

__all__ = ["TRACKING_LOST_FRAMES", "HandTracker"]

TRACKING_LOST_FRAMES = 3
"""Frames without a valid motion-capture sample after which the hand counts as unknown (unsafe)."""


class HandTracker:
    """Motion capture + hand-velocity filter + RLS, with the fault injection and the 'tracking lost' rule.

    ``faults`` is the trial's :class:`hrc.trial.faults.Faults` (dropout, blackout, outliers, NaN frames;
    None: no faults); ``events`` the trial's :class:`hrc.trial.events.Events`."""

    def __init__(self, params: Params, rng: np.random.Generator, faults, events: Events):
        from .. import human, rls

        params = _checks.params(params)
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng = {rng!r:.80} is invalid: must be a numpy Generator (np.random.default_rng(seed))")
        if faults is None:
            faults = Faults()
        elif not isinstance(faults, Faults):
            raise ValueError(f"faults = {faults!r:.80} is invalid: must be an hrc.trial.faults.Faults (or None)")
        if not isinstance(events, Events):
            raise ValueError(f"events = {events!r:.80} is invalid: must be an hrc.trial.events.Events")

        self.mocap = human.Mocap(params.mocap, rng)
        self.dt = params.control.Ts_clik  # one motion-capture frame per control tick
        self.rls = rls.HandRLS(params, self.dt)
        self.rng, self.faults, self.events = rng, faults, events
        self.last = None
        self.age = TRACKING_LOST_FRAMES  # no frame yet: the first lost frame reports tracking lost
        self.dropped = 0

    def _corrupt(self, t: float, p):
        f = self.faults
        if p is None:
            return None
        if f.blackout is not None and f.blackout[0] <= t < f.blackout[0] + f.blackout[1]:
            return None
        if f.dropout and self.rng.random() < f.dropout:
            return None
        if f.nan_rate and self.rng.random() < f.nan_rate:
            return np.full(3, np.nan)
        if f.outlier_rate and self.rng.random() < f.outlier_rate:
            d = self.rng.normal(size=3)
            return p + f.outlier_size * d / np.linalg.norm(d)
        return p

    def _plausible(self, t: float, p) -> bool:
        """Reject NaN frames and jumps faster than a hand can move (outliers)."""
        if p is None:
            return False
        if not math.isfinite(sum(p.tolist())):                # a NaN (or inf) coordinate
            self.events.add(t, "mocap_nan", "frame with NaN rejected")
            return False
        if self.last is not None:
            max_jump = 3.0 * (self.age + 1) * self.dt + 0.05  # 3 m/s hand plus 5 cm slack
            d = p - self.last
            jump = math.sqrt(d.dot(d))                          # |d|, as np.linalg.norm computes it
            if jump > max_jump:
                self.events.add(t, "mocap_outlier", f"jump of {jump:.2f} m rejected")
                return False
        return True

    def tick(self, t: float, p_true: np.ndarray):
        """One frame (at ``t`` s) of the true hand position ``p_true`` (a 3-D point, m): the estimate
        after it (None if lost)."""
        _checks.number(t, "t", "must be a finite time in s")       # fast path: a float
        try:
            frame = self.mocap.measure(p_true)  # hrc.human.Mocap checks the point (a finite 3-vector)
        except ValueError as e:
            raise ValueError(f"p_true = {p_true!r:.80} is invalid: must be a 3-D point (m) ({e})") from None
        p = self._corrupt(t, frame)
        if self._plausible(t, p):
            self.last, self.age = np.asarray(p, float), 0
            self.rls.update(self.last)
        else:
            self.dropped += 1
            self.age += 1
            self.rls.update(None)
            if self.age == TRACKING_LOST_FRAMES + 1:
                self.events.add(t, "tracking_lost", "no valid frame for more than 3 frames: hand unknown, robot stops")
        return self.estimate()

    @property
    def lost(self) -> bool:
        return self.age > TRACKING_LOST_FRAMES

    def estimate(self):
        """Best hand position: the last valid frame, bridged over dropped frames by the estimator's
        prediction (the Kalman filter's, or the RLS model's in the paper-literal mode); None if lost."""
        if self.last is None or self.lost:
            return None
        if self.age == 0:
            return self.last
        return self.rls.position

    def forecast(self, n: int, every: int):
        """The RLS forecast of the hand over the next ``n`` decisions, ``every`` ticks apart (an (n, 3)
        array, m; :meth:`hrc.rls.HandRLS.forecast`), or None before the first valid frame."""
        _checks.integer(n, "n", 1)                  # fast path: an int >= 1 (HandRLS checks the bound)
        _checks.integer(every, "every", 1)
        if self.last is None:
            return None
        return self.rls.forecast(n, every=every)

    def velocity_along(self, line: np.ndarray) -> float:
        """v_h(k) of eq. (21): the measured (filtered) hand velocity along î_h (``line``, a 3-D unit
        vector); 0 while the hand is unknown."""
        line = _checks.vector(line, 3, "line", "a 3-D direction")  # fast path: a float64 vector
        if self.estimate() is None:
            return 0.0
        return float(line @ self.rls.measured_velocity)
