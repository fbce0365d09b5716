"""The study's wall time for n participants with 1 and 2 workers (``make bench``; n from
``HRC_BENCH_STUDY_N``, default 2, e.g. ``HRC_BENCH_STUDY_N=4,8,20,40``)."""
from __future__ import annotations

import pytest

from hrc.book import bench
from hrc.study import design as study

STUDY_N = bench.sizes()["study_n"]


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("n", STUDY_N)
def test_bench_study(benchmark, bench_rows, n, workers):
    df = benchmark.pedantic(lambda: study.run_study(n, seed=0, workers=workers, progress=False),
                            rounds=1, iterations=1)
    wall = float(benchmark.stats.stats.data[0])
    assert len(df) > 0
    bench_rows.append({"kind": "study wall time", "participants": n, "workers": workers, "rows": len(df),
                       "wall_s": wall})
