"""One closed-loop trial of one participant under one condition (Algorithm 2, Section V).

This is the only module that knows every block of Fig. 8. One tick of the loop (100 Hz,
:class:`TrialLoop`):

    sense:  hand (human) -> motion capture -> RLS -> S_H ;  q -> FK -> S_R ;  I_S, I_E -> face, stop
    decide: every Ts_mpc (10 Hz): the speed source -> v, then the trust simulator (P_R, P_H, T)
    act:    CLIK(path, v or 0 when stopped) -> qdot -> physics (5 steps of 2 ms) -> one log row

What a condition means (Section V-A) is data, :mod:`hrc.conditions`: the speed source (the
worker's wheel in C1, the pHRI MPC of eq. (15) in C2, the trust MPC of eq. (23) in C3 and C4),
trust-based path selection (C3, C4), the faces the worker sees and reacts to (C4). The safety stop
(I_S <= L_S -> zero joint velocity) is active in every condition: a collaborative robot's
protective stop is not a feature one switches off; the face that explains it is shown in C4 only.

The log's columns, with their units, are declared once in :data:`LOG_COLUMNS`.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pandas as pd

from . import _checks, baxter, conditions, emotion, path_selection, paths, progress, trust
from .conditions import CONDITIONS, Condition
from .params import DEFAULT, Params

log = logging.getLogger(__name__)

__all__ = ["CONDITIONS", "TRACKING_LOST_FRAMES", "Faults", "TrialResult", "Column", "LOG_COLUMNS", "COLUMN_NAMES",
           "make_mpc", "TrialLoop", "run_trial"]

TRACKING_LOST_FRAMES = 3
"""Frames without a valid motion-capture sample after which the hand counts as unknown (unsafe)."""


@dataclass(frozen=True)
class Faults:
    """Faults injected into a trial (reliability tests). All off by default."""

    dropout: float = 0.0            # extra fraction of motion-capture frames lost
    blackout: tuple | None = None   # (t_start, duration) with no motion capture at all
    outlier_rate: float = 0.0       # fraction of frames displaced by ``outlier_size``
    outlier_size: float = 1.0       # m
    nan_rate: float = 0.0           # fraction of frames delivered as NaN
    T0: float | None = None         # start trust (e.g. below T_min: infeasible hard constraint)
    mpc_fail_rate: float = 0.0      # fraction of MPC solves forced to fail
    qdot_scale: float = 1.0         # scales the CLIK command (beyond the limits when large)

    def __post_init__(self) -> None:
        def number(name, val, ok, rule):
            return baxter.check_number(val, f"Faults.{name}", rule, ok)

        for name in ("dropout", "outlier_rate", "nan_rate", "mpc_fail_rate"):
            number(name, getattr(self, name), lambda x: 0.0 <= x <= 1.0, "must lie in [0, 1]")
        number("qdot_scale", self.qdot_scale, lambda x: x >= 0, "must be finite and >= 0")
        number("outlier_size", self.outlier_size, lambda x: x >= 0, "must be finite and >= 0 (m)")
        if self.T0 is not None:
            number("T0", self.T0, lambda x: 0.0 <= x <= 1.0, "must lie in [0, 1] (a trust value) or be None")
        if self.blackout is not None:
            b = self.blackout
            if isinstance(b, (str, bytes, dict)) or not (hasattr(b, "__len__") and len(b) == 2):
                raise ValueError(f"Faults.blackout = {b!r} is invalid: must be (t_start, duration >= 0)")
            b = (number("blackout", b[0], lambda x: x >= 0, "must be (t_start >= 0, duration >= 0)"),
                 number("blackout", b[1], lambda x: x >= 0, "must be (t_start >= 0, duration >= 0)"))
            if not isinstance(self.blackout, tuple):      # a list or array: kept as the tuple it means
                object.__setattr__(self, "blackout", b)


@dataclass
class TrialResult:
    """What a trial returns: the per-tick log, the trial's measures and the fault/event log."""

    log: pd.DataFrame
    measures: dict
    events: pd.DataFrame
    condition: str
    seed: int
    participant: object = field(repr=False, default=None)


