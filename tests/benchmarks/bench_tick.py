"""The 100 Hz tick within a few times its physics (issue 29), ``make bench``: C3 and C2 side by side
with their own physics in one run, and what each speed lever saves, both lockstep
(:mod:`hrc.book.bench_tick`). Participant 3 of ``population(20, 0)``, seed 0. Nothing is timed in an assert;
the replayed physics ends on the trial's joint angles bit for bit (asserted inside)."""
from __future__ import annotations

import pytest

from hrc.book import bench_tick


@pytest.mark.parametrize("condition", ["C3", "C2"])
def test_bench_loop_vs_physics(benchmark, bench_rows, condition):
    res = benchmark.pedantic(lambda: bench_tick.loop_vs_physics(condition), rounds=1, iterations=1)
    assert res["ticks"] > 1000
    bench_rows.append({"kind": "the tick against its physics (lockstep, one run; issue 29 target C3 <= 4, C2 <= 3)",
                       **res})


@pytest.mark.parametrize("condition", ["C3", "C2"])
def test_bench_tick_levers(benchmark, bench_rows, condition):
    table = benchmark.pedantic(lambda: bench_tick.tick_levers(condition, max_time=20.0), rounds=1, iterations=1)
    assert list(table["lever"]) == [*bench_tick.LEVERS, "all of them"]
    for _, r in table.iterrows():
        bench_rows.append({"kind": "speed levers of issue 29, each switched back (lockstep, first 20 s of one trial)",
                           **r.to_dict()})
