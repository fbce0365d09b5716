"""The person at the table: a hand driven by the mouse, and the real trial loop paced to the wall clock.

:mod:`hrc.play.server` serves the page; this module is what runs behind it, with no web code:

* :class:`PlayerHand` is an :class:`hrc.human.HandModel` whose position follows the latest mouse
  point on a horizontal plane above the table. It does the task of :class:`hrc.human.Human`
  (Section V-D): per console, fetch a face plate from the human bin (a click there), bring it to the
  workspace (a click there), then for each of the ``r`` parts the robot delivers, wait for it and
  assemble it by holding the hand at the workspace for a ``1/r`` share of the assembly time. The
  reference lines p_0 -> p_f of eq. (14) and the count ``c_h`` are the synthetic worker's, so the
  hand goes through the same motion capture, Kalman filter, RLS, progress and trust as in every
  chapter. In C1 it also carries Baxter's wrist wheel (:meth:`PlayerHand.wheel_speed`, the hook
  :class:`hrc.trial.loop.TrialLoop` asks for).
* :class:`PacedTrial` runs :class:`hrc.trial.loop.TrialLoop` in a thread, tick ``k`` at
  ``wall0 + k Ts_clik / time_scale``, and records each tick's slack (its deadline, the start of the
  next tick, minus the time it finished). The loop only hands a snapshot of its state to
  ``on_frame`` about every ``frame_dt`` wall seconds; drawing happens elsewhere.

A real hand cannot jump: the hand follows the mouse at most :data:`HAND_SPEED` m/s, below the
3 m/s that the motion capture's outlier rule (``hrc.trial.tracking.HandTracker``) allows a hand.
"""
from __future__ import annotations

import collections
import math
import threading
import time

import numpy as np

from .. import _checks, screen
from ..params import DEFAULT, Params

__all__ = ["HAND_SPEED", "BIN_RADIUS", "WS_RADIUS", "SPOT_MARGIN", "hand_plane_z", "assembly_spot", "gripper_clearance",
           "PlayerHand", "PacedTrial", "snapshot", "stop_reason", "stop_episodes", "slack_summary", "robot_part_names"]

HAND_SPEED = 2.0
"""Fastest the hand follows the mouse (m/s): a brisk reach, below the 3 m/s the mocap's outlier rule allows."""
BIN_RADIUS = 0.15
"""A click within this horizontal distance (m) of the human bin's centre grasps a face plate (the bin is 0.26 x 0.32 m)."""
WS_RADIUS = 0.10
"""A click within this distance (m) of the worker's spot places the plate; holding the hand within it assembles."""


SPOT_MARGIN = 0.03
"""Clearance (m) beyond L_S that every point of the assembly ring keeps from every place the gripper goes:
the motion capture's 2 mm jitter, the Kalman filter's lag of a still hand and a hand's half-width of wobble."""
STOP_MERGE_S = 1.0
"""Two protective stops less than this (s) apart are one episode for the player (a hand hovering at L_S
toggles the stop every few ticks; the trial's own ``safety_stops`` counts every toggle)."""


def _gripper_points(params: Params) -> np.ndarray:
    """Where the gripper goes: every path of ``hrc.paths.library`` (sampled every ~5 mm) and the vertical
    pick/place moves between ``hover`` and the shared workspace and the robot bin (base frame, m)."""
    from .. import paths

    pts = [p.sample(max(20, int(p.length / 0.005))) for p in paths.library(params).values()]
    up = np.array([0.0, 0.0, params.planning.hover])
    for point in (params.cell.shared_ws, params.cell.robot_bin):
        a = np.asarray(point, float)
        pts.append(a + np.linspace(0.0, 1.0, 20)[:, None] * up)
    return np.vstack(pts)


def gripper_clearance(spot, radius: float, params: Params = DEFAULT) -> float:
    """Smallest distance (m) between the disc of ``radius`` around ``spot`` (a point of the hand's plane)
    and any place the gripper goes (:func:`_gripper_points`)."""
    params = _checks.params(params)
    spot = _checks.vector(spot, 3, "spot", "a 3-D point (m)")
    radius = _checks.nonnegative(radius, "radius", "m")
    d = _gripper_points(params) - spot
    horiz = np.maximum(np.hypot(d[:, 0], d[:, 1]) - radius, 0.0)
    return float(np.min(np.hypot(horiz, d[:, 2])))


