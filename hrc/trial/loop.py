"""One closed-loop trial of one participant under one condition (Algorithm 2, Section V).

This is the only module that knows every block of Fig. 8. One tick of the loop (100 Hz,
:class:`TrialLoop`):

    sense:  hand (human) -> motion capture -> RLS -> S_H ;  paths done, s -> S_R (eq. 12) ;  I_S, I_E -> face, stop
    decide: every Ts_mpc (10 Hz): the speed source -> v, then the trust simulator (P_R, P_H, T)
    act:    CLIK(path, v or 0 when stopped) -> qdot -> physics (5 steps of 2 ms) -> one log row

What a condition means (Section V-A) is data, :mod:`hrc.conditions`: the speed source (the
worker's wheel in C1, the pHRI MPC of eq. (15) in C2, the trust MPC of eq. (23) in C3 and C4),
trust-based path selection (C3, C4), the faces the worker sees and reacts to (C4). The safety stop
(I_S <= L_S -> zero joint velocity) is active in every condition: a collaborative robot's
protective stop is not a feature one switches off; the face that explains it is shown in C4 only.

The blocks live in their own modules: the motion-capture tracker (:mod:`hrc.trial.tracking`), Algorithm 2's
sequencer of paths, picks and places (:mod:`hrc.trial.sequencer`), the speed decision of each condition kind
(:mod:`hrc.trial.speed`: wheel, eq. (15), eq. (23)) and the event log (:mod:`hrc.trial.events`). This module keeps
the loop that wires them (:class:`TrialLoop`), the log's columns with their units, declared once in
:data:`LOG_COLUMNS`, the trial's measures and :func:`run_trial`; the injected faults are
:class:`hrc.trial.faults.Faults` (re-exported here). Every block takes what it reads (issue 32): the
tracker, the sequencer and the speed source get their inputs as values (the speed source one
:class:`hrc.trial.speed.SpeedInputs` per decision), none of them imports this module.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pandas as pd

from .. import _checks, baxter, conditions, emotion, progress, trust
from ..conditions import CONDITIONS, Condition
from ..params import DEFAULT, Params
from .events import Events
from .faults import Faults
from .sequencer import Sequencer, initial_q
from .speed import SPEED_SOURCES, SpeedInputs, make_mpc, make_speed
from .tracking import TRACKING_LOST_FRAMES, HandTracker

__all__ = ["CONDITIONS", "TRACKING_LOST_FRAMES", "Faults", "TrialResult", "Column", "LOG_COLUMNS", "COLUMN_NAMES",
           "make_mpc", "SPEED_SOURCES", "TrialLoop", "run_trial"]


@dataclass
class TrialResult:
    """What a trial returns: the per-tick log, the trial's measures and the fault/event log."""

    log: pd.DataFrame
    measures: dict
    events: pd.DataFrame
    condition: str
    seed: int
    participant: object = field(repr=False, default=None)

    def __post_init__(self) -> None:
        for name, want in (("log", "the per-tick log (a pandas DataFrame, LOG_COLUMNS)"),
                           ("events", "the event log (a pandas DataFrame: t, kind, detail)")):
            value = getattr(self, name)
            if not isinstance(value, pd.DataFrame):
                raise ValueError(f"TrialResult: {name} = {value!r:.80} is invalid: must be {want}, "
                                 f"not {_checks.kind(value)}")
        if not isinstance(self.measures, dict):
            raise ValueError(f"TrialResult: measures = {self.measures!r:.80} is invalid: must be a dict")
        if not isinstance(self.condition, str):
            raise ValueError(f"TrialResult: condition = {self.condition!r:.80} is invalid: must be a condition name "
                             "(a str such as 'C1')")
        _checks.seed(self.seed, "TrialResult: seed")


# --------------------------------------------------------------------------- the log, declared once
class _ColumnFields(NamedTuple):
    name: str
    unit: str
    description: str
    get: Callable


