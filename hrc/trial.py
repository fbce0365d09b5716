"""One closed-loop trial of one participant under one condition (Algorithm 2, Section V).

This is the only module that knows every block of Fig. 8. One tick of the loop (100 Hz):

    hand (human) -> motion capture -> RLS -> S_H ;  q -> FK -> S_R
    every 10th tick: trust (P_R, P_H, T), MPC or speed wheel -> v
    every tick: safety index -> stop ; CLIK(path, v or 0) -> qdot -> physics (5 steps of 2 ms)

The conditions (Section V-A): C1 manual speed wheel; C2 pHRI MPC, eq. (15); C3 trust MPC,
eq. (23), with trust-based path selection; C4 as C3 with the faces displayed and the worker
reacting to them. The safety stop (I_S <= L_S -> zero joint velocity) is active in every
condition: a collaborative robot's protective stop is not a feature one switches off; the
face that explains it is shown in C4 only.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import baxter, emotion, path_selection, paths, progress, trust
from .params import DEFAULT, Params

log = logging.getLogger(__name__)

CONDITIONS = ("C1", "C2", "C3", "C4")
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
            baxter.check_number(val, f"Faults.{name}", rule, ok)

        for name in ("dropout", "outlier_rate", "nan_rate", "mpc_fail_rate"):
            number(name, getattr(self, name), lambda x: 0.0 <= x <= 1.0, "must lie in [0, 1]")
        number("qdot_scale", self.qdot_scale, lambda x: x >= 0, "must be finite and >= 0")
        number("outlier_size", self.outlier_size, lambda x: x >= 0, "must be finite and >= 0 (m)")
        if self.T0 is not None:
            number("T0", self.T0, lambda x: 0.0 <= x <= 1.0, "must lie in [0, 1] (a trust value) or be None")
        if self.blackout is not None:
            b = self.blackout
            if not (isinstance(b, tuple) and len(b) == 2):
                raise ValueError(f"Faults.blackout = {b!r} is invalid: must be (t_start, duration >= 0)")
            number("blackout", b[0], lambda x: x >= 0, "must be (t_start >= 0, duration >= 0)")
            number("blackout", b[1], lambda x: x >= 0, "must be (t_start >= 0, duration >= 0)")


@dataclass
class TrialResult:
    """What a trial returns: the per-tick log, the trial's measures and the fault/event log."""

    log: pd.DataFrame
    measures: dict
    events: pd.DataFrame
    condition: str
    seed: int
    participant: object = field(repr=False, default=None)


def _check_condition(condition: str) -> str:
    if condition not in CONDITIONS:
        raise ValueError(f"condition = {condition!r} is invalid: must be one of {', '.join(CONDITIONS)}")
    return condition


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

    def __init__(self, cell, params: Params, condition: str, events: _Events):
        from . import kinematics

        self.cell, self.params, self.events = cell, params, events
        self.library = paths.library(params)
        self.trust_paths = condition in ("C3", "C4")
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


def _controller(condition: str, params: Params, participant, rng):
    """The speed source of a condition: the wheel (C1), the pHRI MPC (C2) or the trust MPC (C3, C4)."""
    from . import human, nmpc

    if condition == "C1":
        return human.SpeedWheel(participant, rng, params)
    if condition == "C2":
        return nmpc.PHRIMPC(params)
    return nmpc.TrustMPC(params)


def _initial_q(params: Params):
    """Algorithm 2, line 1: move to the shared workspace (IK to the start of the forward path)."""
    from . import kinematics

    start = paths.library(params)["fwd_efficient"].position(0.0)
    q, err = kinematics.solve_ik(start, q0=baxter.NEUTRAL)
    if err > 1e-4:
        raise RuntimeError(f"the start of the forward path is not reachable (IK error {err:.2e})")
    return q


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