def assembly_spot(params: Params = DEFAULT, radius: float = WS_RADIUS) -> np.ndarray:
    """The player's assembly spot: the worker's spot ``params.cell.human_ws`` on the hand's plane, moved
    straight away from the shared workspace (1 cm at a time, staying on the table) until every point
    within ``radius`` of it is more than ``L_S + SPOT_MARGIN`` from every place the gripper goes: a hand
    held in the ring, as the page asks, cannot trigger a protective stop. (The synthetic worker's
    ``human_ws`` sits 0.14 m from the robot's place point, under L_S = 0.15 m with the hand's ring.)"""
    params = _checks.params(params)
    c, z = params.cell, hand_plane_z(params)
    need = params.emotion.L_S + SPOT_MARGIN
    start = np.array([c.human_ws[0], c.human_ws[1], z])
    away = start[:2] - np.asarray(c.shared_ws[:2], float)
    away = away / (np.linalg.norm(away) or 1.0)
    (x0, y0), (sx, sy, _) = c.table_center, c.table_size
    for k in range(100):
        spot = start + 0.01 * k * np.array([away[0], away[1], 0.0])
        if not (x0 - sx / 2 + radius <= spot[0] <= x0 + sx / 2 - radius and y0 - sy / 2 + radius <= spot[1] <= y0 + sy / 2 - radius):
            break
        if gripper_clearance(spot, radius, params) > need:
            return spot
    raise ValueError(f"params.cell: no assembly spot on the table keeps a {radius:g} m ring {need:g} m "
                     "(L_S + SPOT_MARGIN) from the gripper; move human_ws away from shared_ws")


def hand_plane_z(params: Params = DEFAULT) -> float:
    """Height (m, base frame) of the plane the mouse moves the hand on: the worker's spot in the
    shared workspace and the human bin's grasp point (``params.cell.human_ws[2]``), 5 cm above the table."""
    params = _checks.params(params)
    return float(params.cell.human_ws[2])