class Column(_ColumnFields):
    """One column of the trial log: its name, unit ("1": dimensionless, "-": a label), meaning,
    and how the loop fills it at the end of a tick (``get(loop)``): three non-empty strings and a
    callable."""

    __slots__ = ()

    def __new__(cls, name: str, unit: str, description: str, get: Callable):
        for arg, value in (("name", name), ("unit", unit), ("description", description)):
            if not isinstance(value, str) or not value:
                raise ValueError(f"Column: {arg} = {value!r:.80} is invalid: must be a non-empty string")
        if not callable(get):
            raise ValueError(f"Column {name!r}: get = {get!r:.80} is invalid: must be callable as get(loop)")
        return super().__new__(cls, name, unit, description, get)


def _xyz(prefix: str, what: str, vec: Callable) -> tuple[Column, ...]:
    return tuple(Column(f"{prefix}_{a}", "m", f"{what}, {a} (base frame)", lambda L, i=i: vec(L)[i])
                 for i, a in enumerate("xyz"))


def _hand_est(L: TrialLoop) -> np.ndarray:
    return L.p_hat if L.p_hat is not None else L.p_true


LOG_COLUMNS: tuple[Column, ...] = (
    Column("t", "s", "time of the tick", lambda L: L.t),
    Column("robot_phase", "-", "move | pick | place | done (after the tick)", lambda L: L.robot.phase),
    Column("path", "-", "key of the current path in hrc.paths.library", lambda L: L.robot.key),
    Column("s", "m", "arc length travelled on the current path", lambda L: L.robot.s),
    Column("S_R", "product", "robot progress, eq. (12), at the start of the tick", lambda L: L.S_R),
    Column("S_H", "product", "human progress, eq. (14) (held while the hand is unknown)", lambda L: L.S_H),
    Column("v", "1", "normalised path velocity last decided (v = 1 is v_phys m/s)", lambda L: L.v),
    Column("qdot_norm", "rad/s", "norm of the joint velocity sent to the cell", lambda L: float(np.linalg.norm(L.sent))),
    *_xyz("ee", "gripper position", lambda L: L.ee),
    *_xyz("hand", "true hand position", lambda L: L.p_true),
    *_xyz("hand_est", "hand estimate (true position while untracked)", _hand_est),
    Column("tracking", "bool", "the hand estimate is valid", lambda L: L.p_hat is not None),
    Column("T", "1", "computed trust, eq. (20)", lambda L: L.tstate.T),
    Column("P_R", "1", "robot performance, eq. (21)", lambda L: L.tstate.P_R),
    Column("P_H", "1", "human performance, eq. (22)", lambda L: L.tstate.P_H),
    Column("T_avg", "1", "running mean of T (Algorithm 2)", lambda L: L.tstate.T_avg),
    Column("v_h", "m/s", "measured hand velocity along the reference line (eq. 21)", lambda L: L.v_h),
    Column("I_S", "m", "safety index |x - p_h| (0 while the hand is unknown)",
           lambda L: float(L.I_S) if L.p_hat is not None else 0.0),
    Column("I_E", "product", "efficiency index S_R - S_H", lambda L: L.I_E),
    Column("expression", "-", "happy | worried | bored, from I_S and I_E", lambda L: L.expr),
    Column("emotion", "-", "the face shown to the worker ('' where no face is shown)",
           lambda L: L.expr if L.cond.faces else ""),
    Column("stop", "bool", "safety stop (worried): zero joint velocity", lambda L: L.stop),
    Column("distance", "m", "true gripper-hand distance", lambda L: float(np.linalg.norm(L.ee - L.p_true))),
    Column("c_r", "paths", "robot paths completed (eq. 12)", lambda L: L.robot.c_r),
    Column("c_h", "lines", "human reference lines travelled (eq. 14)", lambda L: L.hand.c_h),
    Column("parts_delivered", "parts", "robot parts placed in the shared workspace", lambda L: L.robot.parts_delivered),
    Column("human_phase", "-", "phase of the hand model", lambda L: L.hand.phase),
    Column("mpc_status", "-", "status of the last MPC solve ('none' before any, and in C1)", lambda L: L.status),
    *(Column(f"q_{j}", "rad", f"joint {j} before the tick's command", lambda L, i=i: L.q[i])
      for i, j in enumerate(baxter.JOINT_SUFFIXES)),
)
"""The trial log, column by column, in order."""
COLUMN_NAMES: tuple[str, ...] = tuple(c.name for c in LOG_COLUMNS)
_GETTERS = tuple(c.get for c in LOG_COLUMNS)


