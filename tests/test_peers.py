"""The do-mpc peers (CasADi + IPOPT) solve the same problems as hrc.nmpc.problems (a second method)."""
import warnings

import numpy as np
import pytest

from hrc.book import bench
from hrc.nmpc import peers
from hrc.nmpc import problems as nmpc
from hrc.params import DEFAULT


def test_dompc_phri_peer_agrees_with_both_backends():
    """Eq. (15) set up independently in do-mpc gives the plan of both backends of
    ``nmpc.PHRIMPC`` to 1e-4 (IPOPT's interior point at tol 1e-10)."""
    pytest.importorskip("do_mpc")
    peer = peers.DoMPCPHRI(DEFAULT)
    a, b = nmpc.PHRIMPC(DEFAULT, backend="cvxpy"), nmpc.PHRIMPC(DEFAULT, backend="direct")
    rng = np.random.default_rng(21)
    N = DEFAULT.mpc.N
    for _ in range(8):
        S0 = rng.uniform(0, 2)
        S_H = S0 + rng.uniform(-0.2, 0.2) + rng.uniform(0, 0.03) * np.arange(1, N + 1)
        g = nmpc.gain_vector(0.8, rng.uniform(0, 0.8), DEFAULT, pause_left=rng.choice([0.0, 0.3]))
        plan, _ = peer.solve(S0, S_H, g)
        np.testing.assert_allclose(plan, a.solve(S0, S_H, g).plan, atol=1e-4, rtol=0)
        np.testing.assert_allclose(plan, b.solve(S0, S_H, g).plan, atol=1e-4, rtol=0)


def test_dompc_phri_still_importable_from_bench():
    """Its old home keeps working for the benchmarks and chapter 11."""
    assert bench.DoMPCPHRI is peers.DoMPCPHRI and "DoMPCPHRI" in bench.__all__


def test_dompc_trust_peer_agrees_with_the_convexified_mpc():
    warnings.filterwarnings("ignore")
    states = [s for s in nmpc.sample_trust_states(8, np.random.default_rng(11))]
    direct, peer = nmpc.TrustMPC(DEFAULT, backend="direct"), peers.DoMPCTrust(DEFAULT)
    devs = []
    for st in states:
        direct.reset()
        res = direct.solve(**st)
        plan, _ = peer.solve(**st)
        assert np.isfinite(plan).all() and plan.min() >= -1e-8 and plan.max() <= 1 + 1e-8
        if res.slack == 0.0:
            devs.append(np.max(np.abs(plan - res.plan)))
    assert len(devs) >= 3 and np.median(devs) < 1e-3
