"""The robot's side of the task, Algorithm 2: its paths, picks and places, and the gains ahead.

Algorithm 2 (Section V-D) moves the robot to the shared workspace (line 1, :func:`initial_q`),
then repeats: a forward path to the robot bin (chosen by ``choose_path_fwd(T_avg)`` in C3 and C4,
the efficient one otherwise), pick, ``c_r + 1``, a backward path (``choose_path_bwd(T_avg)``),
place, ``c_r + 1``, until ``c_r = 2 r N_p``. :class:`Sequencer` is that loop as a state machine
ticked at 100 Hz (phases ``move | pick | place | done``), with CLIK following the chosen path at
the decided velocity (:class:`hrc.kinematics.Clik`). It also gives the MPCs of eqs. (15) and (23)
the gains of eq. (13) over their horizon (:meth:`Sequencer.gains`), and S_R of eq. (12).
"""
from __future__ import annotations

import numpy as np

from .. import _checks, baxter, path_selection, paths, progress
from ..params import Params
from .events import Events

__all__ = ["initial_q", "Sequencer"]


def initial_q(params: Params):
    """Algorithm 2, line 1: move to the shared workspace (IK to the start of the forward path)."""
    from .. import kinematics

    start = paths.library(params)["fwd_efficient"].position(0.0)
    q, err = kinematics.solve_ik(start, q0=baxter.NEUTRAL)
    if err > 1e-4:
        raise RuntimeError(f"the start of the forward path is not reachable (IK error {err:.2e})")
    return q


def _check_T_avg(T_avg) -> None:
    _checks.number(T_avg, "T_avg", "must be a finite number (an average of trust values)")   # fast path: a float


class Sequencer:
    """Algorithm 2's sequence: paths chosen at each end, picks and places, c_r counted.

    ``cell`` is the :class:`hrc.cell.sim.CellSim` whose gripper attaches and releases the parts;
    ``trust_paths`` is :attr:`hrc.conditions.Condition.trust_paths` (lines 5, 11, 15 of
    Algorithm 2: trust-based path choice; without it the efficient paths)."""

    def __init__(self, cell, params: Params, trust_paths: bool, events: Events):
        from .. import kinematics

        self.cell, self.params, self.events = cell, params, events
        self.library = paths.library(params)
        self.trust_paths = bool(trust_paths)
        self.clik = kinematics.Clik(params)
        self.c_r = 0
        self.parts_delivered = 0
        self.total = 2 * params.task.r * params.task.N_p   # line 17: until c_r == 2 r N_p
        self.phase = "move"
        self.pause_left = 0.0
        self.carrying = None
        self.key = None
        self.s = 0.0
        self.path = None

    def _path_key(self, n: int, T_avg: float) -> str:
        """Key of path number ``n`` (forward, to the robot bin, when even) chosen with ``T_avg``."""
        forward = n % 2 == 0
        if self.trust_paths:
            return (path_selection.choose_path_fwd if forward else path_selection.choose_path_bwd)(T_avg, self.params)
        return "fwd_efficient" if forward else "bwd_efficient"

    def start_path(self, T_avg: float, q) -> None:
        """Choose the next path (even c_r: at the shared workspace, next stop the robot bin) with the
        trust average ``T_avg`` and start CLIK on it from the joint angles ``q`` (checked by CLIK)."""
        _check_T_avg(T_avg)
        self.key = self._path_key(self.c_r, T_avg)
        self.path = self.library[self.key]
        self.clik.start(self.path, q)
        self.s = 0.0
        self.phase = "move"

    @property
    def S_R(self) -> float:
        """Robot progress of eq. (12)."""
        length = self.path.length if self.path is not None else 1.0
        return progress.robot_progress(min(self.s, length), length, self.c_r, self.params.task.r)

    def _planned(self, n: int, T_avg: float) -> tuple[float, float]:
        """(length, pause at its end) of path number ``n`` (forward when even), chosen as now."""
        key = self.key if n == self.c_r and self.phase == "move" else self._path_key(n, T_avg)
        task = self.params.task
        return self.library[key].length, task.t_pick if n % 2 == 0 else task.t_place

    def gains(self, N: int, T_avg: float) -> np.ndarray:
        """Gains of eq. (13) over the MPC horizon (``nmpc.gain_vector``): zero while pausing; the
        pause and the next path are the ones Algorithm 2 would take with the trust of now.

        ``N`` is the horizon, an integer in [1, ``hrc.rls.MAX_HORIZON``] (the longest hand forecast)."""
        from .. import rls
        from ..nmpc import problems as nmpc

        if N.__class__ is not int or not 1 <= N <= rls.MAX_HORIZON:   # fast path: an int in range
            N = _checks.integer(N, "N", 1)
            if N > rls.MAX_HORIZON:
                raise ValueError(f"N = {N!r} is invalid: the horizon must be <= MAX_HORIZON = {rls.MAX_HORIZON} "
                                 "(hrc.rls.MAX_HORIZON)")
        _check_T_avg(T_avg)

        if self.phase == "done" or self.c_r >= self.total:   # done, or the last place under way: no path ahead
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
        """The part the next pick takes: the robot's parts (all but the face plate) in turn, numbered."""
        from ..cell.sim import PARTS

        robot_parts = [p for p in PARTS if p != "face_plate"]
        k = self.parts_delivered
        return f"{robot_parts[k % len(robot_parts)]}_{k // len(robot_parts)}"

    def tick(self, q, v: float, stop: bool, T_avg: float, t: float):
        """One 100 Hz tick (lines 7-16 of Algorithm 2) at ``t`` s, from the joint angles ``q``, at the
        path velocity ``v`` (finite; normalised), or stopped (``stop``): the joint velocity command."""
        _checks.number(v, "v", "must be a finite normalised path velocity")   # fast path: a float
        _checks.number(t, "t", "must be a finite time in s")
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
