"""The 100 Hz tick within a few times its physics (issue 29), ``make bench``: C3 and C2 side by side
with their own physics in one run, and what each speed lever saves, both lockstep
(:mod:`hrc.book.bench_tick`). Participant 3 of ``population(20, 0)``, seed 0. Nothing is timed in an assert;
the replayed physics ends on the trial's joint angles bit for bit (asserted inside)."""
from __future__ import annotations

import pytest

from hrc.book import bench_tick


def test_bench_loop_vs_physics(benchmark, bench_rows):
    """C3 and C2, whole trials, interleaved twice (side_by_side): wall and CPU ratios and the load."""
    runs = benchmark.pedantic(lambda: bench_tick.side_by_side(("C3", "C2"), repeats=2, max_time=600.0),
                              rounds=1, iterations=1)
    assert list(runs["condition"]) == ["C3", "C2", "C3", "C2"] and (runs["ticks"] > 1000).all()
    for _, r in runs.iterrows():
        bench_rows.append({"kind": "the tick against its physics (lockstep, C3/C2 interleaved; issue 29 target "
                                   "C3 <= 4, C2 <= 3)", **r.to_dict()})


@pytest.mark.parametrize("condition", ["C3", "C2"])
def test_bench_tick_levers(benchmark, bench_rows, condition):
    table = benchmark.pedantic(lambda: bench_tick.tick_levers(condition, max_time=20.0), rounds=1, iterations=1)
    assert list(table["lever"]) == [*bench_tick.LEVERS, "all of them"]
    for _, r in table.iterrows():
        bench_rows.append({"kind": "speed levers of issue 29, each switched back (lockstep, first 20 s of one trial)",
                           **r.to_dict()})