def _norm(x: np.ndarray) -> float:
    """|x|, as np.linalg.norm computes it for a float vector (sqrt of x.x), without its dispatch."""
    return math.sqrt(x.dot(x))


# --------------------------------------------------------------------------- the loop
class TrialLoop:
    """The closed loop of one trial: its blocks, and the values that flow between them in one tick.

    :meth:`tick` runs :meth:`sense`, :meth:`decide` (every ``Ts_mpc``) and :meth:`act`, then
    appends one log row (:data:`LOG_COLUMNS`). Built by :func:`run_trial` after it checked the
    arguments; ``mpc_factory(condition, params)`` builds the MPC (default :func:`make_mpc`)."""

    def __init__(self, participant, cond: Condition, seed: int, params: Params, trust_coeffs=None,
                 faults: Faults | None = None, human_model=None, products_before: int | None = None,
                 mpc_factory: Callable | None = None):
        from .. import human
        from ..cell import sim as cellmod

        if not isinstance(cond, Condition):
            raise ValueError(f"cond = {cond!r:.80} is invalid: must be an hrc.conditions.Condition, not "
                             f"{_checks.kind(cond)} (hrc.conditions.get(name) gives one; run_trial takes names)")
        params = _checks.params(params)
        _checks.seed(seed, "seed")
        _check_parts(participant, human_model, faults, mpc_factory)
        self.participant, self.cond, self.params, self.seed = participant, cond, params, int(seed)
        self.faults = faults = faults or Faults()
        c = params.control
        self.per_mpc = int(round(c.Ts_mpc / c.Ts_clik))
        streams = np.random.SeedSequence([int(seed), int(participant.index), conditions.seed_key(cond)]).spawn(5)
        rng_h, rng_m, rng_w, self.rng_f, _rng_c = (np.random.default_rng(s) for s in streams)
        self.events = Events()
        self.cell = cellmod.CellSim(params, seed=int(seed))
        self.cell.reset(initial_q(params))
        self.hand = human.Human(participant, params, rng_h, products_before) if human_model is None else human_model
        self.tracker = HandTracker(params, rng_m, faults, self.events)
        self.robot = Sequencer(self.cell, params, cond.trust_paths, self.events)
        a, b, cc = trust_coeffs if trust_coeffs is not None else (params.trust.a, params.trust.b, params.trust.c)
        self.coeffs = (a, b, cc)
        self.tstate = trust.TrustState(params, a, b, cc, T0=faults.T0)
        self.speed = make_speed(cond, params, participant=participant, hand=self.hand, rng=rng_w, events=self.events,
                                coeffs=self.coeffs, fail_rate=faults.mpc_fail_rate, rng_fail=self.rng_f,
                                mpc_factory=mpc_factory)
        self.lim_v = baxter.limits()["velocity"]
        self.robot.start_path(self.tstate.T_avg, self.cell.arm_q())
        self.v = self.speed.first()
        self.t, self.expr, self.stop = 0.0, "happy", False
        self.S_H = self.v_h = 0.0
        self.status = "none"
        self.human_done_t = self.robot_done_t = None
        self.rows: list[tuple] = []

    def sense(self) -> None:
        """Hand, motion capture and progress; the safety and efficiency indices (Section IV-D), every
        tick, an unknown hand counting as unsafe."""
        from .. import human

        t, params, robot, hand = self.t, self.params, self.robot, self.hand
        self.ee = ee = self.cell.ee_pos()
        ctx = human.HumanContext(t=t, parts_delivered=robot.parts_delivered, robot_ee=ee,
                                 emotion=self.expr if self.cond.faces else "none")
        self.p_true = hand.step(params.control.Ts_clik, ctx)
        self.cell.set_hand(self.p_true)
        self.p_hat = p_hat = self.tracker.tick(t, self.p_true)
        self.p0, self.pf = hand.line
        if p_hat is not None:
            self.S_H = progress.human_progress(p_hat, self.p0, self.pf, hand.c_h, params.task.h)
        self.S_R = robot.S_R
        self.I_S = emotion.safety_index(ee, p_hat)
        self.I_E = emotion.efficiency_index(self.S_R, self.S_H)
        self.expr = emotion.expression(self.I_S, self.I_E, params.emotion.L_S, params.emotion.L_E)
        stop = self.expr == "worried" and robot.phase != "done"
        if stop and not self.stop:
            self.events.add(t, "safety_stop", "tracking lost" if p_hat is None else f"I_S = {self.I_S:.3f} m")
        self.stop = stop

    def decide(self) -> None:
        """v from the condition's speed source, then the trust simulator: P(k+1) from the tick-k
        quantities and the v(k) just decided."""
        line = (self.pf - self.p0) / max(np.linalg.norm(self.pf - self.p0), 1e-9)
        self.v_h = self.tracker.velocity_along(line)       # v_h(k) of eq. (21), measured (filtered)
        sp, ts = self.speed, self.tstate
        N = sp.horizon                                      # the MPC's horizon; 0: the wheel reads no forecast
        fc = self.tracker.forecast(N, every=self.per_mpc) if N else None
        g = self.robot.gains(N, ts.T_avg) if N else None
        self.v = sp.decide(SpeedInputs(self.t, self.v, self.S_R, self.S_H, self.v_h, line, self.p0, self.pf,
                                       self.hand.c_h, self.p_hat is not None, ts.T, ts.P_R, ts.P_H, fc, g))
        self.status = sp.status
        self.tstate.update(self.S_R, self.S_H, self.v, self.v_h, hold_P_R=self.robot.phase != "move")

    def act(self) -> None:
        """CLIK at v (zero joint velocity while stopped), the physics, and who has finished."""
        t, robot, events = self.t, self.robot, self.events
        self.q = self.cell.arm_q()
        qdot = robot.tick(self.q, self.v, self.stop, self.tstate.T_avg, t) * self.faults.qdot_scale
        if np.any(np.abs(qdot) > self.lim_v):
            events.add(t, "qdot_clipped", f"max |qdot|/limit = {np.max(np.abs(qdot) / self.lim_v):.2f}")
        self.sent = self.cell.step(qdot)
        if robot.phase == "done" and self.robot_done_t is None:
            self.robot_done_t = t
        if self.hand.done and self.human_done_t is None:
            self.human_done_t = t
            events.add(t, "human_done", f"{self.hand.products_done} products assembled")

    @property
    def finished(self) -> bool:
        return self.human_done_t is not None and self.robot_done_t is not None

    def tick(self, k: int) -> bool:
        """Tick ``k`` (an integer >= 0, t = k Ts_clik); returns whether the trial is over (robot and worker done)."""
        _checks.integer(k, "k", 0)                  # fast path: an int >= 0
        self.t = k * self.params.control.Ts_clik
        self.sense()
        if k % self.per_mpc == 0:
            self.decide()
        self.act()
        self.rows.append(self.log_row())
        return self.finished

    def log_row(self) -> tuple:
        """The tick's log row: the values of :data:`LOG_COLUMNS` in their order, written out in one
        function (what the columns' ``get(loop)`` return, a few times cheaper than 41 calls a tick)."""
        robot, ts, hand, ee, p = self.robot, self.tstate, self.hand, self.ee, self.p_true
        tracked = self.p_hat is not None
        d = ee - p
        return (self.t, robot.phase, robot.key, robot.s, self.S_R, self.S_H, self.v, _norm(self.sent),
                *ee, *p, *(self.p_hat if tracked else p), tracked, ts.T, ts.P_R, ts.P_H, ts.T_avg, self.v_h,
                float(self.I_S) if tracked else 0.0, self.I_E, self.expr, self.expr if self.cond.faces else "",
                self.stop, math.sqrt(d.dot(d)), robot.c_r, hand.c_h, robot.parts_delivered, hand.phase, self.status,
                *self.q)

    def run(self, max_time: float) -> TrialResult:
        """Tick until both are done or ``max_time`` s (at least one tick, Ts_clik) have passed; the
        log, measures and events."""
        _check_max_time(max_time, self.params)
        wall0 = time.perf_counter()
        for k in range(int(round(max_time / self.params.control.Ts_clik))):
            if self.tick(k):
                break
        return self.result(max_time, time.perf_counter() - wall0)

    def result(self, max_time: float, wall_time: float) -> TrialResult:
        """The :class:`TrialResult` of the ticks run so far (a ``timeout`` event unless finished);
        :meth:`run` calls it, and so does a caller that paces the ticks itself (:mod:`hrc.play.server`).
        ``max_time`` (s, > 0) is the limit the ticks ran under; ``wall_time`` (s, >= 0) what they took."""
        _checks.positive(max_time, "max_time", "s")
        _checks.nonnegative(wall_time, "wall_time", "s")
        if not self.finished:
            self.events.add(self.t, "timeout", f"trial stopped at max_time = {max_time} s")
        frame = pd.DataFrame(self.rows, columns=list(COLUMN_NAMES))
        ev, sp = self.events.frame(), self.speed
        measures = _measures(frame, ev, self.params, self.cond.name, sp.wheel, self.human_done_t, self.robot_done_t,
                             self.finished, list(sp.solve_times), sp.fallbacks, sp.slack_ticks, self.tracker.dropped,
                             binding_ticks=sp.binding_ticks, relaxed_ticks=sp.relaxed_ticks)
        measures["wall_time_s"] = float(wall_time)
        return TrialResult(log=frame, measures=measures, events=ev, condition=self.cond.name, seed=self.seed,
                           participant=self.participant)


