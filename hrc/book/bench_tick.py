"""The 100 Hz tick against its physics, and what each speed lever of issue 29 saves (``make bench``,
chapter 11).

A machine shared with other work makes a trial's wall time move by tens of percent from one run to
the next, so nothing here compares two runs.  Both measurements are *lockstep*: the things compared
advance tick by tick, side by side in one process, so a busy moment slows both alike.

* :func:`loop_vs_physics` — one trial, and after every tick of it the same tick's physics replayed
  alone: a second :class:`hrc.cell.sim.CellSim` receives exactly the calls the loop made to its cell
  (``set_hand``, ``step`` with the command the loop sent, ``attach``/``release``, the reads), and ends
  on the loop's joint angles bit for bit.  ``loop/physics`` is the tick's cost in units of its physics.
* :func:`pass_accuracy` — how far the loop's eq. (23) plans are from the exact optimum of each convex pass.
* :func:`tick_levers` — two copies of one trial, one with a lever of issue 29 switched back to what
  the code did before (Clarabel's iterative refinement and equilibration, filterpy's Kalman
  filters, the log row through 41 getters), ticked alternately; the difference of their tick times
  is what the lever saves.
"""
from __future__ import annotations

import os
import time

import numpy as np
import pandas as pd

from hrc import _checks
from hrc.params import DEFAULT, Params

__all__ = ["loop_vs_physics", "side_by_side", "tick_levers", "LEVERS", "pass_accuracy"]

_CELL_CALLS = ("set_hand", "step", "attach", "release", "ee_pos", "arm_q")


def _loop(condition: str, participant: int, seed: int, params: Params):
    from hrc import conditions, human
    from hrc.trial import loop as trial

    return trial.TrialLoop(human.population(20, 0)[participant], conditions.get(condition), seed, params)


def _record_cell_calls(loop) -> list:
    """Wrap the loop's cell so each call it makes is appended (name, args) to the returned list
    (not the calls the cell makes to itself, such as attach's release: the replay makes those)."""
    calls: list = []
    cell, depth = loop.cell, [0]
    for name in _CELL_CALLS:
        method = getattr(cell, name)

        def recorded(*args, _name=name, _method=method):
            if depth[0] == 0:
                calls.append((_name, tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)))
            depth[0] += 1
            try:
                return _method(*args)
            finally:
                depth[0] -= 1

        setattr(cell, name, recorded)
    return calls


def loop_vs_physics(condition: str = "C3", participant: int = 3, seed: int = 0, max_time: float = 600.0,
                    params: Params = DEFAULT, switch_back=()) -> dict:
    """One trial (participant ``participant`` of ``population(20, 0)``), each tick followed by its
    physics replayed alone on a second cell; returns the simulated time, the loop's and the
    physics' wall time and µs per tick, their real-time factors and ``loop_over_physics``; the
    same from the CPU time of this thread (``*_cpu_*``: what the two used of a processor, which the
    other programs of a shared machine disturb less than the wall time) and the machine's load
    (1-minute average) at the start. ``switch_back`` names levers of :data:`LEVERS` to run as
    before issue 29."""
    from hrc.cell import sim as cellmod
    from hrc.trial.sequencer import initial_q

    participant = _checks.integer(participant, "participant", 0)
    loop = _loop(condition, participant, seed, params)
    for name in switch_back:
        LEVERS[name](loop)
    calls = _record_cell_calls(loop)
    replay = cellmod.CellSim(params, seed=int(seed))
    replay.reset(initial_q(params))
    t_loop = t_phys = c_loop = c_phys = 0.0
    n = int(round(max_time / params.control.Ts_clik))
    load = os.getloadavg()[0]
    wall, cpu = time.perf_counter, time.thread_time
    for k in range(n):
        t0, u0 = wall(), cpu()
        done = loop.tick(k)
        t1, u1 = wall(), cpu()
        for name, args in calls:
            getattr(replay, name)(*args)
        t2, u2 = wall(), cpu()
        calls.clear()
        t_loop, t_phys = t_loop + (t1 - t0), t_phys + (t2 - t1)
        c_loop, c_phys = c_loop + (u1 - u0), c_phys + (u2 - u1)
        if done:
            break
    assert np.array_equal(replay._d.qpos, loop.cell._d.qpos), "the replay left the trial's physics"
    ticks, sim = k + 1, (k + 1) * params.control.Ts_clik
    return {"condition": condition, "simulated_s": sim, "ticks": ticks,
            "loop_us_per_tick": t_loop / ticks * 1e6, "physics_us_per_tick": t_phys / ticks * 1e6,
            "loop_real_time_factor": sim / t_loop, "physics_real_time_factor": sim / t_phys,
            "loop_over_physics": t_loop / t_phys, "loop_cpu_us_per_tick": c_loop / ticks * 1e6,
            "physics_cpu_us_per_tick": c_phys / ticks * 1e6,
            "loop_over_physics_cpu": c_loop / c_phys if c_phys > 0 else float("nan"), "load_1min": load}


