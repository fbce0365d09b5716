"""Where the time of a direct MPC solve goes (``make bench``, issue 20).

:func:`direct_split` splits one direct solve of eq. (23) or eq. (15) (:mod:`hrc.nmpc.direct`) into
its parts on the recorded ticks of a real trial; :func:`update_ab` times eq. (23) with Clarabel's
partial data updates against the full updates of before, paired tick by tick, and
:func:`update_cost` the update calls alone.  Thread CPU time
(``time.thread_time_ns``): a loaded machine inflates it less than wall time.  Nothing here
asserts a time.
"""
from __future__ import annotations

import time

import numpy as np
import pandas as pd

from hrc.book.bench import _count, _horizon_N, _n_ticks, _with_N, mpc_controller, phri_inputs, trust_inputs
from hrc.params import DEFAULT

__all__ = ["direct_split", "update_ab", "update_cost"]

class _TimedClarabel:
    """A Clarabel solver whose ``solve`` and ``update`` add their thread time (ns) to ``acc``."""

    def __init__(self, inner, acc: dict) -> None:
        self.inner, self.acc = inner, acc

    def _timed(self, key, f, *a, **kw):
        t = time.thread_time_ns()
        out = f(*a, **kw)
        self.acc[key] = self.acc.get(key, 0) + time.thread_time_ns() - t
        return out

    def solve(self):
        return self._timed("Clarabel solve (setup excluded: IPM iterations, post-process)", self.inner.solve)

    def update(self, **kw):
        return self._timed("Clarabel data update (A, b)", self.inner.update, **kw)


def _timed_method(obj, name: str, acc: dict, key: str) -> None:
    f = getattr(obj, name)

    def g(*a, **kw):
        t = time.thread_time_ns()
        out = f(*a, **kw)
        acc[key] = acc.get(key, 0) + time.thread_time_ns() - t
        return out

    setattr(obj, name, g)


def _full_updates(ctl) -> None:
    """Make a direct eq. (23) controller update all of A and b before every solve (as before
    issue 20: the same numbers, bit for bit, so the two run the same ticks)."""
    cz, solve = ctl._conic, ctl._conic.solve

    def every_full():
        cz._full_update = True
        return solve()

    cz.solve = every_full


def direct_split(problem: str = "eq23", N: int = 15, n_states: int | None = None,
                 full_updates: bool = False) -> pd.DataFrame:
    """Where the time of one direct solve goes, on the recorded ticks of a real trial (C3 for
    eq. (23), C2 for eq. (15)): thread CPU time per tick (us) and share, by part: Clarabel's
    solve and data updates and the writes into A and b (eq. 23), the QP build and the
    active-set / OSQP solve (eq. 15), and the rest (input checks, v_ref and its tangent, the
    SCP loop, the rollout, the result).  ``full_updates`` reproduces the full data updates of
    before issue 20.  Thread time, so a loaded machine inflates it less than wall time."""
    if problem not in ("eq15", "eq23"):
        raise ValueError(f"problem = {problem!r} is invalid: must be 'eq15' or 'eq23'")
    N, n_states = _horizon_N(N, 20), _n_ticks(n_states, "n_states")
    if not isinstance(full_updates, bool):
        raise ValueError(f"full_updates = {full_updates!r} is invalid: must be True or False")
    p = _with_N(DEFAULT, N)
    inputs = trust_inputs(N, n_states) if problem == "eq23" else phri_inputs(N, n_states)
    ctl = mpc_controller(problem, p, "direct")
    call = (lambda x: ctl.solve(**x)) if problem == "eq23" else (lambda x: ctl.solve(*x))
    call(inputs[0])                                          # set up (not timed)
    ctl.reset()
    acc: dict = {}
    if problem == "eq23":
        if full_updates:
            _full_updates(ctl)
        ctl._conic._solver = _TimedClarabel(ctl._conic._solver, acc)
        for name in ("set_tick", "set_tangent"):
            _timed_method(ctl._conic, name, acc, "writes into A, b (set_tick, set_tangent)")
    else:
        _timed_method(ctl, "_qp", acc, "QP build (P, q)")
        _timed_method(ctl._direct, "solve", acc, "active set, else OSQP")
    total = 0
    for x in inputs:
        t = time.thread_time_ns()
        call(x)
        total += time.thread_time_ns() - t
    acc["rest (checks, v_ref, SCP loop, rollout, result)"] = total - sum(acc.values())
    n = len(inputs)
    return pd.DataFrame([{"problem": problem, "N": N, "part": k, "us_per_tick": v / n / 1e3, "share": v / total}
                         for k, v in acc.items()])