class PlayerHand:
    """A :class:`hrc.human.HandModel` driven by a person (the browser's mouse, wheel and clicks).

    The worker's spot :attr:`ws` is :func:`assembly_spot` (safe by geometry), not ``human_ws``. The
    browser side calls :meth:`point`, :meth:`click` and :meth:`turn_wheel` (any thread); the trial
    loop calls :meth:`step` (its own thread). ``assembly_time`` (s) is one console's screwing time,
    split into ``r`` equal stages like :class:`hrc.human.Human`'s.
    """

    def __init__(self, params: Params = DEFAULT, assembly_time: float = 8.0, wheel_start: float | None = None):
        if not isinstance(params, Params):
            raise ValueError(f"params = {params!r} is invalid: must be an hrc.params.Params")
        self.params = params
        self.assembly_time = _checks.positive(assembly_time, "assembly_time", "s")
        c = params.cell
        self.z = hand_plane_z(params)
        self.ws = assembly_spot(params, WS_RADIUS)
        self.bin = np.array([c.human_bin[0], c.human_bin[1], self.z])
        (x0, y0), (sx, sy, _) = c.table_center, c.table_size
        self._box = (x0 - sx / 2, x0 + sx / 2, y0 - sy / 2, y0 + sy / 2)
        self.N_p, self.r = params.task.N_p, params.task.r
        hp = params.human
        self.wheel_step, self.wheel_min = hp.wheel_step, hp.wheel_step
        v0 = hp.wheel_start_mean if wheel_start is None else wheel_start
        self._wheel = _checks.in_range(v0, "wheel_start", self.wheel_min, 1.0, "normalised path velocity")
        self._target = self.ws.copy()
        self._pos = self.ws.copy()
        self._clicks: collections.deque = collections.deque()
        self._pending: str | None = None   # "grasp" | "place": clicked, the hand is on its way there
        self._phase = "reach_out"
        self.c_h = 0
        self.products_done = 0
        self.stage = 0
        self.held = 0.0                    # assembly time done in the current stage (s)
        self.carrying = False

    # -- the person (browser thread)
    def point(self, x, y) -> None:
        """The mouse is over table point (x, y) (m, base frame); clipped to the table."""
        x = _checks.number(x, "x", "must be a finite number (m)")
        y = _checks.number(y, "y", "must be a finite number (m)")
        x0, x1, y0, y1 = self._box
        self._target = np.array([min(max(x, x0), x1), min(max(y, y0), y1), self.z])

    def click(self, x=None, y=None) -> None:
        """A click (at (x, y) if given, else where the mouse last was)."""
        if x is not None and y is not None:
            self.point(x, y)
        self._clicks.append(self._target.copy())

    def turn_wheel(self, clicks) -> float:
        """C1: the wrist wheel turned by ``clicks`` steps (+ faster, - slower); returns the new v."""
        n = _checks.integer(clicks, "clicks")
        v = round(round((self._wheel + n * self.wheel_step) / self.wheel_step) * self.wheel_step, 10)
        self._wheel = min(1.0, max(self.wheel_min, v))
        return self._wheel

    def wheel_speed(self) -> float:
        """The wheel's setting, normalised v (read by :class:`hrc.trial.loop.TrialLoop` in C1)."""
        return self._wheel

    # -- HandModel
    @property
    def line(self) -> tuple[np.ndarray, np.ndarray]:
        """(p_0, p_f) of eq. (14), as :attr:`hrc.human.Human.line`: workspace -> bin, then bin -> workspace."""
        return (self.ws, self.bin) if self.c_h % 2 == 0 else (self.bin, self.ws)

    @property
    def phase(self) -> str:
        return self._phase

    @property
    def done(self) -> bool:
        return self._phase == "done"

    @property
    def position(self) -> np.ndarray:
        return self._pos.copy()

    @property
    def parts_needed(self) -> int:
        return self.products_done * self.r + self.stage + 1

    @property
    def assembly_fraction(self) -> float:
        """How much of the current stage is assembled, in [0, 1] (the page's progress ring)."""
        return min(1.0, self.held / (self.assembly_time / self.r))

    def _near(self, p, spot, radius) -> bool:
        return float(np.hypot(p[0] - spot[0], p[1] - spot[1])) <= radius

    def step(self, dt: float, ctx) -> np.ndarray:
        """Advance by ``dt`` s: follow the mouse (at most :data:`HAND_SPEED`), act on clicks, assemble."""
        if not (dt.__class__ is float and 0.0 < dt < math.inf):   # the tick's own float passes at no cost
            dt = _checks.positive(dt, "dt", "s")
        d = self._target - self._pos
        n = float(np.linalg.norm(d))
        reach = HAND_SPEED * dt
        self._pos = self._target.copy() if n <= reach else self._pos + d * (reach / n)
        while self._clicks:
            at = self._clicks.popleft()
            if self._phase == "reach_out" and self._near(at, self.bin, BIN_RADIUS):
                self._pending = "grasp"
            elif self._phase == "reach_back" and self._near(at, self.ws, WS_RADIUS):
                self._pending = "place"
        p = self._pos
        if self._pending == "grasp" and self._near(p, self.bin, BIN_RADIUS):
            self._pending, self.c_h, self.carrying, self._phase = None, self.c_h + 1, True, "reach_back"
        elif self._pending == "place" and self._near(p, self.ws, WS_RADIUS):
            self._pending, self.c_h, self.carrying, self._phase = None, self.c_h + 1, False, "wait"
        if self._phase == "wait" and ctx.parts_delivered >= self.parts_needed:
            self._phase, self.held = "assemble", 0.0
        elif self._phase == "assemble" and self._near(p, self.ws, WS_RADIUS):
            self.held += dt
            if self.held >= self.assembly_time / self.r - 1e-9:
                self.stage, self.held = self.stage + 1, 0.0
                if self.stage < self.r:
                    self._phase = "wait"
                else:
                    self.products_done, self.stage = self.products_done + 1, 0
                    self._phase = "done" if self.products_done >= self.N_p else "reach_out"
        return self._pos.copy()