def side_by_side(conditions=("C3", "C2"), repeats: int = 2, max_time: float = 20.0, params: Params = DEFAULT,
                 switch_back=()) -> pd.DataFrame:
    """:func:`loop_vs_physics` for each of ``conditions``, ``repeats`` times, interleaved (C3, C2,
    C3, C2, ...: a busy minute of a shared machine falls on both): one row per run, ``run``
    numbering the repeats. Read the ratios within one call, the spread of the repeats with them."""
    repeats = _checks.count(repeats, "repeats", 1, 100)
    rows = []
    for run in range(repeats):
        for cond in conditions:
            rows.append({"run": run, **loop_vs_physics(cond, max_time=max_time, params=params,
                                                       switch_back=switch_back)})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- the levers, switched back
class _FilterpyVelocityKF:
    """The hand-velocity filter as it was before issue 29: filterpy's 6-state KalmanFilter."""

    def __init__(self, closed_form) -> None:
        from filterpy.kalman import KalmanFilter

        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.F, kf.H, kf.Q, kf.R = closed_form.F, closed_form.H, closed_form.Q, closed_form.R
        self.kf, self.v0_sd, self.started = kf, closed_form.v0_sd, False

    def step(self, z) -> None:
        if not self.started:
            if z is None:
                return
            self.kf.x = np.r_[z, np.zeros(3)].reshape(6, 1)
            self.kf.P = np.diag(np.r_[np.full(3, self.kf.R[0, 0]), np.full(3, self.v0_sd ** 2)])
            self.started = True
            return
        self.kf.predict()
        if z is not None:
            self.kf.update(z.reshape(3, 1))

    @property
    def position(self) -> np.ndarray:
        return self.kf.x[:3, 0].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.kf.x[3:, 0].copy()


def _filterpy_rls(loop) -> None:
    """Eq. (18) through filterpy's KalmanFilter.update, as before issue 29."""
    from filterpy.kalman import KalmanFilter

    est = loop.tracker.rls
    kf = KalmanFilter(dim_x=est.n, dim_z=3)
    kf.x, kf.P, kf.F, kf.Q, kf.R = est.kf.x.copy(), est.kf.P.copy(), np.eye(est.n), np.zeros((est.n, est.n)), np.eye(3)
    kf.alpha = est.kf.alpha
    est.kf = kf

    def step(v):
        before = kf.x[:, 0].copy()
        if est.params.forgetting < 1.0:
            kf.predict()
        kf.update(v.reshape(3, 1), H=est._phi.T.copy())
        est.dtheta = float(np.linalg.norm(kf.x[:, 0] - before))
        est.n_updates += 1

    est._rls_step = step


def _refinement_on(loop) -> None:
    conic = getattr(getattr(loop.speed, "ctrl", None), "_conic", None)
    if conic is not None:
        conic._settings.iterative_refinement_enable = True
        conic._settings.equilibrate_enable = True


def _getter_row(loop) -> None:
    from hrc.trial import loop as trial

    loop.log_row = lambda: tuple(get(loop) for get in trial._GETTERS)


def _around_ticks(loop, swaps) -> None:
    """Run ``loop``'s ticks with the module attributes ``swaps`` [(module, name, value)] in place
    (the other copy of a lockstep pair keeps the module's own: a module attribute is one dict entry,
    set and restored around each tick)."""
    tick = loop.tick

    def swapped(k):
        saved = [(mod, name, getattr(mod, name)) for mod, name, _ in swaps]
        for mod, name, value in swaps:
            setattr(mod, name, value)
        try:
            return tick(k)
        finally:
            for mod, name, value in saved:
                setattr(mod, name, value)

    loop.tick = swapped