def _measures(rows: pd.DataFrame, ev: pd.DataFrame, params: Params, condition: str, wheel,
              human_done_t: float | None, robot_done_t: float | None, finished: bool,
              solve_times: list, fallbacks: int, slack_ticks: int, dropped: int, *,
              binding_ticks: int = 0, relaxed_ticks: int = 0) -> dict:
    """The trial's measures from its log ``rows``, events ``ev`` and the speed source's bookkeeping.

    ``trust_binding_share`` and ``trust_relaxed_share`` are the shares of the trial's MPC solves
    (one per 10 Hz tick) at which eq. (23)'s trust constraint was binding or relaxed
    (:func:`hrc.trial.speed.constraint_state`). C1 and C2 have no trust constraint, so no tick of theirs
    binds or relaxes it: both are 0.0 there (0 ticks of the trial's ticks; not NaN, so the study
    and class tables stay finite, as their checks require; read them per condition, C3 and C4)."""
    dt = params.control.Ts_clik
    n_solves = len(solve_times)
    moving = rows["robot_phase"].eq("move") & (rows["t"] <= (robot_done_t if robot_done_t is not None else np.inf))
    return {
        "condition": condition,
        "finished": bool(finished),
        "v_avg": float(rows.loc[moving, "v"].mean()) if moving.any() else 0.0,
        "assembly_time_s": float(human_done_t if human_done_t is not None else rows["t"].iloc[-1]),
        "robot_time_s": float(robot_done_t if robot_done_t is not None else rows["t"].iloc[-1]),
        "wheel_changes": int(len(wheel.changes)) if wheel is not None else 0,
        "wait_human_s": float(rows["human_phase"].eq("wait").sum() * dt),
        "wait_robot_s": float((moving & (rows["qdot_norm"] < 1e-6)).sum() * dt),
        "rms_sync": float(np.sqrt(np.mean((rows["S_R"] - rows["S_H"]) ** 2))),
        "safety_stops": int((rows["stop"].astype(int).diff().fillna(rows["stop"].iloc[0]) > 0).sum()),
        "time_stopped_s": float(rows["stop"].sum() * dt),
        "time_worried_s": float(rows["expression"].eq("worried").sum() * dt),
        "time_bored_s": float(rows["expression"].eq("bored").sum() * dt),
        "min_distance_m": float(rows["distance"].min()),
        "mean_trust": float(rows["T"].mean()),
        "mpc_solve_ms_median": float(np.median(solve_times) * 1e3) if solve_times else 0.0,
        "mpc_fallbacks": int(fallbacks),
        "trust_slack_ticks": int(slack_ticks),
        "trust_binding_share": float(binding_ticks / n_solves) if n_solves else 0.0,
        "trust_relaxed_share": float(relaxed_ticks / n_solves) if n_solves else 0.0,
        "mocap_dropped_frames": int(dropped),
        "n_events": int(len(ev)),
    }


