"""One 100 Hz CLIK tick of eq. (11), numpy vs placo (``hrc.kinematics.Clik``), ``make bench``."""
from __future__ import annotations

import numpy as np
import pytest

from hrc import baxter, kinematics, paths
from hrc.params import DEFAULT


@pytest.mark.parametrize("backend", ["numpy", "placo"])
def test_bench_clik_tick(benchmark, bench_rows, backend):
    path = paths.library(DEFAULT)["fwd_efficient"]
    q0, err = kinematics.solve_ik(path.position(0.0), q0=baxter.NEUTRAL)
    assert err < 1e-4
    clik = kinematics.Clik(DEFAULT, backend=backend)
    clik.start(path, q0)
    state = {"q": np.array(q0, dtype=float)}

    def tick():
        qdot, s, done = clik.tick(state["q"], 0.8)
        state["q"] = state["q"] + DEFAULT.control.Ts_clik * np.asarray(qdot)
        if done:
            clik.start(path, q0)
            state["q"] = np.array(q0, dtype=float)
        return qdot

    benchmark.group = "CLIK tick, eq. (11)"
    qdot = benchmark.pedantic(tick, rounds=400, iterations=1, warmup_rounds=5)
    assert np.all(np.isfinite(qdot))
    data = np.asarray(benchmark.stats.stats.data) * 1e6
    bench_rows.append({"kind": "CLIK tick (us)", "backend": backend, "median_us": float(np.median(data)),
                       "p95_us": float(np.percentile(data, 95))})