def snapshot(loop) -> dict:
    """What the page needs of one tick of ``loop`` (an :class:`hrc.trial.loop.TrialLoop`): plain numbers."""
    from ..trial.loop import TrialLoop

    if not isinstance(loop, TrialLoop) or not hasattr(loop, "robot_part_names"):
        raise ValueError(f"loop = {loop!r:.80} is invalid: must be the hrc.trial.loop.TrialLoop a PacedTrial runs "
                         f"(it sets loop.robot_part_names), not {_checks.kind(loop)}")
    hand, robot, ts = loop.hand, loop.robot, loop.tstate
    cur, nxt = screen.robot_parts(robot.parts_delivered, robot.phase, loop.params)
    parts = {name: loop.cell.part_pos(name).tolist() for name in loop.robot_part_names}
    return {
        "t": float(loop.t), "q": [float(x) for x in loop.q], "ee": [float(x) for x in loop.ee],
        "hand": [float(x) for x in loop.p_true],
        "hand_est": None if loop.p_hat is None else [float(x) for x in loop.p_hat],
        "S_R": float(loop.S_R), "S_H": float(loop.S_H), "v_cmd": float(loop.v),
        "v": 0.0 if loop.stop else float(loop.v), "T": float(ts.T), "P_R": float(ts.P_R), "P_H": float(ts.P_H),
        "expression": loop.expr, "stop": bool(loop.stop), "stop_reason": stop_reason(loop),
        "I_S": float(loop.I_S) if loop.p_hat is not None else 0.0,
        "distance": float(np.linalg.norm(loop.ee - loop.p_true)), "robot_phase": robot.phase,
        "parts_delivered": int(robot.parts_delivered), "part_current": cur, "part_next": nxt,
        "phase": hand.phase, "c_h": int(hand.c_h), "products_done": int(hand.products_done),
        "stage": int(getattr(hand, "stage", 0)), "assembly": float(getattr(hand, "assembly_fraction", 0.0)),
        "carrying": bool(getattr(hand, "carrying", False)),
        "wheel": float(hand.wheel_speed()) if hasattr(hand, "wheel_speed") else None,
        "finished": bool(loop.finished), "parts": parts,
    }


def stop_reason(loop) -> str:
    """Why ``loop`` (an :class:`hrc.trial.loop.TrialLoop`) is stopped now: ``"hand too close"`` (I_S <= L_S),
    ``"tracking lost"`` (no hand estimate: the motion capture dropped the hand, the stop of a blind
    robot), or ``""`` when it is not stopped."""
    if not (hasattr(loop, "stop") and hasattr(loop, "p_hat")):
        raise ValueError(f"loop = {loop!r:.80} is invalid: must be an hrc.trial.loop.TrialLoop (with stop and p_hat), "
                         f"not {_checks.kind(loop)}")
    if not loop.stop:
        return ""
    return "tracking lost" if loop.p_hat is None else "hand too close"