def _check_max_time(max_time, params: Params) -> None:
    baxter.check_number(max_time, "max_time", f"must be a finite number >= Ts_clik = {params.control.Ts_clik} s "
                        "(one control tick)", lambda x: x >= params.control.Ts_clik)


def _check_parts(participant, human_model, faults, mpc_factory) -> None:
    """The trial's participant or hand model, its faults and its MPC factory (run_trial's and TrialLoop's)."""
    from .. import human

    if human_model is None and not isinstance(participant, human.Participant):
        raise ValueError(f"participant = {participant!r} is invalid: must be an hrc.human.Participant "
                         "(or pass human_model)")
    if human_model is not None and not isinstance(human_model, human.HandModel):
        raise ValueError(f"human_model = {human_model!r} is invalid: must implement hrc.human.HandModel "
                         "(step(dt, ctx), line, c_h, phase, done, products_done)")
    if faults is not None and not isinstance(faults, Faults):
        raise ValueError(f"faults = {faults!r} is invalid: must be an hrc.trial.loop.Faults (or None)")
    if mpc_factory is not None and not callable(mpc_factory):
        raise ValueError(f"mpc_factory = {mpc_factory!r:.80} is invalid: must be callable as "
                         "mpc_factory(condition, params) (or None: make_mpc)")


