"""Trust-based path selection (Section III-A, Algorithm 2): thresholds of the lookup table."""
import dataclasses
import math

import pytest

from hrc.params import DEFAULT, PathSelectionParams
from hrc.path_selection import choose_path_bwd, choose_path_fwd, path_kind, table_frame


def _with_table(table):
    return dataclasses.replace(DEFAULT, paths=PathSelectionParams(table=table))


def test_default_table_switches_at_T_min():
    """The default split is the participant's T_min (relative, margin 0): 0.55 for DEFAULT."""
    assert DEFAULT.paths.rows == ((0.0, "safe"), (DEFAULT.mpc.T_min, "efficient")) and DEFAULT.mpc.T_min == 0.55
    assert choose_path_fwd(0.5499) == "fwd_safe"
    assert choose_path_fwd(0.55) == "fwd_efficient"       # the threshold itself belongs to the upper row
    assert choose_path_bwd(0.5499) == "bwd_safe"
    assert choose_path_bwd(0.95) == "bwd_efficient"
    assert choose_path_fwd(0.0) == "fwd_safe"
    assert choose_path_fwd(-0.3) == "fwd_safe"            # below the table: most cautious row
    assert choose_path_bwd(1.4) == "bwd_efficient"


def test_threshold_follows_params():
    p = dataclasses.replace(DEFAULT, paths=PathSelectionParams(T_safe=0.4, relative=False))
    assert choose_path_fwd(0.45, p) == "fwd_efficient"
    assert choose_path_fwd(0.45) == "fwd_safe"  # under the default split 0.55


def test_relative_split_moves_with_the_participants_T_min():
    """relative (the default): the split is the participant's T_min + margin (0 by default):
    T_min = 0.30 puts it at 0.30, T_min = 0.70 at 0.70; margin 0.10 moves the latter to 0.80."""
    low = dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, T_min=0.30))
    high = dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, T_min=0.70))
    assert [path_kind(t, low) for t in (0.2999, 0.30, 0.6)] == ["safe", "efficient", "efficient"]
    assert [path_kind(t, high) for t in (0.6, 0.6999, 0.70)] == ["safe", "safe", "efficient"]
    assert list(table_frame(high)["T_avg below"])[0] == 0.70
    wide = dataclasses.replace(high, paths=PathSelectionParams(margin=0.10))
    assert [path_kind(t, wide) for t in (0.7999, 0.80)] == ["safe", "efficient"]      # 0.70 + 0.10, not 0.7999999
    absolute = dataclasses.replace(high, paths=PathSelectionParams(relative=False))
    assert path_kind(0.66, absolute) == "efficient"          # T_safe = 0.65, whatever the T_min


def test_three_row_table():
    # three rows over the library's two kinds (an odd table, but it exercises every boundary)
    p = _with_table(((0.0, "safe"), (0.5, "efficient"), (0.8, "safe")))
    got = [path_kind(t, p) for t in (-1.0, 0.0, 0.49, 0.5, 0.79, 0.8, 1.0)]
    assert got == ["safe", "safe", "safe", "efficient", "efficient", "safe", "safe"]
    assert choose_path_bwd(0.6, p) == "bwd_efficient"
    df = table_frame(p)
    assert list(df["forward"]) == ["fwd_safe", "fwd_efficient", "fwd_safe"]
    assert list(df["T_avg below"])[:2] == [0.5, 0.8] and math.isinf(df["T_avg below"].iloc[-1])


def test_a_kind_without_paths_is_refused():
    """A row naming a kind the path library does not have is refused when the table is built."""
    with pytest.raises(ValueError, match="PathSelectionParams.table"):
        PathSelectionParams(table=((0.0, "safe"), (0.5, "medium"), (0.8, "efficient")))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), None, "high"])
def test_bad_T_avg_raises(bad):
    with pytest.raises(ValueError, match="T_avg"):
        choose_path_fwd(bad)


@pytest.mark.parametrize("table", [
    (),
    ((0.5, "safe"), (0.5, "efficient")),             # not strictly increasing
    ((0.8, "efficient"), (0.2, "safe")),             # unsorted
    ((0.0, "safe"), (float("nan"), "efficient")),
    ((0.0, "no spaces"),),
])
def test_bad_table_raises(table):
    with pytest.raises(ValueError, match="PathSelectionParams.table"):
        PathSelectionParams(table=table)


def test_keys_exist_in_path_library():
    paths = pytest.importorskip("hrc.paths")
    lib = paths.library(DEFAULT)
    for t in (0.2, 0.9):
        assert choose_path_fwd(t) in lib and choose_path_bwd(t) in lib


def test_no_trust_floor_never_takes_the_safe_path():
    """With the split at the participant's T_min (relative, margin 0), T_min = 0 leaves one row:
    every T_avg, even 0, takes the efficient path (a floor of 0 is no floor)."""
    p = PathSelectionParams()
    assert p.rows_for(0.0) == ((0.0, "efficient"),)
    assert p.rows_for(0.5) == ((0.0, "safe"), (0.5, "efficient"))
