"""Where the time of a direct MPC solve goes, and Clarabel's partial data updates (issue 20).

``make bench`` prints, per tick of the recorded C3 (eq. 23) and C2 (eq. 15) trials at N = 15, the
thread CPU time of each part of a direct solve (``hrc.book.bench_direct.direct_split``), and eq. (23)
with the partial data updates against the full updates of before, paired tick by tick
(``hrc.book.bench_direct.update_ab``), and the update calls alone (``hrc.book.bench_direct.update_cost``).
Nothing is asserted about time; what is asserted: the two
update schemes give bit-identical plans on every tick (``update_ab`` raises otherwise), and the
timed parts are the ones the backend really runs (Clarabel's updates go through ``update``).
"""
from __future__ import annotations

import pytest

from hrc.book import bench, bench_direct

N_STATES = bench.sizes()["n_states"]
PARTS = {
    "eq23": {"Clarabel solve (setup excluded: IPM iterations, post-process)", "Clarabel data update (A, b)",
             "writes into A, b (set_tick, set_tangent)", "rest (checks, v_ref, SCP loop, rollout, result)"},
    "eq15": {"QP build (P, q)", "active set, else OSQP", "rest (checks, v_ref, SCP loop, rollout, result)"},
}


@pytest.mark.parametrize("problem", ["eq23", "eq15"])
def test_bench_direct_split(benchmark, bench_rows, problem):
    benchmark.group = "direct solve split"
    df = benchmark.pedantic(lambda: bench_direct.direct_split(problem, 15, N_STATES), rounds=1, iterations=1)
    assert set(df["part"]) == PARTS[problem]
    for _, r in df.iterrows():
        bench_rows.append({"kind": "direct solve, thread time per tick (N = 15)", "problem": problem,
                           "part": r["part"], "us_per_tick": r["us_per_tick"], "share": r["share"]})


def test_bench_partial_vs_full_updates(benchmark, bench_rows):
    benchmark.group = "direct solve split"
    df = benchmark.pedantic(lambda: bench_direct.update_ab(15, N_STATES), rounds=1, iterations=1)
    row = df.iloc[0].to_dict()
    assert row["n_ticks"] == len(bench.trust_inputs(15, N_STATES))
    bench_rows.append({"kind": "eq. (23) partial vs full Clarabel data updates (thread us per tick)", **row})


def test_bench_update_cost(benchmark, bench_rows):
    benchmark.group = "direct solve split"
    df = benchmark.pedantic(lambda: bench_direct.update_cost(15), rounds=1, iterations=1)
    full = df.iloc[0]
    assert full["n_A"] > df["n_A"].iloc[1] > df["n_A"].iloc[2] > 0     # the partial updates are partial
    for _, r in df.iterrows():
        bench_rows.append({"kind": "eq. (23) Clarabel data update alone (thread us, median)", **r.to_dict()})