def update_ab(N: int = 15, n_states: int | None = None) -> pd.DataFrame:
    """Eq. (23)'s direct backend with the partial data updates of issue 20 against the full
    updates of before, paired tick by tick (the two controllers solve each recorded C3 tick in turn,
    which goes first alternating, and stay bit-identical: checked here): thread time per tick (us), the medians
    and the median of the paired difference full - partial.  ``N`` in [1, 20] (the recorded horizon)."""
    N, n_states = _horizon_N(N, 20), _n_ticks(n_states, "n_states")
    p = _with_N(DEFAULT, N)
    inputs = trust_inputs(N, n_states)
    ctls = [mpc_controller("eq23", p, "direct") for _ in range(2)]
    _full_updates(ctls[1])
    times: list = [[], []]
    for c in ctls:
        c.solve(**inputs[0])
        c.reset()
    for k, x in enumerate(inputs):
        res = [None, None]
        for i in ((0, 1) if k % 2 == 0 else (1, 0)):             # alternate which goes first
            t = time.thread_time_ns()
            res[i] = ctls[i].solve(**x)
            times[i].append((time.thread_time_ns() - t) / 1e3)
        if not np.array_equal(res[0].plan, res[1].plan) or res[0].slack != res[1].slack:
            raise RuntimeError("partial and full data updates gave different plans")
    a, b = np.array(times[0]), np.array(times[1])
    return pd.DataFrame([{"N": N, "n_ticks": len(a), "partial_median_us": float(np.median(a)),
                          "full_median_us": float(np.median(b)), "paired_diff_median_us": float(np.median(b - a)),
                          "saved_share": float(np.median(b - a) / np.median(b))}])


def update_cost(N: int = 15, repeat: int = 300) -> pd.DataFrame:
    """The thread time (us, median of ``repeat`` calls) of Clarabel's data update alone for eq. (23)
    as set up after a recorded C3 tick: all of A and b (before issue 20), the entries a tick
    rewrites (first SCP pass) and those a tangent rewrites (later passes).  ``N`` in [1, 20] (the
    recorded horizon), ``repeat`` in [1, MAX_STEPS]."""
    from hrc.nmpc.direct import _partial

    N, repeat = _horizon_N(N, 20), _count(repeat, "repeat")

    p = _with_N(DEFAULT, N)
    ctl = mpc_controller("eq23", p, "direct")
    for x in trust_inputs(N, 3):
        ctl.solve(**x)
    cz = ctl._conic
    S = cz._solver

    def part(ix):
        return {k: _partial(i, full) for k, i, full in (("A", ix[0], cz._Adata), ("b", ix[1], cz._b)) if len(i)}

    cases = {"full (A and b)": {"A": cz._Adata, "b": cz._b}, "partial, tick": part(cz._upd_tick),
             "partial, tangent": part(cz._upd_tan)}
    rows = []
    for name, kw in cases.items():
        ts = []
        for _ in range(repeat):
            t = time.thread_time_ns()
            S.update(**kw)
            ts.append(time.thread_time_ns() - t)
        rows.append({"N": N, "update": name, "n_A": len(kw["A"][0]) if isinstance(kw.get("A"), tuple) else cz._A.nnz,
                     "n_b": len(kw["b"][0]) if isinstance(kw.get("b"), tuple) else len(cz._b),
                     "median_us": float(np.median(ts) / 1e3)})
    return pd.DataFrame(rows)