def run_trial(participant, condition: str, seed: int, params: Params = DEFAULT, *,
              trust_coeffs: tuple | None = None, faults: Faults | None = None,
              max_time: float = 600.0, human_model=None, products_before: int | None = None) -> TrialResult:
    """Run one closed-loop trial; return its per-tick log, its measures and its events.

    ``trust_coeffs`` are the (a, b, c) the controller uses (identified in training; default:
    the population values of ``params.trust``). The participant's own true coefficients drive
    only their reports. ``faults`` injects faults for reliability tests. ``human_model``
    replaces the synthetic hand by any object with the interface of ``hrc.human.Human``
    (``step(dt, ctx)``, ``line``, ``c_h``, ``phase``, ``done``, ``products_done``), e.g. a
    scripted hand trajectory. ``products_before`` is how many products the worker has assembled
    before this trial (practice, ``hrc.human.Human.practice``; default: the training block).
    """
    from . import cell as cellmod
    from . import human

    _check_condition(condition)
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r} is invalid: must be an hrc.params.Params")
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ValueError(f"seed = {seed!r} is invalid: must be an integer >= 0")
    baxter.check_number(max_time, "max_time", f"must be a finite number >= Ts_clik = {params.control.Ts_clik} s "
                        "(one control tick)", lambda x: x >= params.control.Ts_clik)
    if human_model is None and not isinstance(participant, human.Participant):
        raise ValueError(f"participant = {participant!r} is invalid: must be an hrc.human.Participant "
                         "(or pass human_model)")
    if faults is not None and not isinstance(faults, Faults):
        raise ValueError(f"faults = {faults!r} is invalid: must be an hrc.trial.Faults (or None)")
    faults = faults or Faults()
    c = params.control
    N = params.mpc.N
    per_mpc = int(round(c.Ts_mpc / c.Ts_clik))
    streams = np.random.SeedSequence([int(seed), int(participant.index), CONDITIONS.index(condition)]).spawn(5)
    rng_h, rng_m, rng_w, rng_f, rng_c = (np.random.default_rng(s) for s in streams)

    events = _Events()
    cell = cellmod.CellSim(params, seed=int(seed))
    cell.reset(_initial_q(params))
    hand = human.Human(participant, params, rng_h, products_before) if human_model is None else human_model
    tracker = _HandTracker(params, rng_m, faults, events)
    robot = _Robot(cell, params, condition, events)
    a, b, cc = trust_coeffs if trust_coeffs is not None else (params.trust.a, params.trust.b, params.trust.c)
    tstate = trust.TrustState(params, a, b, cc, T0=faults.T0)
    ctrl = _controller(condition, params, participant, rng_w)
    wheel = ctrl if condition == "C1" else None
    lim_v = baxter.limits()["velocity"]
    L_S, L_E = params.emotion.L_S, params.emotion.L_E

    robot.start_path(tstate.T_avg, cell.arm_q())
    v = 0.0 if condition != "C1" else wheel.update(0.0, 0.0, 0.0, 0.0)
    expr, stop_prev = "happy", False
    solve_times, fallbacks, slack_ticks, slack_ticks_prev = [], 0, 0, False
    human_done_t = robot_done_t = None
    rows = []
    n_max = int(round(max_time / c.Ts_clik))
    wall0 = time.perf_counter()
    S_H = v_h = 0.0
    status = "none"
    for k in range(n_max):
        t = k * c.Ts_clik
        ee = cell.ee_pos()
        ctx = human.HumanContext(t=t, parts_delivered=robot.parts_delivered, robot_ee=ee,
                                 emotion=expr if condition == "C4" else "none")
        p_true = hand.step(c.Ts_clik, ctx)
        cell.set_hand(p_true)
        p_hat = tracker.tick(t, p_true)
        p0, pf = hand.line
        if p_hat is not None:
            S_H = progress.human_progress(p_hat, p0, pf, hand.c_h, params.task.h)
        S_R = robot.S_R

        # Safety and efficiency indices (Section IV-D), every tick; unknown hand -> unsafe.
        I_S = emotion.safety_index(ee, p_hat)
        I_E = emotion.efficiency_index(S_R, S_H)
        expr = emotion.expression(I_S, I_E, L_S, L_E)
        stop = expr == "worried" and robot.phase != "done"
        if stop and not stop_prev:
            events.add(t, "safety_stop", "tracking lost" if p_hat is None else f"I_S = {I_S:.3f} m")
        stop_prev = stop

        if k % per_mpc == 0:
            line = (pf - p0) / max(np.linalg.norm(pf - p0), 1e-9)
            v_h = tracker.velocity_along(line)       # v_h(k) of eq. (21), measured (filtered)
            if condition == "C1":
                n_changes = len(wheel.changes)
                v = wheel.update(t, S_R, S_H, v)
                if len(wheel.changes) > n_changes and hasattr(hand, "use_wheel"):
                    hand.use_wheel()
            else:
                if tracker.last is None:  # no valid frame yet: hold S_H, no hand motion predicted
                    fc = np.tile(p0, (N, 1))
                    S_H_fc = np.full(N, S_H)
                else:
                    fc = tracker.rls.forecast(N, every=per_mpc)
                    S_H_fc = progress.human_progress_forecast(fc, p0, pf, hand.c_h, params.task.h)
                if p_hat is None:
                    S_H_fc[:] = S_H
                g = robot.gains(N, tstate.T_avg)
                if faults.mpc_fail_rate and rng_f.random() < faults.mpc_fail_rate:
                    ctrl.fail_next = True
                if condition == "C2":
                    res = ctrl.solve(S_R, S_H_fc, g)
                else:
                    # v_h(k) measured, then the forecast's mean speed over each later step
                    vh_fc = np.zeros(N) if p_hat is None else np.r_[v_h, np.diff(fc, axis=0) @ line / c.Ts_mpc]
                    res = ctrl.solve(S_R, S_H, S_H_fc, vh_fc, tstate.T, tstate.P_R, tstate.P_H, a, b, cc, g)
                    if res.slack > 1e-6 and not slack_ticks_prev:
                        events.add(t, "trust_slack", f"T >= T_min relaxed by {res.slack:.3f}")
                    slack_ticks_prev = res.slack > 1e-6
                    slack_ticks += int(slack_ticks_prev)
                v, status = float(res.v), res.status
                solve_times.append(res.solve_time)
                if res.fallback:
                    fallbacks += 1
                    events.add(t, "mpc_fallback", res.status)
            # the trust simulator: P(k+1) from the tick-k quantities and the v(k) just decided
            tstate.update(S_R, S_H, v, v_h, hold_P_R=robot.phase != "move")

        q = cell.arm_q()
        qdot = robot.tick(q, v, stop, tstate.T_avg, t) * faults.qdot_scale  # zero while stopped
        if np.any(np.abs(qdot) > lim_v):
            events.add(t, "qdot_clipped", f"max |qdot|/limit = {np.max(np.abs(qdot) / lim_v):.2f}")
        sent = cell.step(qdot)
        if robot.phase == "done" and robot_done_t is None:
            robot_done_t = t
        if hand.done and human_done_t is None:
            human_done_t = t
            events.add(t, "human_done", f"{hand.products_done} products assembled")
        dist = float(np.linalg.norm(ee - p_true))
        rows.append((t, robot.phase, robot.key, robot.s, S_R, S_H, v, float(np.linalg.norm(sent)),
                     *ee, *p_true, *(p_hat if p_hat is not None else p_true), p_hat is not None,
                     tstate.T, tstate.P_R, tstate.P_H, tstate.T_avg, v_h,
                     float(I_S) if p_hat is not None else 0.0, I_E, expr,
                     expr if condition == "C4" else "", stop, dist, robot.c_r, hand.c_h,
                     robot.parts_delivered, hand.phase, status, *q))
        if human_done_t is not None and robot_done_t is not None:
            break
    finished = human_done_t is not None and robot_done_t is not None
    if not finished:
        events.add(t, "timeout", f"trial stopped at max_time = {max_time} s")
    cols = ["t", "robot_phase", "path", "s", "S_R", "S_H", "v", "qdot_norm", "ee_x", "ee_y", "ee_z",
            "hand_x", "hand_y", "hand_z", "hand_est_x", "hand_est_y", "hand_est_z", "tracking",
            "T", "P_R", "P_H", "T_avg", "v_h", "I_S", "I_E", "expression", "emotion", "stop", "distance",
            "c_r", "c_h", "parts_delivered", "human_phase", "mpc_status",
            *[f"q_{j}" for j in baxter.JOINT_SUFFIXES]]
    frame = pd.DataFrame(rows, columns=cols)
    ev = events.frame()
    measures = _measures(frame, ev, params, condition, wheel, human_done_t, robot_done_t, finished,
                         solve_times, fallbacks, slack_ticks, tracker.dropped)
    measures["wall_time_s"] = time.perf_counter() - wall0
    return TrialResult(log=frame, measures=measures, events=ev, condition=condition, seed=int(seed),
                       participant=participant)
