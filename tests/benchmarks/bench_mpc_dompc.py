"""Eq. (23) against do-mpc on the same problem (``make bench``).

The package's trust MPC (``hrc.nmpc.problems.TrustMPC``, convexified and solved by sequential convex
programming through Clarabel's own API, the loop's default backend) against ``hrc.nmpc.peers.DoMPCTrust``
(the nonlinear problem as the paper states it, in do-mpc: CasADi + IPOPT, the same horizon,
weights, P_R hold and soft constraint), on 100 sampled states of the MPC
(``hrc.nmpc.problems.sample_trust_states``). Nothing is asserted about time; the plans are checked against
each other so a fast wrong answer cannot pass: on the states where neither softens the constraint
the median plan deviation is below 1e-3, and on every state the convexified plan costs no more on
the exact model (smoothed as the peer is) than IPOPT's plus 1e-4 relative (the SCP tangent of
v_ref against IPOPT's exact v_ref: about 1e-5 at worst).
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from hrc.book import bench
from hrc.nmpc import peers
from hrc.nmpc import problems as nmpc
from hrc.params import DEFAULT

N_STATES = min(bench.sizes()["n_states"], 100)


@pytest.fixture(scope="module")
def states():
    return nmpc.sample_trust_states(N_STATES, np.random.default_rng(23))


def _cost(plan, st):
    roll = nmpc.trust_rollout(plan, st["S_R0"], st["S_H0"], st["S_H"], st["vh"], st["T0"], st["P_R0"], st["P_H0"],
                              st["a"], st["b"], st["c"], st["g"], params=DEFAULT, delta=1e-4)
    return nmpc.trust_cost(plan, roll, DEFAULT)


def _compare(direct, peer, states, t_direct, t_peer, devs, worse):
    for st in states:
        direct.reset()
        t0 = time.perf_counter()
        res = direct.solve(**st)
        t_direct.append(time.perf_counter() - t0)
        plan, wall = peer.solve(**st)
        t_peer.append(wall)
        if res.slack == 0.0:
            devs.append(float(np.max(np.abs(plan - res.plan))))
        worse.append(_cost(res.plan, st) / _cost(plan, st) - 1.0)


def test_bench_eq23_direct_vs_dompc(benchmark, bench_rows, states):
    direct, peer = nmpc.TrustMPC(DEFAULT, backend="direct"), peers.DoMPCTrust(DEFAULT)
    t_direct, t_peer, devs, worse = [], [], [], []
    benchmark.group = "trust MPC eq. (23): direct vs do-mpc"
    benchmark.pedantic(lambda: _compare(direct, peer, states, t_direct, t_peer, devs, worse), rounds=1, iterations=1)
    ratio = float(np.median(t_peer) / np.median(t_direct))
    bench_rows.append({"kind": "eq. (23): direct backend against do-mpc (ms)", "states": len(states),
                       "direct median": 1e3 * float(np.median(t_direct)), "do-mpc median": 1e3 * float(np.median(t_peer)),
                       "do-mpc max": 1e3 * float(np.max(t_peer)), "speed-up (medians)": ratio,
                       "median |plan diff| (no slack)": float(np.median(devs)),
                       "max cost excess of direct": float(np.max(worse))})
    assert np.median(devs) < 1e-3
    assert max(worse) < 1e-4
