"""The speed decision of each condition kind (Section V-A): who sets the robot's path velocity v.

One object per :attr:`hrc.conditions.Condition.speed`, chosen by :data:`SPEED_SOURCES`, built by
:func:`make_speed` and called by :meth:`hrc.trial.loop.TrialLoop.decide` every ``Ts_mpc`` (10 Hz):

* ``wheel`` (C1), :class:`WheelSpeed`: the worker turns Baxter's wrist wheel;
* ``phri_mpc`` (C2), :class:`PHRISpeed`: the pHRI MPC of eq. (15), progress synchronisation;
* ``trust_mpc`` (C3, C4), :class:`TrustSpeed`: the trust MPC of eq. (23), synchronisation under
  the (softened) trust constraint T >= T_min.

Each takes what it reads (issue 32), never the whole loop: at construction the blocks it acts on
(the wheel the worker's hand turns; the MPC, the event log, the injected failure rate and its
stream), at each decision the tick's values as one :class:`SpeedInputs` (time, progress, trust,
the hand's reference line, the RLS forecast and eq. (13)'s gains over ``horizon`` steps, which
the loop computes only for a source with ``horizon > 0``). Each has ``first()`` (v before the first
decision), ``decide(x)`` -> v, ``status`` (the last MPC status, "none" for the wheel) and the
bookkeeping the trial's measures read: ``wheel``, ``solve_times``, ``fallbacks``, ``slack_ticks``,
``binding_ticks``, ``relaxed_ticks`` (the last two: how eq. (23)'s trust constraint stood at each
solve, :func:`constraint_state`; 0 in C1 and C2, which have no trust constraint).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import _checks, conditions, progress
from ..conditions import Condition
from ..params import Params
from .events import Events

__all__ = ["make_mpc", "SpeedInputs", "WheelSpeed", "MPCSpeed", "PHRISpeed", "TrustSpeed", "SPEED_SOURCES",
           "make_speed", "constraint_state", "SLACK_TOL", "BIND_TOL"]


class SpeedInputs(NamedTuple):
    """What a speed source reads at one decision, as values (built by :meth:`hrc.trial.loop.TrialLoop.decide`)."""

    t: float                 # s, the tick's time
    v: float                 # the v decided last (normalised path velocity)
    S_R: float               # robot progress, eq. (12)
    S_H: float               # human progress, eq. (14) (held while the hand is unknown)
    v_h: float               # m/s, measured hand velocity along the reference line (eq. 21's input)
    line: np.ndarray         # the reference line's unit vector
    p0: np.ndarray           # the hand's reference line: start (m)
    pf: np.ndarray           # and end (m)
    c_h: int                 # reference lines travelled (eq. 14)
    tracked: bool            # the hand estimate is valid
    T: float                 # trust, eq. (20), and the performances of eqs. (21), (22)
    P_R: float
    P_H: float
    forecast: np.ndarray | None   # RLS forecast of the hand, (horizon, 3) m; None before a valid frame or at horizon 0
    gains: np.ndarray | None      # eq. (13)'s gains over the horizon; None at horizon 0


def make_mpc(condition: Condition, params: Params):
    """The MPC of an autonomous condition: :class:`hrc.nmpc.problems.PHRIMPC` (eq. 15) or :class:`hrc.nmpc.problems.TrustMPC`
    (eq. 23). The default ``mpc_factory`` of :func:`hrc.trial.loop.run_trial`; a replacement takes the same
    two arguments and returns an object with that class's ``solve`` and ``fail_next``."""
    from ..nmpc import problems as nmpc

    cond = conditions.get(condition)     # a Condition or its name; anything else names `condition`
    params = _checks.params(params)
    return nmpc.TrustMPC(params) if cond.uses_trust else nmpc.PHRIMPC(params)


SLACK_TOL = 1e-6
"""Slack sigma above which eq. (23)'s trust constraint counts as *relaxed* (chosen: the threshold the
trial's ``trust_slack`` events and ``trust_slack_ticks`` always used; :class:`hrc.nmpc.problems.TrustMPC`
already reports sigma <= 1e-7 as 0, and the two backends agree on sigma to 1e-5)."""

