"""Solve-time benchmarks of the MPCs of eqs. (15) and (23) at N = 10, 15, 20 (``make bench``).

Timed with pytest-benchmark on a fixed set of sampled states (seeded), cycling through them so
every call is a warm re-solve of a new tick, as in the 10 Hz loop.  Nothing is asserted about
time; the solution of each call is checked to be a success so a fast failure cannot pass.
"""
from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from hrc import nmpc
from hrc.params import DEFAULT

HORIZONS = [10, 15, 20]


def _p95(benchmark) -> None:
    """Record the 95th percentile (ms) and the fraction of the 100 ms MPC period."""
    data = np.asarray(benchmark.stats.stats.data)
    benchmark.extra_info["p95_ms"] = float(np.percentile(data, 95) * 1e3)
    benchmark.extra_info["median_of_period"] = float(np.median(data) / DEFAULT.control.Ts_mpc)


def _params(N):
    return dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, N=N))


def _phri_cases(N, n=50, seed=0):
    p = _params(N)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        S0 = rng.uniform(0, 2)
        S_H = S0 + rng.uniform(-0.2, 0.2) + rng.uniform(0, 0.03) * np.arange(1, N + 1)
        out.append((S0, S_H, nmpc.gain_vector(0.8, rng.uniform(0, 0.8), p)))
    return p, out


@pytest.mark.parametrize("N", HORIZONS)
@pytest.mark.parametrize("backend", ["cvxpy", "direct"])
def test_bench_phri(benchmark, N, backend):
    p, cases = _phri_cases(N)
    mpc = nmpc.PHRIMPC(p, backend=backend)
    it = itertools.cycle(cases)
    mpc.solve(*next(it))                                    # compile / set up once
    benchmark.group = f"pHRI MPC eq. (15), N = {N}"
    res = benchmark(lambda: mpc.solve(*next(it)))
    _p95(benchmark)
    assert not res.fallback


@pytest.mark.parametrize("N", HORIZONS)
@pytest.mark.parametrize("scp_iters", [1, 2])
def test_bench_trust(benchmark, N, scp_iters):
    p = dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, N=N, scp_iters=scp_iters))
    states = nmpc.sample_trust_states(50, np.random.default_rng(1), p)
    mpc = nmpc.TrustMPC(p)
    it = itertools.cycle(states)
    mpc.solve(**next(it))
    benchmark.group = f"trust MPC eq. (23), N = {N}"
    res = benchmark(lambda: mpc.solve(**next(it)))
    _p95(benchmark)
    assert not res.fallback