def _numpy_xdot(clik, p_a, R_a, v: float) -> np.ndarray:
    """CLIK's x-dot of eq. (11) in numpy 3-vectors, as before issue 29's float version."""
    from hrc import kinematics

    c, path, s = clik.params.control, clik.path, clik.s
    t = path.tangent(s)
    tau = path.position(min(s + v * c.v_phys * c.Ts_clik, path.length)) - p_a
    n = np.sqrt(tau @ tau)
    tau = tau / n if n >= 1e-9 else t
    out = np.empty(6)
    out[:3] = (v * c.v_phys) * (c.rho1 * t + c.rho2 * tau) + c.K * (path.position(s) - p_a)
    out[3:] = c.K * kinematics._pin().log3(clik.R_d @ R_a.T)
    return out


def _clik_numpy(loop) -> None:
    from hrc import kinematics

    clik = loop.robot.clik
    clik._xdot_cubic = lambda p_a, R_a, v: _numpy_xdot(clik, p_a, R_a, v)
    _around_ticks(loop, [(kinematics, "_solve", np.linalg.solve)])


def _projection_cold(loop) -> None:
    clik = loop.robot.clik
    clik._project = lambda p_a: clik.path.project(p_a, s_min=clik.s)


def _rollout_every_solve(loop) -> None:
    ctrl = getattr(loop.speed, "ctrl", None)
    if ctrl is None or not hasattr(ctrl, "_T_model"):
        return                                          # C1, C2: no eq. (23)
    solve = ctrl.solve

    def eager(*args):
        res = solve(*args)
        len(res.predicted)                              # the rollout computed now, as every solve did
        return res

    ctrl.solve = eager


def _old_safety_index(x, p_h) -> float:
    from hrc import emotion

    x = emotion._point(x, "x")
    if not np.isfinite(x).all():
        raise ValueError("x must be finite")
    if p_h is None:
        return float("nan")
    p = emotion._point(p_h, "p_h")
    return float("nan") if not np.isfinite(p).all() else float(np.linalg.norm(x - p))


def _old_expression(I_S, I_E, L_S, L_E=0.5) -> str:
    from hrc import emotion

    emotion.check_thresholds(L_S, L_E)
    if not emotion.is_safe(I_S, L_S):
        return "worried"
    if emotion._is_unknown(I_E):
        return "happy"
    return "bored" if emotion._checks.number(I_E, "I_E") > float(L_E) else "happy"


def _expression_checked(loop) -> None:
    from hrc import emotion

    _around_ticks(loop, [(emotion, "expression", _old_expression)])


def _safety_numpy(loop) -> None:
    from hrc import emotion

    _around_ticks(loop, [(emotion, "safety_index", _old_safety_index)])


class _RebuiltFourier:
    """v_ref's Fourier series rebuilding its frequency and coefficient arrays at every call, as before."""

    def __init__(self, f) -> None:
        self.f = f

    def __call__(self, S, deriv: int = 0):
        from hrc import trust

        f, S = self.f, trust._arr(S, "S")
        w = 2 * np.pi * np.arange(1, f.n_harmonics + 1)
        ph = np.multiply.outer(S, w)
        c, s = np.asarray(f.cos), np.asarray(f.sin)
        val = f.a0 + np.cos(ph) @ c + np.sin(ph) @ s if deriv == 0 else (-np.sin(ph) * w) @ c + (np.cos(ph) * w) @ s
        return trust._out(np.asarray(val))


def _vref_rebuilt(loop) -> None:
    from hrc import trust

    rebuilt = _RebuiltFourier(trust.load_v_ref())
    _around_ticks(loop, [(trust, "load_v_ref", lambda path=None: rebuilt)])


def _box_qp_numpy(loop) -> None:
    from hrc.nmpc import direct

    _around_ticks(loop, [(direct, "_SOLVE1", lambda A, b, signature=None: np.linalg.solve(A, b))])


LEVERS = {
    "Clarabel without refinement and equilibration (eq. 23)": _refinement_on,
    "hand-velocity filter in closed form": lambda L: setattr(L.tracker.rls, "vkf", _FilterpyVelocityKF(L.tracker.rls.vkf)),
    "RLS step (eq. 18) without filterpy": _filterpy_rls,
    "log row in one function": _getter_row,
    "CLIK's x-dot in floats, LAPACK unwrapped": _clik_numpy,
    "path projection warm-started from the last s": _projection_cold,
    "exact rollout only when read (eq. 23)": _rollout_every_solve,
    "safety index on two float vectors": _safety_numpy,
    "face chosen on the loop's floats": _expression_checked,
    "v_ref's arrays built once": _vref_rebuilt,
    "box QP's solve unwrapped (eq. 15)": _box_qp_numpy,
}
"""Each lever of issue 29 by name, with how to switch it back to the code before (on a fresh loop)."""