BIND_TOL = 1e-9
"""Distance T(k) - T_min (k = 2..N, in the convex pass the plan solves) at or under which the trust
constraint counts as *binding* (chosen, from the solver tolerance: Clarabel stops when the duality
gap is under its tolerance 1e-13 (``hrc.params.MPC_SOLVERS``), so at an active row the primal distance times the
multiplier is of that order, distance <= 1e-13 / lambda; any multiplier above 1e-4, i.e. a constraint
whose removal changes the cost by more than 1e-4 per unit of T_min, then lies within 1e-9. Measured
on study participant 0's C3 trial at T_min = 0.65 and 0.70: the tight rows lie within 5e-15, the
nearest non-tight one at 6e-4, so any tolerance between 1e-14 and 1e-4 gives the same count)."""


def constraint_state(res, T_min: float, slack_tol: float = SLACK_TOL, bind_tol: float = BIND_TOL) -> str:
    """How the trust constraint T(k) >= T_min of eq. (23) stood at one solve ``res`` (an
    :class:`hrc.nmpc.fallback.MPCResult` of :class:`hrc.nmpc.problems.TrustMPC`):

    * ``"fallback"``: no solution (the previous plan shifted was applied);
    * ``"relaxed"``: the slack sigma > ``slack_tol``: no plan meets T >= T_min, the soft constraint
      gave way (e.g. T(1), fixed by the past, is already under T_min);
    * ``"binding"``: sigma = 0 and the constraint is tight at the optimum: min over k = 2..N of
      T(k) - T_min <= ``bind_tol``, T from the convex pass the plan solves (``predicted["T_model"]``;
      a result without it, from a replacement MPC, is read on the exact rollout ``predicted["T"]``).
      k = 1 is left out: T(1) = a T(0) + b P_R(0) + c P_H(0) is fixed by the past, so it cannot
      shape the plan;
    * ``"inactive"``: neither: the plan would be the same without the constraint.
    """
    T_min = _checks.number(T_min, "T_min", "must be a finite trust threshold")
    if not (hasattr(res, "fallback") and hasattr(res, "slack")):     # two attribute look-ups: cheap per tick
        raise ValueError(f"res = {_checks.short(res)} is invalid: must be an MPC result of eq. (23) "
                         "(hrc.nmpc.fallback.MPCResult, with fallback and slack)")
    if res.fallback:
        return "fallback"
    if res.slack > slack_tol:
        return "relaxed"
    pred = res.predicted or {}
    T = pred["T_model"] if "T_model" in pred else pred.get("T")     # T_model: the rollout not computed (lazy)
    if T is None or len(T) < 3:            # no step the plan shapes (N = 1) or no prediction
        return "inactive"
    return "binding" if float(np.min(np.asarray(T)[2:])) - T_min <= bind_tol else "inactive"


def _check_inputs(x) -> None:
    """``x`` must be the tick's :class:`SpeedInputs`, its ``line`` a 3-D direction."""
    if x.__class__ is not SpeedInputs:
        raise ValueError(f"x = {x!r:.80} is invalid: must be the tick's hrc.trial.speed.SpeedInputs, "
                         f"not {_checks.kind(x)}")
    _check_line(x.line)


def _check_rng(rng) -> None:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r:.80} is invalid: must be a numpy Generator (np.random.default_rng(seed))")


def _check_line(line) -> None:
    _checks.vector(line, 3, "line", "a 3-D direction (the reference line's unit vector)")  # fast path: float64


