"""The speed decision of each condition kind (Section V-A): who sets the robot's path velocity v.

One object per :attr:`hrc.conditions.Condition.speed`, chosen by :data:`SPEED_SOURCES` and called
by :meth:`hrc.trial.loop.TrialLoop.decide` every ``Ts_mpc`` (10 Hz):

* ``wheel`` (C1), :class:`WheelSpeed`: the worker turns Baxter's wrist wheel;
* ``phri_mpc`` (C2), :class:`PHRISpeed`: the pHRI MPC of eq. (15), progress synchronisation;
* ``trust_mpc`` (C3, C4), :class:`TrustSpeed`: the trust MPC of eq. (23), synchronisation under
  the (softened) trust constraint T >= T_min.

Each has ``first()`` (v before the first decision), ``decide(loop, line)`` and the bookkeeping the
trial's measures read: ``wheel``, ``solve_times``, ``fallbacks``, ``slack_ticks``, ``binding_ticks``,
``relaxed_ticks`` (the last two: how eq. (23)'s trust constraint stood at each solve,
:func:`constraint_state`; 0 in C1 and C2, which have no trust constraint).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import _checks, conditions, progress
from ..conditions import Condition
from ..params import Params

if TYPE_CHECKING:
    from .loop import TrialLoop

__all__ = ["make_mpc", "WheelSpeed", "MPCSpeed", "PHRISpeed", "TrustSpeed", "SPEED_SOURCES", "constraint_state",
           "SLACK_TOL", "BIND_TOL"]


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
gap is under ``MPCParams.solver_tol`` = 1e-13, so at an active row the primal distance times the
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
    T = pred.get("T_model", pred.get("T"))
    if T is None or len(T) < 3:            # no step the plan shapes (N = 1) or no prediction
        return "inactive"
    return "binding" if float(np.min(np.asarray(T)[2:])) - T_min <= bind_tol else "inactive"


def _check_loop(loop, name: str = "loop") -> None:
    """``loop`` must be the :class:`hrc.trial.loop.TrialLoop` whose speed is decided."""
    from .loop import TrialLoop

    if not isinstance(loop, TrialLoop):
        raise ValueError(f"{name} = {loop!r:.80} is invalid: must be the hrc.trial.loop.TrialLoop whose speed is decided, "
                         f"not {_checks._what(loop)}")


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

    def __init__(self, loop: TrialLoop, rng: np.random.Generator, mpc_factory=None):
        from .. import human

        _check_loop(loop)
        self.wheel = human.SpeedWheel(loop.participant, rng, loop.params)
        self.hand_pays = isinstance(loop.hand, human.WheelHand)  # a wheel turn costs the worker task time
        self.player = getattr(loop.hand, "wheel_speed", None)   # a real hand on the wheel (hrc.play.server)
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

    def decide(self, L: TrialLoop, line: np.ndarray) -> float:
        """v at the loop ``L``'s time: the wheel's (``line``, the reference line's direction, unused)."""
        _check_loop(L, "L")
        _check_line(line)
        if self.player is not None:
            return self._played(L.t, L.v)
        n_changes = len(self.wheel.changes)
        v = self.wheel.update(L.t, L.S_R, L.S_H, L.v)
        if len(self.wheel.changes) > n_changes and self.hand_pays:
            L.hand.use_wheel()
        return v


class MPCSpeed:
    """C2-C4: the S_H forecast and the gains the MPC needs, injected failures, the solve's bookkeeping.

    The forecast is the RLS one of eq. (19) (:class:`hrc.rls.HandRLS`) mapped to S_H by eq. (14),
    held at the current S_H while the hand is unknown; the gains are eq. (13)'s over the horizon
    (:meth:`hrc.trial.sequencer.Sequencer.gains`). Subclasses :meth:`_solve` their problem."""

    wheel = None

    def __init__(self, loop: TrialLoop, rng: np.random.Generator, mpc_factory=None):
        _check_loop(loop)
        _check_rng(rng)
        if mpc_factory is not None and not callable(mpc_factory):
            raise ValueError(f"mpc_factory = {mpc_factory!r:.80} is invalid: must be callable as "
                             "mpc_factory(condition, params) (or None: make_mpc)")
        self.ctrl = (mpc_factory or make_mpc)(loop.cond, loop.params)
        self.solve_times: list[float] = []
        self.fallbacks = self.slack_ticks = self.binding_ticks = self.relaxed_ticks = 0

    def first(self) -> float:
        return 0.0

    def decide(self, L: TrialLoop, line: np.ndarray) -> float:
        """v from the MPC at the loop ``L``'s tick; ``line`` is the reference line's unit vector î_h."""
        _check_loop(L, "L")
        _check_line(line)
        N, h = L.params.mpc.N, L.params.task.h
        if L.tracker.last is None:  # no valid frame yet: hold S_H, no hand motion predicted
            fc = np.tile(L.p0, (N, 1))
            S_H_fc = np.full(N, L.S_H)
        else:
            fc = L.tracker.rls.forecast(N, every=L.per_mpc)
            S_H_fc = progress.human_progress_forecast(fc, L.p0, L.pf, L.hand.c_h, h)
        if L.p_hat is None:
            S_H_fc[:] = L.S_H
        g = L.robot.gains(N, L.tstate.T_avg)
        rate = L.faults.mpc_fail_rate
        if rate and L.rng_f.random() < rate:
            self.ctrl.fail_next = True
        res = self._solve(L, S_H_fc, fc, line, g)
        L.status = res.status
        self.solve_times.append(res.solve_time)
        if res.fallback:
            self.fallbacks += 1
            L.events.add(L.t, "mpc_fallback", res.status)
        return float(res.v)

    def _solve(self, L: TrialLoop, S_H_fc, fc, line, g):
        raise NotImplementedError


class PHRISpeed(MPCSpeed):
    """C2: eq. (15), progress synchronisation only."""

    def _solve(self, L: TrialLoop, S_H_fc, fc, line, g):
        return self.ctrl.solve(L.S_R, S_H_fc, g)


class TrustSpeed(MPCSpeed):
    """C3, C4: eq. (23), synchronisation under the trust constraint T >= T_min (soft, with slack)."""

    _slack_prev = False

    def _solve(self, L: TrialLoop, S_H_fc, fc, line, g):
        # v_h(k) measured, then the forecast's mean speed over each later step
        N, Ts = L.params.mpc.N, L.params.control.Ts_mpc
        vh_fc = np.zeros(N) if L.p_hat is None else np.r_[L.v_h, np.diff(fc, axis=0) @ line / Ts]
        ts, (a, b, c) = L.tstate, L.coeffs
        res = self.ctrl.solve(L.S_R, L.S_H, S_H_fc, vh_fc, ts.T, ts.P_R, ts.P_H, a, b, c, g)
        if res.slack > SLACK_TOL and not self._slack_prev:
            L.events.add(L.t, "trust_slack", f"T >= T_min relaxed by {res.slack:.3f}")
        self._slack_prev = res.slack > SLACK_TOL
        self.slack_ticks += int(self._slack_prev)
        state = constraint_state(res, L.params.mpc.T_min)
        self.binding_ticks += state == "binding"
        self.relaxed_ticks += state == "relaxed"
        return res


SPEED_SOURCES = {"wheel": WheelSpeed, "phri_mpc": PHRISpeed, "trust_mpc": TrustSpeed}
"""The speed decision of each :attr:`hrc.conditions.Condition.speed`."""
