"""Determinism: the same seed gives the same trial log and the same study table, in this process,
in a fresh process (another hash seed), and whatever the executor (1 worker, 2 worker processes,
a dask LocalCluster). Studies here are real but short: 2 participants x 4 conditions, each trial
``hrc.trial.loop.run_trial`` cut at ``MAX_TIME`` through ``run_study``'s ``trial_fn`` hook."""
from __future__ import annotations

import functools
import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from hrc import human
from hrc.study import design as study
from hrc.trial import loop as trial

MAX_TIME = 2.0
TIMING = {"wall_time_s", "mpc_solve_ms_median"}
"""Wall-clock measures in the study table: they measure the machine, not the model, and are the
only columns allowed to differ between runs (see ``test_only_timing_columns_differ``)."""
SHORT = functools.partial(trial.run_trial, max_time=MAX_TIME)
ROOT = Path(__file__).resolve().parent.parent


def log_digest(log: pd.DataFrame) -> str:
    """SHA-256 of a log's values, index and column names (bit-exact floats)."""
    h = hashlib.sha256(pd.util.hash_pandas_object(log, index=True).to_numpy().tobytes())
    h.update("|".join(log.columns).encode())
    return h.hexdigest()


@pytest.fixture(scope="module")
def people():
    return human.population(3, seed=11)


@pytest.mark.parametrize("cond", trial.CONDITIONS)
def test_same_seed_same_log(people, cond):
    a = trial.run_trial(people[1], cond, seed=4, max_time=MAX_TIME)
    b = trial.run_trial(people[1], cond, seed=4, max_time=MAX_TIME)
    pd.testing.assert_frame_equal(a.log, b.log, check_exact=True)
    pd.testing.assert_frame_equal(a.events, b.events, check_exact=True)
    ma = {k: v for k, v in a.measures.items() if k not in TIMING}
    mb = {k: v for k, v in b.measures.items() if k not in TIMING}
    assert ma == mb
    c = trial.run_trial(people[1], cond, seed=5, max_time=MAX_TIME)
    assert log_digest(c.log) != log_digest(a.log), "another seed gives the same log: the seed is ignored"


_CHILD = f"""
import sys, hashlib, pandas as pd
from hrc import human, trial
p = human.population(3, seed=11)[2]
res = trial.run_trial(p, "C4", seed=8, max_time={MAX_TIME!r})
h = hashlib.sha256(pd.util.hash_pandas_object(res.log, index=True).to_numpy().tobytes())
h.update("|".join(res.log.columns).encode())
print(h.hexdigest())
"""


def test_same_log_in_a_fresh_process(people):
    here = log_digest(trial.run_trial(people[2], "C4", seed=8, max_time=MAX_TIME).log)
    env = {**os.environ, "PYTHONHASHSEED": "12345", "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, env=env, cwd=ROOT,
                         timeout=300, check=True)
    assert out.stdout.strip().splitlines()[-1] == here


def _study(**kw):
    return study.run_study(n_participants=2, seed=3, trial_fn=SHORT, progress=False, return_items=True, **kw)


@pytest.fixture(scope="module")
def serial():
    return _study(workers=1)


def _same(a, b):
    (da, ia), (db, ib) = a, b
    cols = [c for c in da.columns if c not in TIMING]
    pd.testing.assert_frame_equal(da[cols], db[cols], check_exact=True)
    pd.testing.assert_frame_equal(ia, ib, check_exact=True)


def test_study_table_shape(serial):
    df, items = serial
    assert len(df) == 2 * len(trial.CONDITIONS)
    assert set(df.groupby("participant")["condition"].apply(frozenset)) == {frozenset(trial.CONDITIONS)}
    assert TIMING <= set(df.columns)


def test_study_same_across_runs(serial):
    _same(serial, _study(workers=1))


def test_study_same_with_two_workers(serial):
    _same(serial, _study(workers=2))


def test_study_same_on_a_dask_cluster(serial):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as lc, distributed.Client(lc) as client:
        assert lc.scheduler_address.startswith("tcp://127.0.0.1:")
        got = _study(executor=client.get_executor())
    _same(serial, got)


def test_only_timing_columns_differ(serial):
    # Which columns of two same-seed studies differ at all? Only the wall-clock ones may.
    df2, _ = _study(workers=1)
    df1 = serial[0]
    differ = {c for c in df1.columns if not df1[c].equals(df2[c])}
    assert differ <= TIMING


def test_study_depends_on_its_seed(serial):
    other, _ = study.run_study(n_participants=2, seed=4, trial_fn=SHORT, progress=False, workers=1,
                               return_items=True)
    cols = ["a_hat", "trial_seed", "v_avg", "workload_tlx"]
    assert not serial[0][cols].equals(other[cols])
