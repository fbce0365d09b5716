"""Solve-time benchmarks of the MPCs of eq. (15) and eq. (23) at N = 10, 15, 20 (``make bench``).

Inputs: every MPC tick of real closed-loop trials (``hrc.book.bench.record_mpc_inputs``: participant 0
of ``hrc.human.population(3, 0)``, seed 0, C2 for eq. (15) and C3 for eq. (23), recorded at
N = 20 and cut to each horizon), solved in the trial's order so the SCP of eq. (23) starts from the
previous plan as in the loop.  Methods: cvxpy + Clarabel (the package's formulation, the
reference), cvxpy + OSQP, the direct backends of ``hrc.nmpc.problems`` and do-mpc (CasADi + IPOPT, eq. (15)).
Nothing is asserted about time; each method's plans are checked against the reference
(direct <= 1e-5, OSQP <= 1e-4, do-mpc <= 1e-4) so a fast wrong answer cannot pass.
"""
from __future__ import annotations

import functools
import itertools

import numpy as np
import pytest

from hrc.book import bench
from hrc.nmpc import peers
from hrc.params import DEFAULT

HORIZONS = [10, 15, 20]
N_STATES = bench.sizes()["n_states"]
TOL = {"direct": 1e-5, "cvxpy+osqp": 1e-4, "do-mpc": 1e-4, "cvxpy+clarabel": 1e-6}


def _inputs(problem, N):
    return bench.phri_inputs(N, N_STATES) if problem == "eq15" else bench.trust_inputs(N, N_STATES)


def _controller(problem, N, method):
    p = bench._with_N(DEFAULT, N)
    if method == "do-mpc":
        ctl = peers.DoMPCPHRI(p)
        return lambda x: ctl.solve(*x)[0], ctl
    ctl = bench.mpc_controller(problem, p, method)
    if problem == "eq15":
        return lambda x: ctl.solve(*x), ctl
    return lambda x: ctl.solve(**x), ctl


@functools.cache
def _reference(problem, N):
    call, _ = _controller(problem, N, "cvxpy+clarabel")
    return np.array([call(x).plan for x in _inputs(problem, N)])


CASES = [(pb, N, m) for pb in ("eq15", "eq23") for N in HORIZONS
         for m in ("cvxpy+clarabel", "cvxpy+osqp", "direct", "do-mpc") if not (pb == "eq23" and m == "do-mpc")]


@pytest.mark.parametrize("problem,N,method", CASES, ids=[f"{a}-N{b}-{c}" for a, b, c in CASES])
def test_bench_mpc(benchmark, bench_rows, problem, N, method):
    inputs = _inputs(problem, N)
    call, ctl = _controller(problem, N, method)
    call(inputs[0])                                         # compile / set up once
    if hasattr(ctl, "reset"):
        ctl.reset()
    it = itertools.cycle(inputs)
    plans = []

    def one():
        out = call(next(it))
        plans.append(out if isinstance(out, np.ndarray) else out.plan)
        return out

    benchmark.group = f"{'pHRI MPC eq. (15)' if problem == 'eq15' else 'trust MPC eq. (23)'}, N = {N}"
    benchmark.pedantic(one, rounds=len(inputs), iterations=1)
    data = np.asarray(benchmark.stats.stats.data)
    dev = float(np.max(np.abs(np.array(plans[: len(inputs)]) - _reference(problem, N))))
    row = {"kind": "MPC solve (ms; of = fraction of the 100 ms period)", "problem": problem, "N": N,
           "method": method, **bench.summarize(data), "max_dev": dev}
    benchmark.extra_info.update({k: v for k, v in row.items() if k != "kind"})
    bench_rows.append(row)
    assert dev <= TOL[method], f"{method} deviates from cvxpy + Clarabel by {dev:.2e}"
