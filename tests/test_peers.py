"""The do-mpc peer of eq. (23) solves the same problem as hrc.nmpc.TrustMPC (a second method)."""
import warnings

import numpy as np

from hrc import nmpc, peers
from hrc.params import DEFAULT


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