class _Events:
    def __init__(self):
        self.rows: list[tuple] = []

    def add(self, t: float, kind: str, detail: str = "") -> None:
        self.rows.append((round(t, 4), kind, detail))
        log.debug("t=%.2f %s %s", t, kind, detail)

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=["t", "kind", "detail"])


class _HandTracker:
    """Motion capture + hand-velocity filter + RLS, with the fault injection and the 'tracking lost' rule."""

    def __init__(self, params: Params, rng: np.random.Generator, faults: Faults, events: _Events):
        from . import human, rls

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
        if not np.isfinite(p).all():
            self.events.add(t, "mocap_nan", "frame with NaN rejected")
            return False
        if self.last is not None:
            max_jump = 3.0 * (self.age + 1) * self.dt + 0.05  # 3 m/s hand plus 5 cm slack
            if np.linalg.norm(p - self.last) > max_jump:
                self.events.add(t, "mocap_outlier", f"jump of {np.linalg.norm(p - self.last):.2f} m rejected")
                return False
        return True

    def tick(self, t: float, p_true: np.ndarray):
        p = self._corrupt(t, self.mocap.measure(p_true))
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

    def velocity_along(self, line: np.ndarray) -> float:
        """v_h(k) of eq. (21): the measured (filtered) hand velocity along î_h; 0 while the hand is unknown."""
        if self.estimate() is None:
            return 0.0
        return float(line @ self.rls.measured_velocity)


class _Robot:
    """Algorithm 2's sequence: paths chosen at each end, picks and places, c_r counted."""

    def __init__(self, cell, params: Params, trust_paths: bool, events: _Events):
        from . import kinematics

        self.cell, self.params, self.events = cell, params, events
        self.library = paths.library(params)
        self.trust_paths = bool(trust_paths)  # Algorithm 2's trust-based path selection (Condition.trust_paths)
        self.clik = kinematics.Clik(params)
        self.c_r = 0
        self.parts_delivered = 0
        self.total = 2 * params.task.r * params.task.N_p
        self.phase = "move"
        self.pause_left = 0.0
        self.carrying = None
        self.key = None
        self.s = 0.0
        self.path = None

    def start_path(self, T_avg: float, q) -> None:
        forward = self.c_r % 2 == 0  # even c_r: at the shared workspace, next stop the robot bin
        if self.trust_paths:
            self.key = (path_selection.choose_path_fwd if forward else path_selection.choose_path_bwd)(T_avg, self.params)
        else:
            self.key = "fwd_efficient" if forward else "bwd_efficient"
        self.path = self.library[self.key]
        self.clik.start(self.path, q)
        self.s = 0.0
        self.phase = "move"

    @property
    def S_R(self) -> float:
        length = self.path.length if self.path is not None else 1.0
        return progress.robot_progress(min(self.s, length), length, self.c_r, self.params.task.r)

    def _planned(self, n: int, T_avg: float) -> tuple[float, float]:
        """(length, pause at its end) of path number ``n`` (forward when even), chosen as now."""
        if n == self.c_r and self.phase == "move":
            key = self.key
        elif self.trust_paths:
            key = (path_selection.choose_path_fwd if n % 2 == 0 else path_selection.choose_path_bwd)(T_avg, self.params)
        else:
            key = "fwd_efficient" if n % 2 == 0 else "bwd_efficient"
        task = self.params.task
        return self.library[key].length, task.t_pick if n % 2 == 0 else task.t_place

    def gains(self, N: int, T_avg: float) -> np.ndarray:
        """Gains of eq. (13) over the MPC horizon (``nmpc.gain_vector``): zero while pausing; the
        pause and the next path are the ones Algorithm 2 would take with the trust of now."""
        from . import nmpc

        if self.phase == "done":
            return np.zeros(N)
        n = self.c_r                      # the path under way, or the one that follows this pause
        length, pause = self._planned(n, T_avg)
        moving = self.phase == "move"
        final = n + 1 >= self.total
        nxt = None if final else self._planned(n + 1, T_avg)[0]
        return nmpc.gain_vector(length, max(length - self.s, 0.0) if moving else length, self.params,
                                pause_left=0.0 if moving else max(self.pause_left, 0.0), pause=pause,
                                next_length=nxt, N=N, final=final)

    def part_name(self) -> str:
        from .cell import PARTS

        robot_parts = [p for p in PARTS if p != "face_plate"]
        k = self.parts_delivered
        return f"{robot_parts[k % len(robot_parts)]}_{k // len(robot_parts)}"

    def tick(self, q, v: float, stop: bool, T_avg: float, t: float):
        """One 100 Hz tick: returns the joint velocity command."""
        dt = self.params.control.Ts_clik
        if self.phase == "done":
            return np.zeros(7)
        if self.phase in ("pick", "place"):
            self.pause_left -= dt
            if self.pause_left <= 1e-9:
                self._finish_pause(t)
                if self.phase != "done":
                    self.start_path(T_avg, q)
            return np.zeros(7)
        qdot, s, done = self.clik.tick(q, 0.0 if stop else v)
        self.s = s
        if stop:
            return np.zeros(7)
        if done:
            self.c_r += 1
            self.s = 0.0
            at_bin = self.c_r % 2 == 1
            self.phase = "pick" if at_bin else "place"
            self.pause_left = self.params.task.t_pick if at_bin else self.params.task.t_place
            return np.zeros(7)
        return qdot

    def _finish_pause(self, t: float) -> None:
        if self.phase == "pick":
            self.carrying = self.part_name()
            self.cell.attach(self.carrying)
            self.events.add(t, "pick", self.carrying)
        else:
            if self.carrying is not None:
                self.cell.release(self.carrying)
                self.events.add(t, "place", self.carrying)
            self.carrying = None
            self.parts_delivered += 1
        if self.c_r >= self.total:
            self.phase = "done"
            self.events.add(t, "robot_done", f"{self.parts_delivered} parts delivered")


