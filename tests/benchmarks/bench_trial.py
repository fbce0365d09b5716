"""One closed-loop trial with physics: real-time factor and where the time goes (``make bench``)."""
from __future__ import annotations

import pytest

from hrc import human
from hrc.book import bench
from hrc.trial import loop as trial


@pytest.mark.parametrize("condition", ["C3"])
def test_bench_trial(benchmark, bench_rows, condition):
    part = human.population(3, 0)[0]
    res = benchmark.pedantic(lambda: trial.run_trial(part, condition, seed=0), rounds=1, iterations=1)
    sim = float(res.log["t"].iloc[-1])
    wall = float(benchmark.stats.stats.data[0])
    assert res.measures["finished"]
    bench_rows.append({"kind": "one trial", "condition": condition, "simulated_s": sim, "wall_s": wall,
                       "real_time_factor": sim / wall, "mpc_ms_median": res.measures["mpc_solve_ms_median"]})
    summary, table = bench.trial_profile(condition)
    for _, r in table.iterrows():
        bench_rows.append({"kind": f"profile of one {condition} trial (cProfile self time)", "part": r["part"],
                           "self_time_s": r["self_time_s"], "share": r["share"]})
    assert abs(table["share"].sum() - 1.0) < 1e-9