class WheelSpeed:
    """C1: the participant sets v on Baxter's wrist wheel (:class:`hrc.human.SpeedWheel`), or, when
    the hand model has a ``wheel_speed()`` method (a person playing, :mod:`hrc.play.server`), v is what
    that returns (a wheel turned by a real hand: each change after the first setting is logged in ``wheel.changes``)."""

    solve_times: tuple = ()
    fallbacks = slack_ticks = binding_ticks = relaxed_ticks = 0
    horizon = 0              # no forecast, no gains: the wheel reads none
    status = "none"

    def __init__(self, participant, hand, rng: np.random.Generator, params: Params):
        """``participant`` (an :class:`hrc.human.Participant`) turns the wheel with ``hand`` (the trial's
        :class:`hrc.human.HandModel`, which pays for each turn if it is a :class:`hrc.human.WheelHand`,
        or sets v itself if it has ``wheel_speed()``); ``rng`` the wheel's stream."""
        from .. import human

        _check_rng(rng)
        self.wheel = human.SpeedWheel(participant, rng, params)
        self.hand = hand
        self.hand_pays = isinstance(hand, human.WheelHand)  # a wheel turn costs the worker task time
        self.player = getattr(hand, "wheel_speed", None)   # a real hand on the wheel (hrc.play.server)
        if not callable(self.player):
            self.player = None

    def _played(self, t: float, v_prev: float | None) -> float:
        v = _checks.in_range(self.player(), "wheel_speed()", 0.0, 1.0, "normalised path velocity")
        if v_prev is not None and abs(v - v_prev) > 1e-12:   # the first setting is not a change
            self.wheel.changes.append((float(t), v))
        return v

    def first(self) -> float:
        if self.player is not None:
            return self._played(0.0, None)
        return self.wheel.update(0.0, 0.0, 0.0, 0.0)

    def decide(self, x: SpeedInputs) -> float:
        """v at the tick ``x`` (:class:`SpeedInputs`; the wheel reads t, S_R, S_H and the last v)."""
        _check_inputs(x)
        if self.player is not None:
            return self._played(x.t, x.v)
        n_changes = len(self.wheel.changes)
        v = self.wheel.update(x.t, x.S_R, x.S_H, x.v)
        if len(self.wheel.changes) > n_changes and self.hand_pays:
            self.hand.use_wheel()
        return v


class MPCSpeed:
    """C2-C4: the S_H forecast and the gains the MPC needs, injected failures, the solve's bookkeeping.

    The forecast is the RLS one of eq. (19) (:class:`hrc.rls.HandRLS`) mapped to S_H by eq. (14),
    held at the current S_H while the hand is unknown; the gains are eq. (13)'s over the horizon
    (:meth:`hrc.trial.sequencer.Sequencer.gains`). Subclasses :meth:`_solve` their problem."""

    wheel = None

    def __init__(self, condition: Condition, params: Params, events: Events, mpc_factory=None, *,
                 fail_rate: float = 0.0, rng_fail: np.random.Generator | None = None):
        """The MPC of ``condition`` under ``params`` (built by ``mpc_factory(condition, params)``, default
        :func:`make_mpc`); ``events`` the trial's event log (fallbacks, relaxed trust constraint);
        ``fail_rate`` the share of solves forced to fail (``Faults.mpc_fail_rate``), drawn from ``rng_fail``."""
        params = _checks.params(params)
        if not isinstance(events, Events):
            raise ValueError(f"events = {events!r:.80} is invalid: must be the trial's hrc.trial.events.Events")
        if mpc_factory is not None and not callable(mpc_factory):
            raise ValueError(f"mpc_factory = {mpc_factory!r:.80} is invalid: must be callable as "
                             "mpc_factory(condition, params) (or None: make_mpc)")
        self.fail_rate = _checks.in_range(fail_rate, "fail_rate", 0.0, 1.0, "share of solves forced to fail")
        if self.fail_rate:
            _check_rng(rng_fail)
        self.ctrl = (mpc_factory or make_mpc)(condition, params)
        self.params, self.events, self.rng_fail = params, events, rng_fail
        self.horizon = params.mpc.N
        self.status = "none"
        self.solve_times: list[float] = []
        self.fallbacks = self.slack_ticks = self.binding_ticks = self.relaxed_ticks = 0

    def first(self) -> float:
        return 0.0

    def decide(self, x: SpeedInputs) -> float:
        """v from the MPC at the tick ``x`` (:class:`SpeedInputs`, with the forecast and gains over
        ``horizon`` steps)."""
        _check_inputs(x)
        N, h = self.horizon, self.params.task.h
        if x.gains is None or len(x.gains) != N:
            raise ValueError(f"x.gains = {_checks.short(x.gains)} is invalid: must be eq. (13)'s gains over the "
                             f"horizon, {N} numbers (TrialLoop.decide computes them for horizon > 0)")
        if x.forecast is None:  # no valid frame yet: hold S_H, no hand motion predicted
            fc = np.tile(x.p0, (N, 1))
            S_H_fc = np.full(N, x.S_H)
        else:
            fc = x.forecast
            S_H_fc = progress.human_progress_forecast(fc, x.p0, x.pf, x.c_h, h)
        if not x.tracked:
            S_H_fc[:] = x.S_H
        if self.fail_rate and self.rng_fail.random() < self.fail_rate:
            self.ctrl.fail_next = True
        res = self._solve(x, S_H_fc, fc)
        self.status = res.status
        self.solve_times.append(res.solve_time)
        if res.fallback:
            self.fallbacks += 1
            self.events.add(x.t, "mpc_fallback", res.status)
        return float(res.v)

    def _solve(self, x: SpeedInputs, S_H_fc, fc):
        raise NotImplementedError