# --------------------------------------------------------------------------- the speed decision
def make_mpc(condition: Condition, params: Params):
    """The MPC of an autonomous condition: :class:`hrc.nmpc.PHRIMPC` (eq. 15) or :class:`hrc.nmpc.TrustMPC`
    (eq. 23). The default ``mpc_factory`` of :func:`run_trial`; a replacement takes the same two
    arguments and returns an object with that class's ``solve`` and ``fail_next``."""
    from . import nmpc

    return nmpc.TrustMPC(params) if conditions.get(condition).uses_trust else nmpc.PHRIMPC(params)


class _WheelSpeed:
    """C1: the participant sets v on Baxter's wrist wheel (:class:`hrc.human.SpeedWheel`), or, when
    the hand model has a ``wheel_speed()`` method (a person playing, :mod:`hrc.play`), v is what
    that returns (a wheel turned by a real hand: each change is logged in ``wheel.changes``)."""

    solve_times: tuple = ()
    fallbacks = slack_ticks = 0

    def __init__(self, loop: TrialLoop, rng: np.random.Generator, mpc_factory=None):
        from . import human

        self.wheel = human.SpeedWheel(loop.participant, rng, loop.params)
        self.hand_pays = isinstance(loop.hand, human.WheelHand)  # a wheel turn costs the worker task time
        self.player = getattr(loop.hand, "wheel_speed", None)   # a real hand on the wheel (hrc.play)
        if not callable(self.player):
            self.player = None

    def _played(self, t: float, v_prev: float | None) -> float:
        v = _checks.in_range(self.player(), "wheel_speed()", 0.0, 1.0, "normalised path velocity")
        if v_prev is None or abs(v - v_prev) > 1e-12:
            self.wheel.changes.append((float(t), v))
        return v

    def first(self) -> float:
        if self.player is not None:
            return self._played(0.0, None)
        return self.wheel.update(0.0, 0.0, 0.0, 0.0)

    def decide(self, L: TrialLoop, line: np.ndarray) -> float:
        if self.player is not None:
            return self._played(L.t, L.v)
        n_changes = len(self.wheel.changes)
        v = self.wheel.update(L.t, L.S_R, L.S_H, L.v)
        if len(self.wheel.changes) > n_changes and self.hand_pays:
            L.hand.use_wheel()
        return v


