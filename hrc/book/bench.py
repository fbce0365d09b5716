"""Timing helpers behind ``make bench`` and the book's "Performance" page.

Every function returns a pandas DataFrame of wall-clock timings (milliseconds unless the column
says otherwise).  Nothing here asserts a time: the numbers depend on the machine and its load.

* :func:`record_mpc_inputs` — the solver inputs of every MPC tick of a real closed-loop trial
  (``hrc.trial.loop.run_trial``), recorded by the controller handed to it (``mpc_factory``,
  :func:`recording_mpc_factory`);
* :func:`mpc_timings` — eq. (15) and eq. (23) at several horizons, cvxpy + Clarabel, cvxpy + OSQP,
  the direct backends of :mod:`hrc.nmpc.problems` and do-mpc (CasADi + IPOPT, eq. (15),
  :class:`hrc.nmpc.peers.DoMPCPHRI`), on the same
  recorded inputs, each solution compared with the reference (cvxpy + Clarabel);
* :func:`hrc.book.bench_direct.direct_split` — where one direct solve's time goes (Clarabel, data
  updates, Python), and :func:`hrc.book.bench_direct.update_ab` — the partial data updates of issue 20
  against the full ones of before, paired tick by tick;
* :func:`clik_timings` — one 100 Hz CLIK step, numpy vs placo;
* :func:`trial_profile` — one trial's real-time factor and where its time goes (cProfile);
* :func:`study_timings` — the study's wall time against participants and workers.
"""
from __future__ import annotations

import cProfile
import dataclasses
import functools
import pstats
import time

import numpy as np
import pandas as pd

from hrc import _checks
from hrc.nmpc import problems as nmpc
from hrc.nmpc.peers import DoMPCPHRI  # lives beside DoMPCTrust; still importable from here
from hrc.params import DEFAULT, Params

__all__ = ["sizes", "record_mpc_inputs", "recording_mpc_factory", "phri_inputs", "trust_inputs", "DoMPCPHRI",
           "mpc_controller", "mpc_timings", "clik_timings", "trial_profile", "study_timings", "summarize", "quick_tables"]

_TRUST_KEYS = ("S_R0", "S_H0", "S_H", "vh", "T0", "P_R0", "P_H0", "a", "b", "c", "g")


def sizes() -> dict:
    """Benchmark sizes from the environment: ``HRC_BENCH_FULL=1`` solves every recorded tick
    (default: the first 200), ``HRC_BENCH_STUDY_N=4,8,20,40`` sets the study sizes (default 2)."""
    import os

    full = os.environ.get("HRC_BENCH_FULL", "0") not in ("", "0")
    study_n = [int(x) for x in os.environ.get("HRC_BENCH_STUDY_N", "2").split(",") if x.strip()]
    if not study_n or min(study_n) < 1:
        raise ValueError("HRC_BENCH_STUDY_N must be a comma-separated list of integers >= 1")
    return {"full": full, "n_states": None if full else 200, "study_n": study_n}


MAX_STEPS = 1_000_000
"""Most CLIK ticks :func:`clik_timings` times and most passes (``repeat``) of :func:`mpc_timings`."""


def _count(value, name: str, maximum: int = MAX_STEPS) -> int:
    """A loop count: an integer in [1, maximum]."""
    return _checks.count(value, name, 1, maximum)


def _n_ticks(n, name: str = "n") -> int | None:
    """How many recorded ticks: None (all) or an integer >= 1."""
    return None if n is None else _checks.integer(n, name, 1)


def _horizon_N(N, N_rec, name: str = "N") -> int:
    """A horizon to cut the recorded inputs to: an integer in [1, N_rec]."""
    N, N_rec = _checks.integer(N, name, 1), _checks.integer(N_rec, "N_rec", 1)
    if N > N_rec:
        raise ValueError(f"{name} must be <= N_rec = {N_rec}, got {N}")
    return N