def _check_args(participant, condition, seed, params, max_time, human_model, faults, mpc_factory) -> Condition:
    cond = conditions.get(condition)
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r} is invalid: must be an hrc.params.Params")
    _checks.seed(seed, "seed")     # an integer >= 0, not a bool
    _check_max_time(max_time, params)
    _check_parts(participant, human_model, faults, mpc_factory)
    return cond


def run_trial(participant, condition: str, seed: int, params: Params = DEFAULT, *,
              trust_coeffs: tuple | None = None, faults: Faults | None = None,
              max_time: float = 600.0, human_model=None, products_before: int | None = None,
              mpc_factory: Callable | None = None) -> TrialResult:
    """Run one closed-loop trial; return its per-tick log, its measures and its events.

    ``condition`` is a name, "C1".."C4", or an :class:`hrc.conditions.Condition`. ``trust_coeffs``
    are the (a, b, c) the controller uses (identified in training; default: the population values
    of ``params.trust``). The participant's own true coefficients drive only their reports.
    ``faults`` injects faults for reliability tests. ``human_model`` replaces the synthetic hand by
    any :class:`hrc.human.HandModel` (``step(dt, ctx)``, ``line``, ``c_h``, ``phase``, ``done``,
    ``products_done``; optionally ``use_wheel``), e.g. a scripted hand trajectory.
    ``products_before`` is how many products the worker has assembled before this trial
    (practice, ``hrc.human.Human.practice``; default: the training block). ``mpc_factory(condition,
    params)``, called with the :class:`~hrc.conditions.Condition` and ``params``, builds the MPC of
    C2-C4 (default :func:`make_mpc`): a hook for measuring or instrumenting the controller
    (``hrc.book.bench.recording_mpc_factory``) without touching :mod:`hrc.nmpc.problems`.
    """
    cond = _check_args(participant, condition, seed, params, max_time, human_model, faults, mpc_factory)
    if trust_coeffs is not None:
        trust.check_coeffs(trust_coeffs, "trust_coeffs")    # three numbers (a, b, c) in TrustState's domain
    loop = TrialLoop(participant, cond, seed, params, trust_coeffs=trust_coeffs, faults=faults,
                     human_model=human_model, products_before=products_before, mpc_factory=mpc_factory)
    return loop.run(max_time)