class PHRISpeed(MPCSpeed):
    """C2: eq. (15), progress synchronisation only."""

    def _solve(self, x: SpeedInputs, S_H_fc, fc):
        return self.ctrl.solve(x.S_R, S_H_fc, x.gains)


class TrustSpeed(MPCSpeed):
    """C3, C4: eq. (23), synchronisation under the trust constraint T >= T_min (soft, with slack)."""

    _slack_prev = False

    def __init__(self, condition: Condition, params: Params, events: Events, mpc_factory=None, *,
                 coeffs=None, fail_rate: float = 0.0, rng_fail: np.random.Generator | None = None):
        """As :class:`MPCSpeed`, and ``coeffs``: the (a, b, c) of eq. (20) the MPC plans with (the
        identified ones; default: the population values of ``params.trust``)."""
        super().__init__(condition, params, events, mpc_factory, fail_rate=fail_rate, rng_fail=rng_fail)
        if coeffs is None:
            coeffs = (self.params.trust.a, self.params.trust.b, self.params.trust.c)
        self.coeffs = tuple(coeffs)

    def _solve(self, x: SpeedInputs, S_H_fc, fc):
        # v_h(k) measured, then the forecast's mean speed over each later step
        N, Ts = self.horizon, self.params.control.Ts_mpc
        vh_fc = np.zeros(N) if not x.tracked else np.r_[x.v_h, np.diff(fc, axis=0) @ x.line / Ts]
        a, b, c = self.coeffs
        res = self.ctrl.solve(x.S_R, x.S_H, S_H_fc, vh_fc, x.T, x.P_R, x.P_H, a, b, c, x.gains)
        if res.slack > SLACK_TOL and not self._slack_prev:
            self.events.add(x.t, "trust_slack", f"T >= T_min relaxed by {res.slack:.3f}")
        self._slack_prev = res.slack > SLACK_TOL
        self.slack_ticks += int(self._slack_prev)
        state = constraint_state(res, self.params.mpc.T_min)
        self.binding_ticks += state == "binding"
        self.relaxed_ticks += state == "relaxed"
        return res


SPEED_SOURCES = {"wheel": WheelSpeed, "phri_mpc": PHRISpeed, "trust_mpc": TrustSpeed}
"""The speed decision of each :attr:`hrc.conditions.Condition.speed`."""


def make_speed(condition: Condition, params: Params, *, participant, hand, rng: np.random.Generator,
               events: Events, coeffs=None, fail_rate: float = 0.0, rng_fail: np.random.Generator | None = None,
               mpc_factory=None):
    """The speed source of ``condition`` (:data:`SPEED_SOURCES`), given what it reads: the wheel gets
    the ``participant``, their ``hand`` and the wheel stream ``rng``; an MPC source the condition, the
    event log, ``mpc_factory`` and the injected failure rate with its stream (and eq. (23) the
    planning ``coeffs``). :meth:`hrc.trial.loop.TrialLoop.__init__` calls it."""
    cond = conditions.get(condition)
    cls = SPEED_SOURCES[cond.speed]
    if issubclass(cls, WheelSpeed):
        return cls(participant, hand, rng, params)
    kw = {"coeffs": coeffs} if issubclass(cls, TrustSpeed) else {}
    return cls(cond, params, events, mpc_factory, fail_rate=fail_rate, rng_fail=rng_fail, **kw)
