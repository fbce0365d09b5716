"""The fast paths of the 100 Hz tick (issue 29) against the plain code they replace: the log row
written out in one function against the columns' own getters (LOG_COLUMNS), tick by tick."""
from __future__ import annotations

import pytest

from hrc import conditions, human, trial
from hrc.params import DEFAULT


@pytest.mark.parametrize("condition", ["C1", "C4"])
def test_log_row_is_the_columns_getters(condition):
    loop = trial.TrialLoop(human.population(3, 0)[1], conditions.get(condition), 3, DEFAULT)
    for k in range(300):                       # 3 s: moving, the first MPC ticks, a pick
        loop.tick(k)
        row = loop.log_row()
        want = tuple(c.get(loop) for c in trial.LOG_COLUMNS)
        assert len(row) == len(trial.LOG_COLUMNS)
        assert row == want and [type(a) for a in row] == [type(b) for b in want]