def _horizons(horizons) -> list[int]:
    """Horizons to time: a non-empty list of integers in [1, 20] (the recorded horizon)."""
    if isinstance(horizons, (str, bytes)) or not hasattr(horizons, "__iter__"):
        raise ValueError(f"horizons = {horizons!r} is invalid: must be a non-empty list of horizons, e.g. (10, 15)")
    horizons = [_horizon_N(N, 20, "each of horizons") for N in horizons]
    if not horizons:
        raise ValueError("horizons = [] is invalid: must be a non-empty list of horizons, e.g. (10, 15)")
    return horizons


def _with_N(params: Params, N: int, **mpc) -> Params:
    return dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, N=int(N), **mpc))


def summarize(times_s) -> dict:
    """Median and 95th percentile (ms) of solve times in seconds, and both as a fraction of
    the MPC period ``params.control.Ts_mpc``."""
    t = np.asarray(times_s, dtype=float) * 1e3
    if t.size == 0:
        raise ValueError("times_s must not be empty")
    period_ms = DEFAULT.control.Ts_mpc * 1e3
    med, p95 = float(np.median(t)), float(np.percentile(t, 95))
    return {"median_ms": med, "p95_ms": p95, "median_of_period": med / period_ms,
            "p95_of_period": p95 / period_ms}


# --------------------------------------------------------------------------- recorded inputs

class _RecordingPHRI(nmpc.PHRIMPC):
    """eq. (15) as the trial builds it, logging each solve's inputs in ``calls``."""

    def __init__(self, params: Params, calls: list) -> None:
        super().__init__(params)
        self.calls = calls

    def solve(self, S_R0, S_H, g):
        self.calls.append(("phri", (float(S_R0), np.array(S_H, float), np.array(g, float))))
        return super().solve(S_R0, S_H, g)


class _RecordingTrust(nmpc.TrustMPC):
    """eq. (23) as the trial builds it, logging each solve's inputs (as keywords) in ``calls``."""

    def __init__(self, params: Params, calls: list) -> None:
        super().__init__(params)
        self.calls = calls

    def solve(self, *args, **kw):
        st = dict(zip(_TRUST_KEYS, args), **kw)
        self.calls.append(("trust", {k: (np.array(v, float) if np.ndim(v) else float(v)) for k, v in st.items()}))
        return super().solve(*args, **kw)


def recording_mpc_factory(calls: list):
    """An ``mpc_factory`` for :func:`hrc.trial.loop.run_trial` that builds the MPC the trial would build
    (:func:`hrc.trial.loop.make_mpc`) and appends each solve's inputs to ``calls`` (a list)."""
    if not isinstance(calls, list):
        raise ValueError(f"calls = {calls!r:.80} is invalid: must be a list (each solve's inputs are appended)")

    def factory(condition, params: Params):
        return (_RecordingTrust if condition.uses_trust else _RecordingPHRI)(params, calls)

    return factory


@functools.lru_cache(maxsize=8)
def record_mpc_inputs(condition: str = "C3", N: int = 20, participant: int = 0, seed: int = 0,
                      max_time: float = 600.0) -> tuple:
    """The MPC inputs of every 10 Hz tick of one real trial: participant ``participant`` of
    ``hrc.human.population(3, 0)``, ``condition`` "C2" (eq. 15, tuples (S_R0, S_H, g)) or
    "C3"/"C4" (eq. 23, dicts of :meth:`hrc.nmpc.problems.TrustMPC.solve` keywords), run with horizon
    ``N`` (the longest horizon benchmarked: shorter ones use the first entries).  Cached."""
    from hrc import conditions, human
    from hrc.trial import loop as trial

    if not conditions.get(condition).autonomous:
        mpc = ", ".join(conditions.where(lambda c: c.autonomous))
        raise ValueError(f"condition = {condition!r} is invalid: must be an MPC condition ({mpc})")
    calls: list = []
    trial.run_trial(human.population(3, 0)[participant], condition, seed=seed, params=_with_N(DEFAULT, N),
                    max_time=max_time, mpc_factory=recording_mpc_factory(calls))
    return tuple(c for _, c in calls)


def phri_inputs(N: int, n: int | None = None, N_rec: int = 20) -> list:
    """Recorded eq. (15) inputs (C2 trial) cut to horizon ``N`` (first ``n`` ticks, all if None);
    1 <= N <= N_rec, checked before the trial is recorded."""
    N, n = _horizon_N(N, N_rec), _n_ticks(n)
    rec = record_mpc_inputs("C2", N_rec)[:n]
    return [(S0, S_H[:N].copy(), g[:N].copy()) for S0, S_H, g in rec]