class _MPCSpeed:
    """C2-C4: the S_H forecast and the gains the MPC needs, injected failures, the solve's bookkeeping."""

    wheel = None

    def __init__(self, loop: TrialLoop, rng: np.random.Generator, mpc_factory=None):
        self.ctrl = (mpc_factory or make_mpc)(loop.cond, loop.params)
        self.solve_times: list[float] = []
        self.fallbacks = self.slack_ticks = 0

    def first(self) -> float:
        return 0.0

    def decide(self, L: TrialLoop, line: np.ndarray) -> float:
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


class _PHRISpeed(_MPCSpeed):
    """C2: eq. (15), progress synchronisation only."""

    def _solve(self, L: TrialLoop, S_H_fc, fc, line, g):
        return self.ctrl.solve(L.S_R, S_H_fc, g)


class _TrustSpeed(_MPCSpeed):
    """C3, C4: eq. (23), synchronisation under the trust constraint T >= T_min (soft, with slack)."""

    _slack_prev = False

    def _solve(self, L: TrialLoop, S_H_fc, fc, line, g):
        # v_h(k) measured, then the forecast's mean speed over each later step
        N, Ts = L.params.mpc.N, L.params.control.Ts_mpc
        vh_fc = np.zeros(N) if L.p_hat is None else np.r_[L.v_h, np.diff(fc, axis=0) @ line / Ts]
        ts, (a, b, c) = L.tstate, L.coeffs
        res = self.ctrl.solve(L.S_R, L.S_H, S_H_fc, vh_fc, ts.T, ts.P_R, ts.P_H, a, b, c, g)
        if res.slack > 1e-6 and not self._slack_prev:
            L.events.add(L.t, "trust_slack", f"T >= T_min relaxed by {res.slack:.3f}")
        self._slack_prev = res.slack > 1e-6
        self.slack_ticks += int(self._slack_prev)
        return res


SPEED_SOURCES = {"wheel": _WheelSpeed, "phri_mpc": _PHRISpeed, "trust_mpc": _TrustSpeed}
"""The speed decision of each :attr:`hrc.conditions.Condition.speed`."""


# --------------------------------------------------------------------------- the log, declared once
class Column(NamedTuple):
    """One column of the trial log: its name, unit ("1": dimensionless, "-": a label), meaning,
    and how the loop fills it at the end of a tick (``get(loop)``)."""

    name: str
    unit: str
    description: str
    get: Callable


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


# --------------------------------------------------------------------------- the loop
def _initial_q(params: Params):
    """Algorithm 2, line 1: move to the shared workspace (IK to the start of the forward path)."""
    from . import kinematics

    start = paths.library(params)["fwd_efficient"].position(0.0)
    q, err = kinematics.solve_ik(start, q0=baxter.NEUTRAL)
    if err > 1e-4:
        raise RuntimeError(f"the start of the forward path is not reachable (IK error {err:.2e})")
    return q