def _lockstep(a, b, n: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Tick loops ``a`` and ``b`` alternately (who goes first alternates too) for up to ``n`` ticks;
    each tick's CPU time (of this thread: what another program running meanwhile takes is not counted)."""
    ta, tb = np.zeros(n), np.zeros(n)
    cpu = time.thread_time
    for k in range(n):
        for loop, out in ((a, ta), (b, tb)) if k % 2 == 0 else ((b, tb), (a, ta)):
            t0 = cpu()
            done = loop.tick(k)
            out[k] = cpu() - t0
            if done:
                return ta[:k + 1], tb[:k + 1], k + 1
    return ta, tb, n


def tick_levers(condition: str = "C3", participant: int = 3, seed: int = 0, max_time: float = 20.0,
                params: Params = DEFAULT, levers=None) -> pd.DataFrame:
    """For each lever (default all of :data:`LEVERS`, then all of them together), the first
    ``max_time`` s of one trial in lockstep with and without it; µs per tick saved (mean and median
    over the ticks) and the share of the tick before."""
    names = list(LEVERS) if levers is None else list(levers)
    rows = []
    for name in names + ["all of them"]:
        before = _loop(condition, participant, seed, params)
        for lever in (names if name == "all of them" else [name]):
            LEVERS[lever](before)
        after = _loop(condition, participant, seed, params)
        tb, ta, ticks = _lockstep(before, after, int(round(max_time / params.control.Ts_clik)))
        saved = tb - ta
        rows.append({"condition": condition, "lever": name, "ticks": ticks,
                     "us_per_tick_before": tb.mean() * 1e6, "us_per_tick_after": ta.mean() * 1e6,
                     "saved_us_per_tick": saved.mean() * 1e6, "saved_median_us": float(np.median(saved)) * 1e6,
                     "saved_share": saved.sum() / tb.sum()})
    return pd.DataFrame(rows)


def recorded_passes(max_time: float = 5.0, participant: int = 3, seed: int = 0, params: Params = DEFAULT) -> list:
    """Every convex pass of eq. (23) the loop's direct backend (Clarabel) solved in the first
    ``max_time`` s of a C3 trial of ``population(20, 0)[participant]``: (the pass's conic QP, its
    constraint matrix A and right-hand side b as solved, Clarabel's status, Clarabel's x)."""
    max_time = _checks.positive(max_time, "max_time", "s")
    from hrc.nmpc import direct as mpc_direct

    passes, orig = [], mpc_direct._TrustConic.solve

    def recording(self):
        status, x = orig(self)
        A = self._A.copy()
        A.data[:] = self._Adata
        passes.append((self, A, self._b.copy(), status, x))
        return status, x

    mpc_direct._TrustConic.solve = recording
    try:
        loop = _loop("C3", participant, seed, params)
        for k in range(int(round(max_time / params.control.Ts_clik))):
            if loop.tick(k):
                break
    finally:
        mpc_direct._TrustConic.solve = orig
    return passes


def pass_accuracy(max_time: float = 5.0, participant: int = 3, seed: int = 0, params: Params = DEFAULT) -> pd.DataFrame:
    """Every convex pass of eq. (23) the loop's solver (Clarabel) solved in the first ``max_time`` s
    of a C3 trial (:func:`recorded_passes`), against the exact optimum of the same pass from an
    active-set method (DAQP, cold start): one row per pass, the largest difference of the planned
    speeds v and Clarabel's status. Needs ``daqp`` (pinned in requirements.txt; the exact-optimum
    test of ``make test`` uses it too)."""
    max_time = _checks.positive(max_time, "max_time", "s")
    import daqp

    passes = recorded_passes(max_time, participant, seed, params)
    rows = []
    for conic, A, b, status, x in passes:
        sense = np.r_[np.full(conic.n_eq, 5), np.zeros(conic.n_in)].astype(np.int32)    # 5: an equality row
        lower = np.r_[b[:conic.n_eq], np.full(conic.n_in, -1e30)]
        x_ref, _, flag, _ = daqp.solve(conic._P.toarray(), conic._q, A.toarray(), b, lower, sense,
                                       eps_prox=-1.0, primal_tol=1e-10)
        v = slice(conic.off["v"], conic.off["v"] + conic.N)
        exact = flag == 1 and x is not None              # no plan or no exact reference: no distance (NaN)
        rows.append({"status": status, "exact_found": flag == 1,
                     "max_plan_difference": float(np.max(np.abs(x[v] - np.asarray(x_ref)[v]))) if exact else np.nan})
    return pd.DataFrame(rows)