def trust_inputs(N: int, n: int | None = None, N_rec: int = 20) -> list:
    """Recorded eq. (23) inputs (C3 trial) cut to horizon ``N`` (first ``n`` ticks, all if None);
    1 <= N <= N_rec, checked before the trial is recorded."""
    N, n = _horizon_N(N, N_rec), _n_ticks(n)
    out = []
    for st in record_mpc_inputs("C3", N_rec)[:n]:
        st = dict(st)
        for k in ("S_H", "vh", "g"):
            st[k] = st[k][:N].copy()
        out.append(st)
    return out


# --------------------------------------------------------------------------- MPC timings

def mpc_controller(problem: str, params: Params, method: str):
    """The :mod:`hrc.nmpc.problems` controller a benchmark method stands for, built through its public
    arguments: ``problem`` "eq15" (:class:`~hrc.nmpc.problems.PHRIMPC`) or "eq23" (:class:`~hrc.nmpc.problems.TrustMPC`);
    ``method`` "cvxpy+clarabel", "cvxpy+osqp" (``backend="cvxpy"``, ``solver=None`` / "OSQP") or
    "direct" (``backend="direct"``)."""
    if problem not in ("eq15", "eq23"):
        raise ValueError(f"problem = {problem!r} is invalid: must be 'eq15' or 'eq23'")
    kw = {"cvxpy+clarabel": {"backend": "cvxpy"}, "cvxpy+osqp": {"backend": "cvxpy", "solver": "OSQP"},
          "direct": {"backend": "direct"}}
    if method not in kw:
        raise ValueError(f"method = {method!r} is invalid: must be one of {', '.join(kw)}")
    return (nmpc.PHRIMPC if problem == "eq15" else nmpc.TrustMPC)(params, **kw[method])


def mpc_timings(horizons=(10, 15, 20), n_states: int | None = 100, methods=None, repeat: int = 1) -> pd.DataFrame:
    """Solve times of eq. (15) and eq. (23) on the recorded inputs of real trials.

    Methods: ``cvxpy+clarabel`` (the package's default formulation and the reference of the
    ``max_dev`` column), ``cvxpy+osqp``, ``direct`` (:mod:`hrc.nmpc.problems` backend="direct": OSQP's
    API for eq. (15), Clarabel's for eq. (23)) and ``do-mpc`` (CasADi + IPOPT, eq. (15) only).
    Each controller is built once and warmed by one solve; the inputs are then solved in the
    order of the trial (``repeat`` times), so the SCP of eq. (23) starts from the previous plan
    as in the loop.  One row per problem x N x method: median, p95, both as a fraction of the
    100 ms period, the largest deviation of the plan from the reference and the fallbacks.

    ``max_dev`` is the largest absolute difference, over all solved ticks and all N entries of
    the plan, between the method's planned speeds v (normalised, in [0, 1]) and those of
    cvxpy + Clarabel on the same inputs (0 on the reference's own row).  ``fallbacks`` counts the
    solves reported as ``MPCResult.fallback``: a failure (exception, NaN, a status other than
    optimal) after which the controller used its previous plan shifted by one step.  The direct
    eq. (15) path's hand-over to OSQP when its active set does not settle is not a fallback;
    do-mpc's solves are not checked, so its row always shows 0.  ``horizons``: integers in [1, 20]
    (the recorded horizon); ``n_states`` None or >= 1; ``repeat`` in [1, MAX_STEPS]: all checked
    before a trial is recorded."""
    horizons, n_states, repeat = _horizons(horizons), _n_ticks(n_states, "n_states"), _count(repeat, "repeat")
    methods = list(methods or ("cvxpy+clarabel", "cvxpy+osqp", "direct", "do-mpc"))
    rows = []
    for problem in ("eq15", "eq23"):
        for N in horizons:
            p = _with_N(DEFAULT, N)
            inputs = phri_inputs(N, n_states) if problem == "eq15" else trust_inputs(N, n_states)
            ref_plans = None
            for meth in ["cvxpy+clarabel"] + [x for x in methods if x != "cvxpy+clarabel"]:
                if meth == "do-mpc" and problem == "eq23":
                    continue
                plans, times, fb = [], [], 0
                if meth == "do-mpc":
                    ctl = DoMPCPHRI(p)
                    ctl.solve(*inputs[0])
                    for _ in range(repeat):
                        for x in inputs:
                            plan, t = ctl.solve(*x)
                            plans.append(plan), times.append(t)
                else:
                    ctl = mpc_controller(problem, p, meth)
                    call = (lambda x, c=ctl: c.solve(*x)) if problem == "eq15" else (lambda x, c=ctl: c.solve(**x))
                    call(inputs[0])
                    for _ in range(repeat):
                        ctl.reset()
                        for x in inputs:
                            res = call(x)
                            plans.append(res.plan), times.append(res.solve_time)
                            fb += res.fallback
                plans = np.array(plans)
                if meth == "cvxpy+clarabel":
                    ref_plans = plans
                row = {"problem": "pHRI eq. (15)" if problem == "eq15" else "trust eq. (23)", "N": N,
                       "method": meth, "n_solves": len(times), **summarize(times),
                       "max_dev": float(np.max(np.abs(plans - ref_plans))), "fallbacks": int(fb)}
                rows.append(row)
    return pd.DataFrame(rows)