class TrialLoop:
    """The closed loop of one trial: its blocks, and the values that flow between them in one tick.

    :meth:`tick` runs :meth:`sense`, :meth:`decide` (every ``Ts_mpc``) and :meth:`act`, then
    appends one log row (:data:`LOG_COLUMNS`). Built by :func:`run_trial` after it checked the
    arguments; ``mpc_factory(condition, params)`` builds the MPC (default :func:`make_mpc`)."""

    def __init__(self, participant, cond: Condition, seed: int, params: Params, trust_coeffs=None,
                 faults: Faults | None = None, human_model=None, products_before: int | None = None,
                 mpc_factory: Callable | None = None):
        from . import cell as cellmod
        from . import human

        self.participant, self.cond, self.params, self.seed = participant, cond, params, int(seed)
        self.faults = faults = faults or Faults()
        c = params.control
        self.per_mpc = int(round(c.Ts_mpc / c.Ts_clik))
        streams = np.random.SeedSequence([int(seed), int(participant.index), conditions.index(cond)]).spawn(5)
        rng_h, rng_m, rng_w, self.rng_f, _rng_c = (np.random.default_rng(s) for s in streams)
        self.events = _Events()
        self.cell = cellmod.CellSim(params, seed=int(seed))
        self.cell.reset(_initial_q(params))
        self.hand = human.Human(participant, params, rng_h, products_before) if human_model is None else human_model
        self.tracker = _HandTracker(params, rng_m, faults, self.events)
        self.robot = _Robot(self.cell, params, cond.trust_paths, self.events)
        a, b, cc = trust_coeffs if trust_coeffs is not None else (params.trust.a, params.trust.b, params.trust.c)
        self.coeffs = (a, b, cc)
        self.tstate = trust.TrustState(params, a, b, cc, T0=faults.T0)
        self.speed = SPEED_SOURCES[cond.speed](self, rng_w, mpc_factory)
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
        from . import human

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
        self.v = self.speed.decide(self, line)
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
        """Tick ``k`` (t = k Ts_clik); returns whether the trial is over (robot and worker done)."""
        self.t = k * self.params.control.Ts_clik
        self.sense()
        if k % self.per_mpc == 0:
            self.decide()
        self.act()
        self.rows.append(tuple(get(self) for get in _GETTERS))
        return self.finished

    def run(self, max_time: float) -> TrialResult:
        """Tick until both are done or ``max_time`` s have passed; the log, measures and events."""
        wall0 = time.perf_counter()
        for k in range(int(round(max_time / self.params.control.Ts_clik))):
            if self.tick(k):
                break
        return self.result(max_time, time.perf_counter() - wall0)

    def result(self, max_time: float, wall_time: float) -> TrialResult:
        """The :class:`TrialResult` of the ticks run so far (a ``timeout`` event unless finished);
        :meth:`run` calls it, and so does a caller that paces the ticks itself (:mod:`hrc.play`)."""
        if not self.finished:
            self.events.add(self.t, "timeout", f"trial stopped at max_time = {max_time} s")
        frame = pd.DataFrame(self.rows, columns=list(COLUMN_NAMES))
        ev, sp = self.events.frame(), self.speed
        measures = _measures(frame, ev, self.params, self.cond.name, sp.wheel, self.human_done_t, self.robot_done_t,
                             self.finished, list(sp.solve_times), sp.fallbacks, sp.slack_ticks, self.tracker.dropped)
        measures["wall_time_s"] = float(wall_time)
        return TrialResult(log=frame, measures=measures, events=ev, condition=self.cond.name, seed=self.seed,
                           participant=self.participant)


def _measures(rows: pd.DataFrame, ev: pd.DataFrame, params: Params, condition: str, wheel,
              human_done_t: float | None, robot_done_t: float | None, finished: bool,
              solve_times: list, fallbacks: int, slack_ticks: int, dropped: int) -> dict:
    dt = params.control.Ts_clik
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
        "mocap_dropped_frames": int(dropped),
        "n_events": int(len(ev)),
    }


def _check_args(participant, condition, seed, params, max_time, human_model, faults) -> Condition:
    from . import human

    cond = conditions.get(condition)
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r} is invalid: must be an hrc.params.Params")
    _checks.seed(seed, "seed")     # an integer >= 0, not a bool
    baxter.check_number(max_time, "max_time", f"must be a finite number >= Ts_clik = {params.control.Ts_clik} s "
                        "(one control tick)", lambda x: x >= params.control.Ts_clik)
    if human_model is None and not isinstance(participant, human.Participant):
        raise ValueError(f"participant = {participant!r} is invalid: must be an hrc.human.Participant "
                         "(or pass human_model)")
    if human_model is not None and not isinstance(human_model, human.HandModel):
        raise ValueError(f"human_model = {human_model!r} is invalid: must implement hrc.human.HandModel "
                         "(step(dt, ctx), line, c_h, phase, done, products_done)")
    if faults is not None and not isinstance(faults, Faults):
        raise ValueError(f"faults = {faults!r} is invalid: must be an hrc.trial.Faults (or None)")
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
    (``hrc.bench.recording_mpc_factory``) without touching :mod:`hrc.nmpc`.
    """
    cond = _check_args(participant, condition, seed, params, max_time, human_model, faults)
    if trust_coeffs is not None:
        trust.check_coeffs(trust_coeffs, "trust_coeffs")    # three numbers (a, b, c) in TrustState's domain
    loop = TrialLoop(participant, cond, seed, params, trust_coeffs=trust_coeffs, faults=faults,
                     human_model=human_model, products_before=products_before, mpc_factory=mpc_factory)
    return loop.run(max_time)