def stop_episodes(log, events, merge_s: float = STOP_MERGE_S) -> list[dict]:
    """The protective stops of a trial as the player lived them: each ``{"t", "end", "reason"}`` (s),
    stops less than ``merge_s`` apart merged into one episode, whose reason is ``"hand too close"`` if
    any of its stops was (the events' ``safety_stop`` detail ``I_S = ...``), else ``"tracking lost"``.
    ``log`` has ``t`` and ``stop`` (``TrialResult.log``), ``events`` ``t``, ``kind``, ``detail``."""
    merge_s = _checks.nonnegative(merge_s, "merge_s", "s")
    for name, df, cols in (("log", log, ("t", "stop")), ("events", events, ("t", "kind", "detail"))):
        _checks.table(df, name, cols)
    t = log["t"].to_numpy(float)
    on = log["stop"].to_numpy(bool)
    if not on.any():
        return []
    edges = np.diff(np.r_[0, on.astype(int), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    stops = events.loc[events["kind"] == "safety_stop"]
    close_t = stops.loc[stops["detail"].astype(str) != "tracking lost", "t"].to_numpy(float)
    out: list[dict] = []
    for a, b in zip(starts, ends):
        t0, t1 = float(t[a]), float(t[b] + dt)
        close = bool(((close_t >= t0 - dt) & (close_t <= t1)).any())
        if out and t0 - out[-1]["end"] < merge_s:
            out[-1]["end"] = t1
            out[-1]["reason"] = "hand too close" if close or out[-1]["reason"] == "hand too close" else "tracking lost"
        else:
            out.append({"t": t0, "end": t1, "reason": "hand too close" if close else "tracking lost"})
    return out


def slack_summary(slack_s) -> dict:
    """Median and 1st percentile of the per-tick slack (ms), and the share of ticks that missed their deadline."""
    s = np.asarray(slack_s)
    if s.size and (s.dtype.kind not in "iuf" or s.ndim != 1 or not np.isfinite(s).all()):
        raise ValueError(f"slack_s = {slack_s!r:.80} is invalid: must be a 1-D sequence of finite numbers "
                         "(the per-tick slack, s)")
    s = s.astype(float)
    if s.size == 0:
        return {"ticks": 0, "slack_median_ms": math.nan, "slack_p01_ms": math.nan, "late_fraction": math.nan}
    return {"ticks": int(s.size), "slack_median_ms": float(np.median(s) * 1e3),
            "slack_p01_ms": float(np.percentile(s, 1) * 1e3), "late_fraction": float(np.mean(s < 0))}


class PacedTrial(threading.Thread):
    """Run ``loop`` (an :class:`hrc.trial.loop.TrialLoop`) in real time, ``time_scale`` times faster than
    the wall clock (1 = real time), for at most ``max_time`` simulated seconds.

    Tick ``k`` starts at ``wall0 + k Ts_clik / time_scale`` (or at once if the loop is late; late
    ticks are not skipped, the simulation is never sped up by dropping ticks). :attr:`slack` holds,
    per tick, the deadline (the next tick's start) minus the finish time, in seconds: positive is
    margin, negative is late. ``on_frame(snapshot(loop))`` is called after a tick at most every
    ``frame_dt`` wall seconds, after the tick that follows a :meth:`poke` (an input, to be shown at
    once) and after the last one; :attr:`result` is the
    :class:`hrc.trial.loop.TrialResult` once the thread has ended (also after :meth:`stop`), and then
    ``on_end()`` is called (:attr:`error` holds an exception the loop raised)."""

    def __init__(self, loop, time_scale: float = 1.0, max_time: float = 600.0, on_frame=None, frame_dt: float = 0.05,
                 on_end=None):
        super().__init__(name="hrc-play-loop", daemon=True)
        self.loop = loop
        self.time_scale = _checks.positive(time_scale, "time_scale")
        self.max_time = _checks.positive(max_time, "max_time", "s")
        self.frame_dt = _checks.positive(frame_dt, "frame_dt", "s")
        self.on_frame, self.on_end = on_frame, on_end
        self.slack: list[float] = []
        self.result = None
        self.error: BaseException | None = None
        self._halt = threading.Event()
        self._poked = False
        loop.robot_part_names = robot_part_names(loop.params)

    def stop(self) -> None:
        """Ask the loop to stop after the current tick (the result then says finished: false)."""
        self._halt.set()

    def poke(self) -> None:
        """Ask for a frame after the next tick, however soon after the last one (any thread: the page's input)."""
        self._poked = True

    def run(self) -> None:
        loop = self.loop
        step = loop.params.control.Ts_clik / self.time_scale
        n = int(round(self.max_time / loop.params.control.Ts_clik))
        clock = time.perf_counter
        wall0 = clock()
        last_frame = -math.inf
        try:
            for k in range(n):
                if self._halt.is_set():
                    break
                delay = wall0 + k * step - clock()
                if delay > 0:
                    time.sleep(delay)
                done = loop.tick(k)
                end = clock()
                self.slack.append(wall0 + (k + 1) * step - end)
                if self.on_frame is not None and (done or self._poked or end - last_frame >= self.frame_dt):
                    last_frame, self._poked = end, False
                    self.on_frame(snapshot(loop))
                if done:
                    break
            self.result = loop.result(self.max_time, clock() - wall0)
        except BaseException as err:  # reported to the server thread, which shows it and stops
            self.error = err
        if self.on_end is not None:
            self.on_end()

    @property
    def slack_summary(self) -> dict:
        return slack_summary(self.slack)


def robot_part_names(params: Params) -> list[str]:
    """Names of the parts the robot delivers, in delivery order (``hrc.trial.sequencer.Sequencer.part_name``)."""
    params = _checks.params(params)
    kinds = ("i_drive", "switch_row")
    return [f"{kinds[k % 2]}_{k // 2}" for k in range(params.task.N_p * params.task.r)]