# --------------------------------------------------------------------------- CLIK

def clik_timings(n_steps: int = 300, backends=("numpy", "placo")) -> pd.DataFrame:
    """Wall time of one CLIK tick of eq. (11) (``hrc.kinematics.Clik.tick``) along the forward
    efficient path from the trial's start pose, integrating q with the returned qdot.
    ``n_steps``: an integer in [1, MAX_STEPS]."""
    n_steps = _count(n_steps, "n_steps")
    from hrc import baxter, kinematics, paths

    path = paths.library(DEFAULT)["fwd_efficient"]
    q0, _ = kinematics.solve_ik(path.position(0.0), q0=baxter.NEUTRAL)
    rows = []
    for be in backends:
        clik = kinematics.Clik(DEFAULT, backend=be)
        clik.start(path, q0)
        q, times = np.array(q0, dtype=float), []
        for _ in range(n_steps):
            t0 = time.perf_counter()
            qdot, s, done = clik.tick(q, 0.8)
            times.append(time.perf_counter() - t0)
            q = q + DEFAULT.control.Ts_clik * np.asarray(qdot)
            if done:
                clik.start(path, q0)
                q = np.array(q0, dtype=float)
        t = np.asarray(times) * 1e6
        rows.append({"backend": be, "n_steps": n_steps, "median_us": float(np.median(t)),
                     "p95_us": float(np.percentile(t, 95))})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- one trial

_GROUPS = (  # (group, substrings of the code's file name), first match wins
    ("MPC", ("hrc/nmpc/", "cvxpy", "clarabel", "osqp", "scipy/sparse")),
    ("CLIK", ("hrc/kinematics.py", "placo", "pinocchio", "hrc/paths.py")),
    ("physics", ("hrc/cell/", "dm_control", "mujoco")),
    ("RLS", ("hrc/rls.py", "filterpy")),
    ("human", ("hrc/human.py", "hrc/progress.py")),
    ("trust, emotion", ("hrc/trust.py", "hrc/emotion.py", "hrc/path_selection.py")),
    ("logging (tidy log, events)", ("pandas",)),
    ("trial loop", ("hrc/trial/",)),
)


def _group(filename: str) -> str | None:
    f = filename.replace("\\", "/")
    for name, keys in _GROUPS:
        if any(k in f for k in keys):
            return name
    return None


