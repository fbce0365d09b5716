"""The fast paths of the 100 Hz tick (issue 29) against the plain code they replace: the log row
written out in one function against the columns' own getters (LOG_COLUMNS), tick by tick."""
from __future__ import annotations

import numpy as np
import pytest

from hrc import conditions, human
from hrc.params import DEFAULT
from hrc.trial import loop as trial


@pytest.mark.parametrize("condition", ["C1", "C4"])
def test_log_row_is_the_columns_getters(condition):
    loop = trial.TrialLoop(human.population(3, 0)[1], conditions.get(condition), 3, DEFAULT)
    for k in range(300):                       # 3 s: moving, the first MPC ticks, a pick
        loop.tick(k)
        row = loop.log_row()
        want = tuple(c.get(loop) for c in trial.LOG_COLUMNS)
        assert len(row) == len(trial.LOG_COLUMNS)
        assert row == want and [type(a) for a in row] == [type(b) for b in want]


def test_the_levers_switched_back_give_the_same_trial():
    """hrc.book.bench_tick's levers switched back (filterpy's filters, Clarabel's refinement and
    equilibration, the getters' row) run the same trial: 3 s of C3 ticked in lockstep, logs equal
    to 1e-5 in every number (the 1e-5 rule of issue 29) and identical in every label but the
    solver's status, which may read optimal in one and optimal_inaccurate in the other."""
    from hrc.book import bench_tick

    before, after = bench_tick._loop("C3", 3, 0, DEFAULT), bench_tick._loop("C3", 3, 0, DEFAULT)
    for lever in bench_tick.LEVERS.values():
        lever(before)
    assert before.tracker.rls.kf.__class__.__name__ == "KalmanFilter"      # switched back indeed
    bench_tick._lockstep(before, after, 300)
    assert len(before.rows) == len(after.rows) == 300
    accepted = {"optimal", "optimal_inaccurate"}                          # Clarabel's Solved / AlmostSolved
    for a, b in zip(before.rows, after.rows):
        for name, x, y in zip(trial.COLUMN_NAMES, a, b):
            if name == "mpc_status":                    # the solver settings move a status between the two
                assert x == y or {x, y} <= accepted
            elif isinstance(x, str) or isinstance(x, (bool, np.bool_)):
                assert x == y, name
            else:
                assert abs(x - y) <= 1e-5, name         # measured: 6e-7 at most (v), 3e-8 elsewhere


def test_loop_vs_physics_replays_the_trials_physics():
    from hrc.book import bench_tick

    res = bench_tick.loop_vs_physics("C2", max_time=1.0)        # asserts the replay's qpos bit for bit
    assert res["ticks"] == 100 and res["simulated_s"] == 1.0
    assert res["loop_over_physics"] == pytest.approx(res["loop_us_per_tick"] / res["physics_us_per_tick"], rel=1e-12)


def test_v_ref_with_cached_arrays_is_its_fourier_series():
    """v_ref's Fourier series (arrays built once, fast paths for a float and a float64 array)
    against the series summed term by term here: equal to 1e-15 for scalars, arrays, ints and
    lists, slope too; NaN, inf and text still refused."""
    import math

    from hrc import trust

    f = trust.load_v_ref()

    def series(S, deriv=0):
        out = f.a0 if deriv == 0 else 0.0
        for n, (c, s) in enumerate(zip(f.cos, f.sin), start=1):
            w = 2 * math.pi * n
            out += c * math.cos(w * S) + s * math.sin(w * S) if deriv == 0 else w * (s * math.cos(w * S) - c * math.sin(w * S))
        return out

    for S in (0.0, 0.37, 1.25, -0.6):
        assert abs(f(S) - series(S)) < 1e-15 and abs(f(S, 1) - series(S, 1)) < 1e-13
    grid = np.linspace(-1.0, 2.0, 31)
    np.testing.assert_allclose(f(grid), [series(s) for s in grid], atol=1e-15)
    np.testing.assert_allclose(f(list(grid)), f(grid), atol=0)
    assert f(1) == f(1.0)
    for bad in (math.nan, math.inf, np.array([0.1, np.nan]), "x", None):
        with pytest.raises(ValueError):
            f(bad)


def test_safety_index_fast_path_is_the_norm():
    """I_S on two float 3-vectors (the loop's call) is np.linalg.norm of their difference, bit for
    bit; NaN for a lost or NaN hand; the checks of the slow path still refuse a bad x."""
    import math

    from hrc import emotion

    rng = np.random.default_rng(5)
    for _ in range(100):
        x, p = rng.normal(size=3), rng.normal(size=3)
        assert emotion.safety_index(x, p) == float(np.linalg.norm(x - p))
    assert math.isnan(emotion.safety_index(np.zeros(3), None))
    assert math.isnan(emotion.safety_index(np.zeros(3), np.array([0.0, np.nan, 0.0])))
    with pytest.raises(ValueError):
        emotion.safety_index(np.array([np.nan, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(ValueError):
        emotion.safety_index(np.zeros(2), np.zeros(3))