def _grouped_self_time(stats: pstats.Stats) -> dict:
    """Self time per group.  Time spent in code of no group (numpy, builtins, the standard
    library) is charged to the group of the caller it was spent for (cProfile keeps each
    callee's self time per caller); callers of no group are followed up to their heaviest
    caller."""
    st = stats.stats
    memo: dict = {}

    def dom(fn, depth=0):
        if fn in memo:
            return memo[fn]
        g = _group(fn[0])
        if g is None:
            callers = st.get(fn, (0, 0, 0, 0, {}))[4]
            memo[fn] = "other"                              # recursion guard
            if callers and depth < 50:
                heavy = max(callers, key=lambda c: callers[c][3])
                g = dom(heavy, depth + 1)
            else:
                g = "other"
        memo[fn] = g
        return g

    acc: dict[str, float] = {}
    for fn, (_cc, _nc, tottime, _ct, callers) in st.items():
        g = _group(fn[0])
        if g is not None or not callers:
            key = g or "other"
            acc[key] = acc.get(key, 0.0) + tottime
            continue
        for c, (_c1, _n1, tt, _ct1) in callers.items():
            key = dom(c)
            acc[key] = acc.get(key, 0.0) + tt
    return acc


def trial_profile(condition: str = "C3", participant: int = 0, seed: int = 0, params: Params = DEFAULT):
    """Run one trial under cProfile.  Returns (summary, table): ``summary`` a dict with the
    simulated time, the wall time without the profiler, the real-time factor (simulated s per
    wall s), the MPC backend and the median solve; ``table`` the profiled self time grouped by
    the module it is spent for (physics, CLIK, MPC, RLS, logging, ...; numpy and builtins are
    charged to their caller), with shares of the profiled total.

    The two come from two runs of the same trial: the wall time from a plain run, the table from
    a second run under cProfile, whose per-call overhead makes it slower.  So the self times add
    up to more than ``wall_s``; the shares are what to read."""
    from hrc import human
    from hrc.trial import loop as trial

    part = human.population(3, 0)[participant]
    t0 = time.perf_counter()
    res = trial.run_trial(part, condition, seed=seed, params=params)
    wall = time.perf_counter() - t0
    sim = float(res.log["t"].iloc[-1])
    prof = cProfile.Profile()
    prof.enable()
    trial.run_trial(part, condition, seed=seed, params=params)
    prof.disable()
    acc = _grouped_self_time(pstats.Stats(prof))
    total = sum(acc.values())
    table = (pd.DataFrame({"part": list(acc), "self_time_s": list(acc.values())})
             .assign(share=lambda d: d["self_time_s"] / total)
             .sort_values("self_time_s", ascending=False).reset_index(drop=True))
    summary = {"condition": condition, "simulated_s": sim, "wall_s": wall, "real_time_factor": sim / wall,
               "mpc_backend": params.mpc.backend, "mpc_solve_ms_median": res.measures["mpc_solve_ms_median"]}
    return summary, table


# --------------------------------------------------------------------------- study

def study_timings(participants=(4,), workers=(1, 2), seed: int = 0) -> pd.DataFrame:
    """Wall time of ``hrc.study.design.run_study(n, workers=w)`` for each n and w (one row each)."""
    from hrc.study import design as study

    rows = []
    for n in participants:
        for w in workers:
            t0 = time.perf_counter()
            df = study.run_study(int(n), seed=seed, workers=int(w), progress=False)
            wall = time.perf_counter() - t0
            rows.append({"participants": int(n), "workers": int(w), "trials": int(len(df)),
                         "wall_s": wall, "s_per_trial": wall / max(len(df), 1)})
    return pd.DataFrame(rows)


def quick_tables(n_states: int = 40, horizons=(15,)) -> dict:
    """A short run of the benchmark for the book's Performance page (about a minute on a loaded
    2-core machine): ``mpc`` (:func:`mpc_timings` on the first ``n_states`` recorded ticks),
    ``clik`` (:func:`clik_timings`), ``trial`` (real-time factor of one C3 trial) and ``profile``
    (its grouped cProfile).  The study is left out (minutes); see :func:`study_timings`.
    ``n_states`` >= 1 and ``horizons`` are checked before anything runs."""
    n_states = _checks.integer(n_states, "n_states", 1)
    mpc = mpc_timings(horizons=horizons, n_states=n_states)
    clik = clik_timings(200)
    summary, profile = trial_profile("C3")
    return {"mpc": mpc, "clik": clik, "trial": pd.DataFrame([summary]), "profile": profile}
